// SPDX-License-Identifier: MIT
// `brickcast mesh`: the iso-surface of a brick store as a mesh folder (neuroglancer's
// multi-resolution Draco format) and optionally one level as a glTF binary (docs/meshes.md).
#pragma once

#include "mesh/mesh_folder.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace brickcast::app {

struct MeshJobOptions {
    std::string store;
    std::string output;
    mesh::MeshOptions mesh;
};

struct MeshJobResult {
    std::string store, output;
    mesh::MeshOptions options;
    mesh::MeshReport report;
    std::uint64_t peakRssBytes = 0;  ///< the process's peak resident memory at the end
    std::vector<Dims> levelDims;     ///< the store's levels
    /// Uncompressed (float positions, uint32 indices) over Draco bytes; 0 for an empty surface.
    double ratio() const;
};

/// Opens the store and writes its meshes. @throw as BrickStore::open and mesh::writeMeshes.
MeshJobResult runMeshJob(const MeshJobOptions& options);

/// The summary `mesh --json` prints: store, output, iso, quantization_bits, normals, levels
/// (dims, bricks, bricks_meshed, fragments, triangles, vertices, bytes, uncompressed_bytes,
/// ratio), triangles, bytes, uncompressed_bytes, ratio, seconds, peak_rss_bytes and glb.
nlohmann::json meshSummary(const MeshJobResult& result);

}  // namespace brickcast::app
