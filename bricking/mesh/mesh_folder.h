// SPDX-License-Identifier: MIT
// Mesh folders (docs/meshes.md): an iso-surface of a brick store, one Draco fragment per brick of
// each pyramid level, in neuroglancer's precomputed multi-resolution mesh format
// (`neuroglancer_multilod_draco`, unsharded, one object with id 1):
//   info          JSON: @type, vertex_quantization_bits, transform, lod_scale_multiplier
//   1.index       the manifest: chunk shape, grid origin, per level of detail its scale, vertex
//                 offset and fragments (octree positions in Z order, byte sizes)
//   1             the fragments' Draco bytes, level 0 first, in the manifest's order
//   brickcast.json what brickcast needs beyond that: the store, the iso value, the levels, counts
// Stored model coordinates are level-0 voxel centres (voxel (0,0,0) at 0); `transform` maps them
// to the store's physical space (spacing, axes, origin). Level k's fragment at octree position p
// covers B * 2^k level-0 voxels from p * B * 2^k, offset by the level's vertex offset (2^k - 1)/2,
// where level-k voxel centres lie.
#pragma once

#include "mesh/draco_mesh.h"
#include "mesh/iso_mesher.h"
#include "store/brick_store.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace brickcast::mesh {

constexpr int kMeshFormatVersion = 1;

/// neuroglancer's manifest (`<id>.index`).
struct Manifest {
    std::array<float, 3> chunkShape{}, gridOrigin{};
    std::vector<float> lodScales;
    std::vector<std::array<float, 3>> vertexOffsets;
    struct Lod {
        std::vector<std::array<std::uint32_t, 3>> positions;  ///< Z order
        std::vector<std::uint32_t> sizes;                     ///< Draco bytes per fragment
    };
    std::vector<Lod> lods;

    std::string encode() const;
    /// @throw FormatError "@p what: ..." naming what is short or inconsistent.
    static Manifest decode(const std::string& bytes, const std::string& what);
};

/// The Z-order (Morton) key of an octree position, x in the lowest bit.
std::uint64_t mortonKey(const std::array<std::uint32_t, 3>& p);

struct MeshOptions {
    double iso = 0;
    int quantizationBits = 16;  ///< neuroglancer allows 10 or 16
    bool normals = false;
    DracoOptions draco;
    bool force = false;         ///< replace an existing folder
    bool progress = true;
    /// Also one level as a glTF 2.0 binary (empty: none).
    std::string glbPath;
    int glbLevel = 0;
    /// @throw ValueError naming the option and what is allowed.
    void validate(const StoreInfo& store) const;
};

struct LevelMeshReport {
    std::uint64_t bricks = 0;           ///< bricks of the level
    std::uint64_t bricksMeshed = 0;     ///< those whose value range holds the iso value
    std::uint64_t fragments = 0;        ///< fragments in the manifest (empty parents included)
    std::uint64_t triangles = 0, vertices = 0;
    std::uint64_t bytes = 0;            ///< Draco bytes
    std::uint64_t uncompressedBytes = 0;  ///< float positions (+ normals) and uint32 indices
};

struct MeshReport {
    std::vector<LevelMeshReport> levels;
    double seconds = 0;
    std::uint64_t glbBytes = 0, glbTriangles = 0;
    /// Empty, or: the folder replaced (force) could not be removed, where its rest lies and why.
    std::string leftover;
    std::uint64_t triangles() const;
    std::uint64_t bytes() const;
    std::uint64_t uncompressedBytes() const;
};

/// Extracts the iso-surface of every level of @p store brick by brick into the mesh folder
/// @p path, written under a temporary name and renamed when complete. Memory: a batch of bricks
/// and their pieces, the manifest, and for the glTF file the one level it holds.
/// @throw ValueError for bad options or an existing folder without force; IoError; FormatError
/// from the store.
MeshReport writeMeshes(const BrickStore& store, const std::string& path, const MeshOptions& options);

/// An open mesh folder.
class MeshFolder {
public:
    /// @throw IoError / FormatError naming the file and what is wrong.
    static MeshFolder open(const std::string& path);

    const std::string& path() const { return mPath; }
    const nlohmann::json& info() const { return mInfo; }      ///< neuroglancer's info
    const nlohmann::json& details() const { return mDetails; }  ///< brickcast.json
    const Manifest& manifest() const { return mManifest; }
    int quantizationBits() const { return mBits; }
    double iso() const;
    int brickSize() const;

    /// One fragment's Draco bytes. @throw IoError / FormatError naming the fragment.
    std::string fragmentBytes(std::size_t lod, std::size_t index) const;
    /// One fragment decoded, positions in stored model coordinates (level-0 voxel centres).
    DracoMesh fragment(std::size_t lod, std::size_t index) const;
    /// Stored model coordinates of quantised position @p q in fragment @p index of @p lod.
    std::array<double, 3> modelPosition(std::size_t lod, std::size_t index, const double q[3]) const;

private:
    std::string mPath;
    nlohmann::json mInfo, mDetails;
    Manifest mManifest;
    int mBits = 16;
    std::vector<std::vector<std::uint64_t>> mOffsets;  ///< per lod, per fragment: byte offset
    std::uint64_t mDataBytes = 0;
};

}  // namespace brickcast::mesh
