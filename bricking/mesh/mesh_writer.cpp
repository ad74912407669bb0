// SPDX-License-Identifier: MIT
// writeMeshes: every level of a store meshed brick by brick (both cores), each piece quantised to
// its fragment's box and Draco-coded, written in Z order; and one level as a glTF binary.
#include "mesh/glb_writer.h"
#include "core/parallel.h"
#include "mesh/mesh_folder.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/progress.h"
#include "core/stopwatch.h"


#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <unordered_map>
#include <unordered_set>


namespace brickcast::mesh {

namespace fs = std::filesystem;

namespace {

constexpr std::size_t kBatch = 64;  ///< bricks meshed at once (bounds the pieces held)

bool isMeshFolder(const fs::path& p)
{
    std::error_code ec;
    return fs::is_directory(p, ec) && fs::is_regular_file(p / "info", ec) &&
           fs::is_regular_file(p / "1.index", ec) && fs::is_regular_file(p / "brickcast.json", ec);
}

/// One brick's result.
struct Piece {
    std::array<std::uint32_t, 3> coord{};
    std::string draco;
    std::uint64_t triangles = 0, vertices = 0;
    bool meshed = false;
    BrickMesh mesh;  ///< kept only for the glTF level
};

/// A piece's positions as neuroglancer's integers over its fragment's box (B level voxels from
/// coord * B). Vertices on the box's faces land exactly on 0 or 2^bits - 1, so the fragments on
/// both sides of a face share them.
std::vector<std::int32_t> quantise(const BrickMesh& m, const std::array<std::uint32_t, 3>& coord,
                                   int brickSize, int bits)
{
    const double qmax = std::ldexp(1.0, bits) - 1;
    std::vector<std::int32_t> q(m.positions.size());
    for (std::size_t i = 0; i < q.size(); ++i) {
        const double origin = double(coord[i % 3]) * brickSize;
        const double u = (double(m.positions[i]) - origin) / brickSize;
        q[i] = std::int32_t(std::clamp(std::floor(u * qmax + 0.5), 0.0, qmax));
    }
    return q;
}

/// Physical coordinates of stored model position @p x (level-0 voxel centres).
std::array<double, 3> physical(const StoreInfo& s, const double x[3])
{
    std::array<double, 3> out;
    for (std::size_t r = 0; r < 3; ++r) {
        out[r] = s.orientation.origin[r];
        for (std::size_t c = 0; c < 3; ++c) out[r] += s.orientation.axes[r * 3 + c] * s.spacing[c] * x[c];
    }
    return out;
}

nlohmann::json infoJson(const StoreInfo& s, int bits)
{
    nlohmann::json transform = nlohmann::json::array();
    for (std::size_t r = 0; r < 3; ++r) {
        for (std::size_t c = 0; c < 3; ++c) transform.push_back(s.orientation.axes[r * 3 + c] * s.spacing[c]);
        transform.push_back(s.orientation.origin[r]);
    }
    return {{"@type", "neuroglancer_multilod_draco"},
            {"vertex_quantization_bits", bits},
            {"transform", transform},
            {"lod_scale_multiplier", 1.0}};
}

/// The level kept for the glTF file: the pieces welded where they share voxel edges.
class WeldedLevel {
public:
    WeldedLevel(const StoreInfo& s, int level) : mStore(s), mScale(std::ldexp(1.0, level)) {}
    void add(const BrickMesh& m)
    {
        std::vector<std::uint32_t> id(m.vertexCount());
        for (std::size_t v = 0; v < id.size(); ++v) {
            auto [it, fresh] = mIndex.emplace(m.edgeKeys[v], std::uint32_t(mMesh.positions.size() / 3));
            id[v] = it->second;
            if (!fresh) continue;
            double x[3];
            for (std::size_t a = 0; a < 3; ++a) x[a] = m.positions[3 * v + a] * mScale + (mScale - 1) / 2;
            for (double p : physical(mStore, x)) mMesh.positions.push_back(float(p));
            if (!m.normals.empty()) {
                // Normals go by the inverse transpose: axes * diag(1 / spacing).
                double n[3] = {0, 0, 0}, len = 0;
                for (std::size_t r = 0; r < 3; ++r) {
                    for (std::size_t c = 0; c < 3; ++c)
                        n[r] += mStore.orientation.axes[r * 3 + c] * m.normals[3 * v + c] / mStore.spacing[c];
                    len += n[r] * n[r];
                }
                len = std::sqrt(len);
                for (double c : n) mMesh.normals.push_back(float(len > 0 ? c / len : c));
            }
        }
        for (std::uint32_t t : m.triangles) mMesh.triangles.push_back(id[t]);
    }
    const BrickMesh& mesh() const { return mMesh; }

private:
    const StoreInfo& mStore;
    double mScale;
    BrickMesh mMesh;
    std::unordered_map<std::uint64_t, std::uint32_t> mIndex;
};

class Writer {
public:
    Writer(const BrickStore& store, const MeshOptions& opt, const std::string& tmp)
        : mStore(store), mInfo(store.info()), mOpt(opt), mTmp(tmp)
    {
        mIso.iso = opt.iso;
        mIso.normals = opt.normals;
        mIso.finiteMin = mInfo.valueMin;
        mIso.finiteMax = mInfo.valueMax;
        const double b = mInfo.brickSize;
        mManifest.chunkShape = {float(b), float(b), float(b)};
        mManifest.gridOrigin = {0, 0, 0};
    }

