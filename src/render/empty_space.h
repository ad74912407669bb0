// SPDX-License-Identifier: MIT
// Empty-space skipping: which blocks of a volume the transfer function makes fully transparent.
// The GLSL kernel skips the integration samples there without reading them (both volume accesses,
// shaders/common_blocks.glsl), so a block must count as empty only when every value a sample in it
// can read is transparent: its voxels and one beyond each face, which trilinear reconstruction of
// a sample the block owns reaches (as a brick's range includes its apron).
#pragma once

#include "render/render_settings.h"
#include "render/transfer_function.h"
#include "sources/volume.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace brickcast {

/// True when @p tf is zero (emission and absorption) over every value in [lo, hi] and, with the
/// iso-surface effect, the iso value lies outside it (a crossing must never be skipped).
bool transparentOver(const TransferFunction& tf, const RenderSettings& s, double lo, double hi);

/// Per cell of a grid of @p dims (x fastest), the chessboard distance in cells to the nearest cell
/// where @p seed holds (0 there), or BlockRanges::kUnbounded where none does.
std::vector<std::uint32_t> chessboardDistance(const std::vector<bool>& seed, glm::ivec3 dims);

/// The kernel's leap words (BC_BLOCK_EMPTY in shaders/raycast_layout.h) of a grid of @p dims
/// whose cells @p empty are transparent: BC_BLOCK_EMPTY | the distance to the nearest visible
/// cell for those, the distance to the nearest transparent one for the others.
std::vector<std::uint32_t> leapWords(const std::vector<bool>& empty, glm::ivec3 dims);

/// Value ranges of the blocks of an in-core volume, blocks of S^3 voxels from voxel (0,0,0); the
/// range of each covers its voxels and one beyond each face (clamped at the volume's edge).
struct BlockRanges {
    int log2Size = 5;
    glm::ivec3 blocks{0};
    std::vector<float> min, max;  ///< data units, block (x,y,z) at x + bx*(y + by*z)

    /// Per block, its leap word (leapWords()): where @p tf makes it transparent, BC_BLOCK_EMPTY |
    /// e, e >= 1, so a ray may leap over every block within chessboard distance e - 1; else its
    /// reach r >= 1: no block within r - 1 is transparent, so a ray may sample through all of them
    /// without looking again (kUnbounded when none is). Also counts the transparent ones.
    /// @p widen: the values may be off by this much (lossy data), so each range is widened by it.
    std::vector<std::uint32_t> reach(const TransferFunction& tf, const RenderSettings& s,
                                     std::size_t* emptyCount = nullptr, double widen = 0) const;
    static constexpr std::uint32_t kUnbounded = 1u << 20;
};

/// @p volume's block ranges for blocks of 2^@p log2Size voxels; values in data units.
BlockRanges blockRanges(const Volume& volume, int log2Size);

}  // namespace brickcast
