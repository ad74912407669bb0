// SPDX-License-Identifier: MIT
// Mesh folders: the manifest's binary layout and the reader.
#include "mesh/mesh_folder.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace brickcast::mesh {

namespace {

template <typename T>
void put(std::string& out, T v)
{
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));  // little endian: the only byte order brickcast builds for
    out.append(b, sizeof(T));
}

class Cursor {
public:
    Cursor(const std::string& bytes, const std::string& what) : mBytes(bytes), mWhat(what) {}
    template <typename T>
    T get(const char* field)
    {
        if (mBytes.size() - mPos < sizeof(T))
            throw FormatError(mWhat + ": ends inside " + field + " (byte " + std::to_string(mPos) +
                              " of " + std::to_string(mBytes.size()) + ")");
        T v;
        std::memcpy(&v, mBytes.data() + mPos, sizeof(T));
        mPos += sizeof(T);
        return v;
    }
    std::size_t left() const { return mBytes.size() - mPos; }

private:
    const std::string& mBytes;
    const std::string& mWhat;
    std::size_t mPos = 0;
};

}  // namespace

std::uint64_t mortonKey(const std::array<std::uint32_t, 3>& p)
{
    std::uint64_t key = 0;
    for (int bit = 0; bit < 21; ++bit)
        for (int a = 0; a < 3; ++a)
            key |= std::uint64_t((p[std::size_t(a)] >> bit) & 1u) << (3 * bit + a);
    return key;
}

std::string Manifest::encode() const
{
    std::string out;
    for (float v : chunkShape) put(out, v);
    for (float v : gridOrigin) put(out, v);
    put(out, std::uint32_t(lods.size()));
    for (float v : lodScales) put(out, v);
    for (const auto& o : vertexOffsets)
        for (float v : o) put(out, v);
    for (const Lod& l : lods) put(out, std::uint32_t(l.positions.size()));
    for (const Lod& l : lods) {
        // [3, n] in C order: every x, then every y, then every z.
        for (int a = 0; a < 3; ++a)
            for (const auto& p : l.positions) put(out, p[std::size_t(a)]);
        for (std::uint32_t s : l.sizes) put(out, s);
    }
    return out;
}

Manifest Manifest::decode(const std::string& bytes, const std::string& what)
{
    Cursor c(bytes, what);
    Manifest m;
    for (float& v : m.chunkShape) v = c.get<float>("chunk_shape");
    for (float& v : m.gridOrigin) v = c.get<float>("grid_origin");
    const std::uint32_t lods = c.get<std::uint32_t>("num_lods");
    if (lods == 0 || lods > 32)
        throw FormatError(what + ": num_lods is " + std::to_string(lods) + ", expected 1 to 32");
    m.lodScales.resize(lods);
    for (float& v : m.lodScales) v = c.get<float>("lod_scales");
    m.vertexOffsets.resize(lods);
    for (auto& o : m.vertexOffsets)
        for (float& v : o) v = c.get<float>("vertex_offsets");
    m.lods.resize(lods);
    for (Lod& l : m.lods) {
        const std::uint32_t n = c.get<std::uint32_t>("num_fragments_per_lod");
        if (std::uint64_t(n) * 16 > c.left())
            throw FormatError(what + ": " + std::to_string(n) + " fragments do not fit in the " +
                              std::to_string(c.left()) + " bytes left");
        l.positions.resize(n);
        l.sizes.resize(n);
    }
    for (Lod& l : m.lods) {
        for (int a = 0; a < 3; ++a)
            for (auto& p : l.positions) p[std::size_t(a)] = c.get<std::uint32_t>("fragment_positions");
        for (std::uint32_t& s : l.sizes) s = c.get<std::uint32_t>("fragment_offsets");
        for (std::size_t i = 1; i < l.positions.size(); ++i)
            if (mortonKey(l.positions[i - 1]) >= mortonKey(l.positions[i]))
                throw FormatError(what + ": fragment_positions are not in Z order (fragment " +
                                  std::to_string(i) + ")");
    }
    if (c.left() != 0)
        throw FormatError(what + ": " + std::to_string(c.left()) + " bytes after the last field");
    return m;
}

