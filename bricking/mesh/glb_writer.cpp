// SPDX-License-Identifier: MIT
#include "mesh/glb_writer.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"

#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace brickcast::mesh {

namespace {

constexpr std::uint32_t kMagic = 0x46546C67;     // "glTF"
constexpr std::uint32_t kJsonChunk = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kBinChunk = 0x004E4942;   // "BIN\0"
constexpr int kFloat = 5126, kUnsignedInt = 5125, kTriangles = 4;

void putU32(std::string& out, std::uint32_t v)
{
    char b[4];
    std::memcpy(b, &v, 4);
    out.append(b, 4);
}

std::uint32_t getU32(const std::string& in, std::size_t at)
{
    std::uint32_t v;
    std::memcpy(&v, in.data() + at, 4);
    return v;
}

}  // namespace

GlbReport writeGlb(const std::string& path, const BrickMesh& mesh, const DracoOptions& options,
                   const std::string& name)
{
    int positionId = -1, normalId = -1;
    const std::string draco =
        encodeFloatMesh(mesh.positions, mesh.normals, mesh.triangles, options, &positionId, &normalId);
    // The accessors describe what a reader decodes: Draco's points and quantised positions.
    const DracoMesh decoded =
        decodeMesh(reinterpret_cast<const std::uint8_t*>(draco.data()), draco.size(), path);
    std::array<double, 3> lo, hi;
    lo.fill(std::numeric_limits<double>::infinity());
    hi.fill(-std::numeric_limits<double>::infinity());
    for (std::size_t v = 0; v < decoded.pointCount(); ++v)
        for (std::size_t a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], double(float(decoded.positions[3 * v + a])));
            hi[a] = std::max(hi[a], double(float(decoded.positions[3 * v + a])));
        }
    nlohmann::json attributes = {{"POSITION", 0}}, dracoAttributes = {{"POSITION", positionId}};
    nlohmann::json accessors = nlohmann::json::array();
    accessors.push_back({{"componentType", kFloat},
                         {"count", decoded.pointCount()},
                         {"type", "VEC3"},
                         {"min", lo},
                         {"max", hi}});
    if (normalId >= 0) {
        attributes["NORMAL"] = accessors.size();
        dracoAttributes["NORMAL"] = normalId;
        accessors.push_back({{"componentType", kFloat}, {"count", decoded.pointCount()}, {"type", "VEC3"}});
    }
    const std::size_t indices = accessors.size();
    accessors.push_back({{"componentType", kUnsignedInt},
                         {"count", decoded.triangles.size()},
                         {"type", "SCALAR"}});
    const std::size_t binBytes = (draco.size() + 3) / 4 * 4;
    const nlohmann::json gltf = {
        {"asset", {{"version", "2.0"}, {"generator", "brickcast"}}},
        {"extensionsUsed", {"KHR_draco_mesh_compression"}},
        {"extensionsRequired", {"KHR_draco_mesh_compression"}},
        {"scene", 0},
        {"scenes", {{{"nodes", {0}}}}},
        {"nodes", {{{"mesh", 0}, {"name", name}}}},
        {"meshes",
         {{{"name", name},
           {"primitives",
            {{{"attributes", attributes},
              {"indices", indices},
              {"mode", kTriangles},
              {"extensions",
               {{"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", dracoAttributes}}}}}}}}}}},
        {"accessors", accessors},
        {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", draco.size()}}}},
        {"buffers", {{{"byteLength", binBytes}}}}};
    std::string json = gltf.dump();
    json.resize((json.size() + 3) / 4 * 4, ' ');
    std::string bin = draco;
    bin.resize(binBytes, '\0');
    std::string out;
    putU32(out, kMagic);
    putU32(out, 2);
    putU32(out, std::uint32_t(12 + 8 + json.size() + 8 + bin.size()));
    putU32(out, std::uint32_t(json.size()));
    putU32(out, kJsonChunk);
    out += json;
    putU32(out, std::uint32_t(bin.size()));
    putU32(out, kBinChunk);
    out += bin;
    writeAtomically(path, [&](const std::string& tmp) {
        writeBytes(tmp, out, path + ": cannot write");
    });
    return {out.size(), decoded.triangleCount(), decoded.pointCount()};
}

GlbContents readGlb(const std::string& path)
{
    const std::string bytes = readBytes(path);
    if (bytes.size() < 28 || getU32(bytes, 0) != kMagic || getU32(bytes, 4) != 2)
        throw FormatError(path + ": not a glTF 2.0 binary (magic \"glTF\", version 2)");
    if (getU32(bytes, 8) != bytes.size())
        throw FormatError(path + ": its header gives " + std::to_string(getU32(bytes, 8)) +
                          " bytes, the file has " + std::to_string(bytes.size()));
    const std::uint32_t jsonLen = getU32(bytes, 12);
    if (getU32(bytes, 16) != kJsonChunk || 20 + std::size_t(jsonLen) + 8 > bytes.size())
        throw FormatError(path + ": the first chunk is not a whole JSON chunk");
    GlbContents c;
    c.json = bytes.substr(20, jsonLen);
    const std::size_t binAt = 20 + std::size_t(jsonLen);
    const std::uint32_t binLen = getU32(bytes, binAt);
    if (getU32(bytes, binAt + 4) != kBinChunk || binAt + 8 + binLen > bytes.size())
        throw FormatError(path + ": the second chunk is not a whole BIN chunk");
    const nlohmann::json gltf = parseJson(c.json, path);
    const nlohmann::json& view =
        gltf.at("bufferViews").at(gltf.at("meshes").at(0).at("primitives").at(0).at("extensions")
                                      .at("KHR_draco_mesh_compression").at("bufferView").get<std::size_t>());
    const std::size_t off = view.value("byteOffset", std::size_t(0)), len = view.at("byteLength");
    if (off + len > binLen) throw FormatError(path + ": the Draco buffer view lies past the BIN chunk");
    c.mesh = decodeMesh(reinterpret_cast<const std::uint8_t*>(bytes.data() + binAt + 8 + off), len, path);
    return c;
}

}  // namespace brickcast::mesh
