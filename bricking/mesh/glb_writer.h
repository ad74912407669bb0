// SPDX-License-Identifier: MIT
// One mesh as a glTF 2.0 binary (.glb) with its geometry Draco-compressed
// (KHR_draco_mesh_compression, required), for Blender, three.js and other glTF readers.
#pragma once

#include "mesh/draco_mesh.h"
#include "mesh/iso_mesher.h"

#include <cstdint>
#include <string>

namespace brickcast::mesh {

struct GlbReport {
    std::uint64_t bytes = 0, triangles = 0, points = 0;
};

/// Writes @p mesh (positions in the file's units; normals optional) to @p path atomically.
/// @throw IoError naming @p path.
GlbReport writeGlb(const std::string& path, const BrickMesh& mesh, const DracoOptions& options,
                   const std::string& name);

/// The Draco mesh a .glb written by writeGlb holds, and its glTF JSON (tests, readers).
/// @throw FormatError naming @p path and what is wrong.
struct GlbContents {
    std::string json;
    DracoMesh mesh;
};
GlbContents readGlb(const std::string& path);

}  // namespace brickcast::mesh
