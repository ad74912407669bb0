// SPDX-License-Identifier: MIT
// Draco coding of surface pieces (libdraco). Two kinds of positions:
// - integer positions (neuroglancer's fragments): 3 int32 components, coded losslessly, no Draco
//   quantisation (neuroglancer's own decoder refuses it);
// - float positions (glTF's KHR_draco_mesh_compression): quantised by Draco to a number of bits.
// Normals, where given: float vectors Draco quantises (octahedral, kNormalBits) beside float
// positions; beside integer positions a generic attribute of three int16, each component times
// kNormalScale, coded losslessly like the positions (neuroglancer's Draco decoder fails on
// Draco's quantised normals, and reads only positions).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace brickcast::mesh {

constexpr int kNormalBits = 10;
constexpr float kNormalScale = 511;  ///< integer normals: 10 bits a component, signed

/// A decoded Draco mesh.
struct DracoMesh {
    std::vector<double> positions;         ///< 3 per point (integers where they were coded so)
    std::vector<float> normals;            ///< 3 per point, or empty
    std::vector<std::uint32_t> triangles;  ///< 3 point indices per triangle
    bool integerPositions = false;         ///< the position attribute holds int32 values
    std::size_t positionValues = 0;        ///< distinct values of the position attribute
    std::size_t pointCount() const { return positions.size() / 3; }
    std::size_t triangleCount() const { return triangles.size() / 3; }
};

/// Draco options: compression level 0 (fastest) to 10 (smallest), as Draco's own encoder takes it.
struct DracoOptions {
    int compressionLevel = 7;
    int positionBits = 16;  ///< float positions only: Draco's quantisation bits
};

/// Draco's bytes of a mesh with integer positions (3 per point) and optional normals.
/// @throw InvariantError where Draco refuses the mesh (it names Draco's message).
std::string encodeIntegerMesh(const std::vector<std::int32_t>& positions,
                              const std::vector<float>& normals,
                              const std::vector<std::uint32_t>& triangles, const DracoOptions& options);

/// The same for float positions, quantised by Draco to options.positionBits.
/// @param positionId, normalId receive the attributes' unique ids (glTF names them; -1: none).
std::string encodeFloatMesh(const std::vector<float>& positions, const std::vector<float>& normals,
                            const std::vector<std::uint32_t>& triangles, const DracoOptions& options,
                            int* positionId = nullptr, int* normalId = nullptr);

/// Decodes Draco's bytes. @throw FormatError "@p what: ..." when they are not a Draco mesh with
/// 3-component positions.
DracoMesh decodeMesh(const std::uint8_t* data, std::size_t size, const std::string& what);

/// A mesh file read with Draco's readers (.drc, .ply, .obj, .stl). @throw FormatError naming
/// @p path when it cannot be read.
DracoMesh readMeshFile(const std::string& path);

}  // namespace brickcast::mesh
