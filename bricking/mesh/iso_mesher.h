// SPDX-License-Identifier: MIT
// Iso-surface extraction brick by brick (docs/meshes.md). Each brick of a level owns the cells
// (the cubes between 2x2x2 voxel centres) whose lowest voxel lies in the brick; the apron holds
// the one voxel past its high faces those cells need. Each cell is cut into six tetrahedra along
// its main diagonal (the Kuhn triangulation, the same in every cell, so the faces two cells share
// are cut the same way), and each tetrahedron's piece of the surface is one triangle or two: no
// ambiguous cases, so a surface that lies inside the volume comes out closed. A vertex lies on an
// edge between two voxels and is computed from those two values only, lowest voxel first, so the
// bricks on both sides of a face compute the same vertices bit for bit, and the pieces of a level
// meet without cracks.
#pragma once

#include "sources/volume.h"

#include <array>
#include <cstdint>
#include <vector>

namespace brickcast::mesh {

/// What is extracted.
struct IsoOptions {
    double iso = 0;        ///< the surface: voxels with value >= iso are inside
    bool normals = false;  ///< also a unit normal per vertex, pointing to lower values
    /// Non-finite voxels are read as the renderer reads them (render/render_volume.h): NaN and
    /// -Inf as the volume's lowest finite value, +Inf as its highest.
    double finiteMin = 0, finiteMax = 0;
};

/// One brick's piece of the surface, in the level's voxel coordinates (voxel centres at integers).
/// Front faces (counter-clockwise seen from outside) face lower values.
struct BrickMesh {
    std::vector<float> positions;       ///< 3 per vertex
    std::vector<float> normals;         ///< 3 per vertex, when asked
    std::vector<std::uint32_t> triangles;  ///< 3 vertex indices per triangle
    /// Per vertex: the level-wide key of the voxel edge it lies on (edgeKey), the same in every
    /// brick that holds that vertex, so pieces can be welded exactly.
    std::vector<std::uint64_t> edgeKeys;
    std::size_t vertexCount() const { return positions.size() / 3; }
    std::size_t triangleCount() const { return triangles.size() / 3; }
    bool empty() const { return triangles.empty(); }
};

/// The key of the voxel edge from voxel @p p along @p direction (bits x = 1, y = 2, z = 4: an axis,
/// a face diagonal or the main diagonal) in a level of @p dims.
std::uint64_t edgeKey(const Dims& dims, const std::array<std::size_t, 3>& p, unsigned direction);

/// The surface in the cells brick @p coord owns. @p values are the brick's (B + 2A)^3 voxels, x
/// fastest, voxel (0,0,0) at level voxel coord * B - A; @p levelDims are the level's voxels.
/// Needs A >= 1. Memory: the piece and 2 (B + 1)^2 * 7 vertex slots.
BrickMesh meshBrick(const float* values, int brickSize, int apron, const Dims& levelDims,
                    const std::array<std::uint32_t, 3>& coord, const IsoOptions& options);

}  // namespace brickcast::mesh
