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

/// Value ranges of the blocks of an in-core volume, blocks of S^3 voxels from voxel (0,0,0); the
/// range of each covers its voxels and one beyond each face (clamped at the volume's edge).
struct BlockRanges {
    int log2Size = 5;
    glm::ivec3 blocks{0};
    std::vector<float> min, max;  ///< data units, block (x,y,z) at x + bx*(y + by*z)

    /// Per block, 0 where @p tf makes it transparent, else its reach r >= 1: no block within
    /// Chebyshev distance r - 1 (in blocks) is transparent, so a ray may sample through all of them
    /// without looking again (the largest value when none is). Also counts the transparent ones.
    /// @p widen: the values may be off by this much (lossy data), so each range is widened by it.
    std::vector<std::uint32_t> reach(const TransferFunction& tf, const RenderSettings& s,
                                     std::size_t* emptyCount = nullptr, double widen = 0) const;
    static constexpr std::uint32_t kUnbounded = 1u << 20;
};

/// @p volume's block ranges for blocks of 2^@p log2Size voxels; values in data units.
BlockRanges blockRanges(const Volume& volume, int log2Size);

}  // namespace brickcast