    MeshReport run()
    {
        std::uint64_t total = 0;
        for (const LevelInfo& l : mInfo.levels) total += l.brickCount();
        Progress progress("meshing", "bricks", total, mOpt.progress);
        std::ofstream data(mTmp + "/1", std::ios::binary);
        if (!data) throw IoError(mTmp + "/1: cannot create");
        std::unordered_set<std::uint64_t> needed;  ///< parents of the last level's fragments
        std::uint64_t done = 0;
        for (std::size_t k = 0; k < mInfo.levels.size(); ++k) {
            const double scale = std::ldexp(1.0, int(k));
            mManifest.lodScales.push_back(float(scale));
            const float off = float((scale - 1) / 2);
            mManifest.vertexOffsets.push_back({off, off, off});
            if (!mOpt.glbPath.empty() && int(k) == mOpt.glbLevel) mGlb.emplace(mInfo, int(k));
            const bool keep = mGlb && int(k) == mOpt.glbLevel;
            LevelMeshReport rep;
            Manifest::Lod lod;
            std::unordered_set<std::uint64_t> parents;
            const std::vector<std::array<std::uint32_t, 3>> coords = zOrder(mInfo.levels[k]);
            rep.bricks = coords.size();
            for (std::size_t first = 0; first < coords.size(); first += kBatch) {
                checkInterrupt();
                const std::size_t n = std::min(kBatch, coords.size() - first);
                std::vector<Piece> pieces(n);
                parallelFor(0, n, [&](std::size_t i) {
                    pieces[i] = piece(int(k), coords[first + i], keep);
                });
                for (Piece& p : pieces) {
                    rep.bricksMeshed += p.meshed ? 1 : 0;
                    const std::uint64_t key = mortonKey(p.coord);
                    if (p.triangles == 0 && !needed.count(key)) continue;
                    data.write(p.draco.data(), std::streamsize(p.draco.size()));
                    lod.positions.push_back(p.coord);
                    lod.sizes.push_back(std::uint32_t(p.draco.size()));
                    parents.insert(mortonKey({p.coord[0] / 2, p.coord[1] / 2, p.coord[2] / 2}));
                    rep.triangles += p.triangles;
                    rep.vertices += p.vertices;
                    rep.bytes += p.draco.size();
                    rep.uncompressedBytes += p.vertices * (mOpt.normals ? 24 : 12) + p.triangles * 12;
                    if (keep) mGlb->add(p.mesh);
                }
                done += n;
                progress.update(done);
            }
            rep.fragments = lod.positions.size();
            mManifest.lods.push_back(std::move(lod));
            mReport.levels.push_back(rep);
            needed = std::move(parents);
        }
        data.close();
        if (!data) throw IoError(mTmp + "/1: cannot write");
        progress.finish();
        if (mGlb && mGlb->mesh().empty())
            throw ValueError(mOpt.glbPath + ": level " + std::to_string(mOpt.glbLevel) +
                             " has no surface at iso value " + std::to_string(mOpt.iso) +
                             " (the store's values lie in [" + std::to_string(mInfo.valueMin) +
                             ", " + std::to_string(mInfo.valueMax) + "])");
        return mReport;
    }