MeshFolder MeshFolder::open(const std::string& path)
{
    MeshFolder f;
    f.mPath = path;
    const std::string infoPath = path + "/info", detailsPath = path + "/brickcast.json";
    f.mInfo = readJsonFile(infoPath);
    f.mDetails = readJsonFile(detailsPath);
    JsonObject info(f.mInfo, infoPath, "");
    if (info.string("@type") != "neuroglancer_multilod_draco")
        info.fail("@type", "expected \"neuroglancer_multilod_draco\"");
    f.mBits = int(info.integer("vertex_quantization_bits", 10, 16));
    if (f.mBits != 10 && f.mBits != 16) info.fail("vertex_quantization_bits", "expected 10 or 16");
    JsonObject details(f.mDetails, detailsPath, "");
    details.integer("version", kMeshFormatVersion, kMeshFormatVersion);
    details.number("iso");
    details.integer("brick_size", 4, 256);
    const std::string manifestPath = path + "/1.index";
    f.mManifest = Manifest::decode(readBytes(manifestPath), manifestPath);
    std::uint64_t offset = 0;
    for (const Manifest::Lod& l : f.mManifest.lods) {
        f.mOffsets.emplace_back();
        for (std::uint32_t s : l.sizes) {
            f.mOffsets.back().push_back(offset);
            offset += s;
        }
    }
    std::error_code ec;
    const std::uintmax_t dataBytes = std::filesystem::file_size(path + "/1", ec);
    if (ec) throw IoError(path + "/1: cannot read its size (" + ec.message() + ")");
    if (dataBytes != offset)
        throw FormatError(path + "/1: holds " + std::to_string(dataBytes) + " bytes, the manifest " +
                          manifestPath + " lists " + std::to_string(offset));
    f.mDataBytes = offset;
    return f;
}

double MeshFolder::iso() const { return mDetails.at("iso").get<double>(); }
int MeshFolder::brickSize() const { return mDetails.at("brick_size").get<int>(); }

std::string MeshFolder::fragmentBytes(std::size_t lod, std::size_t index) const
{
    const std::uint32_t size = mManifest.lods.at(lod).sizes.at(index);
    std::string bytes(size, '\0');
    std::ifstream in(mPath + "/1", std::ios::binary);
    in.seekg(std::streamoff(mOffsets.at(lod).at(index)));
    in.read(bytes.data(), std::streamsize(size));
    if (!in)
        throw IoError(mPath + "/1: cannot read fragment " + std::to_string(index) + " of level " +
                      std::to_string(lod));
    return bytes;
}

std::array<double, 3> MeshFolder::modelPosition(std::size_t lod, std::size_t index,
                                                const double q[3]) const
{
    const auto& p = mManifest.lods.at(lod).positions.at(index);
    const double scale = std::ldexp(1.0, int(lod)), qmax = std::ldexp(1.0, mBits) - 1;
    std::array<double, 3> out;
    for (std::size_t a = 0; a < 3; ++a)
        out[a] = mManifest.gridOrigin[a] +
                 (double(p[a]) + q[a] / qmax) * double(mManifest.chunkShape[a]) * scale +
                 mManifest.vertexOffsets.at(lod)[a];
    return out;
}

DracoMesh MeshFolder::fragment(std::size_t lod, std::size_t index) const
{
    const std::string bytes = fragmentBytes(lod, index);
    const std::string what = mPath + "/1: fragment " + std::to_string(index) + " of level " +
                             std::to_string(lod);
    if (bytes.empty()) return {};
    DracoMesh m = decodeMesh(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), what);
    if (!m.integerPositions) throw FormatError(what + ": positions are not int32");
    for (std::size_t v = 0; v < m.pointCount(); ++v) {
        const auto model = modelPosition(lod, index, &m.positions[3 * v]);
        for (std::size_t a = 0; a < 3; ++a) m.positions[3 * v + a] = model[a];
    }
    return m;
}

}  // namespace brickcast::mesh