    /// Writes the glTF file of the level kept (after the folder is in place).
    void writeGlbLevel(MeshReport& report) const
    {
        if (!mGlb) return;
        const GlbReport g = writeGlb(mOpt.glbPath, mGlb->mesh(), mOpt.draco,
                                     "brickcast iso-surface " + std::to_string(mOpt.iso) +
                                         ", level " + std::to_string(mOpt.glbLevel));
        report.glbBytes = g.bytes;
        report.glbTriangles = g.triangles;
    }

    const Manifest& manifest() const { return mManifest; }

private:
    static std::vector<std::array<std::uint32_t, 3>> zOrder(const LevelInfo& l)
    {
        std::vector<std::array<std::uint32_t, 3>> c;
        c.reserve(l.brickCount());
        for (std::uint32_t z = 0; z < l.bricks[2]; ++z)
            for (std::uint32_t y = 0; y < l.bricks[1]; ++y)
                for (std::uint32_t x = 0; x < l.bricks[0]; ++x) c.push_back({x, y, z});
        std::sort(c.begin(), c.end(), [](const auto& a, const auto& b) { return mortonKey(a) < mortonKey(b); });
        return c;
    }

    Piece piece(int level, const std::array<std::uint32_t, 3>& coord, bool keep) const
    {
        Piece p;
        p.coord = coord;
        const BrickRecord r = *mStore.record(level, coord);
        // A brick whose values (apron included) all lie on one side of the iso value holds none
        // of the surface; a non-finite voxel may be read as the volume's lowest value.
        if (r.constant()) return p;
        const bool nonFinite = r.flags & BrickRecord::kNonFinite;
        if (!nonFinite && (r.max < mOpt.iso || r.min >= mOpt.iso)) return p;
        p.meshed = true;
        const BrickData b = mStore.read(r);
        BrickMesh m = meshBrick(b.values.data(), mInfo.brickSize, mInfo.apron,
                                mInfo.levels[std::size_t(level)].dims, coord, mIso);
        p.triangles = m.triangleCount();
        p.vertices = m.vertexCount();
        if (m.empty()) return p;
        p.draco = encodeIntegerMesh(quantise(m, coord, mInfo.brickSize, mOpt.quantizationBits),
                                    m.normals, m.triangles, mOpt.draco);
        if (keep) p.mesh = std::move(m);
        return p;
    }

    const BrickStore& mStore;
    const StoreInfo& mInfo;
    const MeshOptions& mOpt;
    std::string mTmp;
    IsoOptions mIso;
    Manifest mManifest;
    MeshReport mReport;
    std::optional<WeldedLevel> mGlb;
};

void writeFile(const std::string& path, const std::string& bytes)
{
    writeBytes(path, bytes, path + ": cannot write");
    syncToDisk(path);
}

nlohmann::json detailsJson(const BrickStore& store, const MeshOptions& opt, const MeshReport& rep)
{
    const StoreInfo& s = store.info();
    nlohmann::json levels = nlohmann::json::array();
    for (std::size_t k = 0; k < rep.levels.size(); ++k) {
        const LevelMeshReport& l = rep.levels[k];
        const Dims& d = s.levels[k].dims;
        levels.push_back({{"level", k},
                          {"dims", {d.x, d.y, d.z}},
                          {"fragments", l.fragments},
                          {"triangles", l.triangles},
                          {"vertices", l.vertices},
                          {"bytes", l.bytes}});
    }
    std::error_code ec;
    const fs::path abs = fs::absolute(store.path(), ec);
    return {{"format", "brickcast-meshes"},
            {"version", kMeshFormatVersion},
            {"store", ec ? store.path() : abs.lexically_normal().string()},
            {"iso", opt.iso},
            {"brick_size", s.brickSize},
            {"dims", {s.dims.x, s.dims.y, s.dims.z}},
            {"spacing", s.spacing},
            {"normals", opt.normals},
            {"quantization_bits", opt.quantizationBits},
            {"levels", levels}};
}

}  // namespace

std::uint64_t MeshReport::triangles() const
{
    std::uint64_t n = 0;
    for (const LevelMeshReport& l : levels) n += l.triangles;
    return n;
}

std::uint64_t MeshReport::bytes() const
{
    std::uint64_t n = 0;
    for (const LevelMeshReport& l : levels) n += l.bytes;
    return n;
}

std::uint64_t MeshReport::uncompressedBytes() const
{
    std::uint64_t n = 0;
    for (const LevelMeshReport& l : levels) n += l.uncompressedBytes;
    return n;
}

void MeshOptions::validate(const StoreInfo& store) const
{
    if (quantizationBits != 10 && quantizationBits != 16)
        throw OptionError("quantization_bits",
                          "must be 10 or 16 (what neuroglancer reads), not " + std::to_string(quantizationBits));
    if (!std::isfinite(iso)) throw OptionError("iso", "must be a finite number");
    if (draco.compressionLevel < 0 || draco.compressionLevel > 10)
        throw OptionError("compression_level",
                          "must be in [0, 10], not " + std::to_string(draco.compressionLevel));
    if (draco.positionBits < 1 || draco.positionBits > 30)
        throw OptionError("quantization_bits", "must be in [1, 30] for glTF positions");
    if (!glbPath.empty() && (glbLevel < 0 || glbLevel >= int(store.levels.size())))
        throw OptionError("glb_level", "must be a level of the store, 0 to " +
                                           std::to_string(store.levels.size() - 1) + ", not " +
                                           std::to_string(glbLevel));
    if (!glbPath.empty()) {
        // Checked before any work, as the folder is: the glTF file is written after it.
        const fs::path glb(glbPath);
        const fs::path folder = glb.has_parent_path() ? glb.parent_path() : fs::path(".");
        if (!fs::is_directory(folder))
            throw IoError(glbPath + ": the folder " + folder.string() + " does not exist");
        if (fs::exists(glb) && !force) throw ValueError(glbPath + ": already exists (pass --force to replace it)");
    }
    // A quantised store rounds each brick against its own minimum, so a brick's apron need not
    // hold its neighbour's values and the two pieces of a surface would not meet.
    if (store.quantize > 0)
        throw ValueError("the store is quantised (convert --quantize " + std::to_string(store.quantize) +
                         "): its bricks' aprons hold their own rounding of their neighbours' voxels, so "
                         "pieces of the surface would not meet; mesh a store converted without --quantize");
}

MeshReport writeMeshes(const BrickStore& store, const std::string& output, const MeshOptions& opt)
{
    const auto t0 = Clock::now();
    opt.validate(store.info());
    const FolderTarget target =
        checkFolderTarget(output, opt.force, [](const std::string& p) { return isMeshFolder(p); }, "mesh folder",
                          "a folder with info, 1.index and brickcast.json");
    const std::string& path = target.path;
    const std::string tmp = makeTempFolder(target);
    std::error_code ec;
    MeshReport rep;
    try {
        store.checkUnchanged();
        Writer w(store, opt, tmp);
        rep = w.run();
        syncToDisk(tmp + "/1");
        writeFile(tmp + "/1.index", w.manifest().encode());
        writeFile(tmp + "/brickcast.json", detailsJson(store, opt, rep).dump(2) + "\n");
        // Last: the info file makes the folder one neuroglancer reads.
        writeFile(tmp + "/info", infoJson(store.info(), opt.quantizationBits).dump(2) + "\n");
        syncToDisk(tmp);
        checkInterrupt();
        rep.leftover = moveFolderIntoPlace(tmp, path, target.replace, "mesh folder");
        syncToDisk(target.parent);
        w.writeGlbLevel(rep);
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }
    rep.seconds = secondsSince(t0);
    return rep;
}

}  // namespace brickcast::mesh
