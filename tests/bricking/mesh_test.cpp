// SPDX-License-Identifier: MIT
// Iso-surface meshes of stores: Draco round trips, closed surfaces across bricks at every level,
// neuroglancer's layout rules, the glTF binary, normals, non-finite voxels and bad options.
#include "mesh/glb_writer.h"
#include "mesh/mesh_folder.h"

#include "sources/slice_source.h"
#include "core/error.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace brickcast {
namespace {

namespace fs = std::filesystem;
using mesh::DracoMesh;
using mesh::MeshFolder;

/// A ball: value r - |x - c| (inside high), radius and centre off the voxel lattice so that no
/// voxel lies exactly on the surface.
Volume ball(std::size_t n, double r, std::array<double, 3> c)
{
    Volume v({n, n, n}, ValueType::F32);
    for (std::size_t k = 0; k < n; ++k)
        for (std::size_t j = 0; j < n; ++j)
            for (std::size_t i = 0; i < n; ++i)
                v.set(i, j, k, r - std::sqrt((i - c[0]) * (i - c[0]) + (j - c[1]) * (j - c[1]) +
                                             (k - c[2]) * (k - c[2])));
    return v;
}

/// Counts of a triangle mesh's edges, from (vertex, vertex) pairs in triangle order.
struct EdgeCheck {
    std::map<std::pair<std::size_t, std::size_t>, int> directed;
    std::size_t triangles = 0;
    std::set<std::size_t> vertices;
    void add(std::size_t a, std::size_t b, std::size_t c)
    {
        ++triangles;
        for (auto [u, v] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
            ++directed[{u, v}];
            vertices.insert(u);
        }
    }
    /// Every edge in exactly two triangles, once each way (closed and consistently turned).
    std::size_t badEdges() const
    {
        std::size_t bad = 0;
        for (const auto& [e, n] : directed) {
            auto back = directed.find({e.second, e.first});
            if (n != 1 || back == directed.end() || back->second != 1) ++bad;
        }
        return bad;
    }
    long long euler() const
    {
        return (long long)vertices.size() - (long long)(directed.size() / 2) + (long long)triangles;
    }
};

/// Fragment @p i of level @p lod as stored: integer positions (empty where it has no bytes).
DracoMesh storedFragment(const MeshFolder& f, std::size_t lod, std::size_t i)
{
    const std::string bytes = f.fragmentBytes(lod, i);
    if (bytes.empty()) return {};
    return mesh::decodeMesh(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), "fragment");
}

class MeshTest : public testing::ScratchDirTest {
protected:
    std::unique_ptr<BrickStore> store(const Volume& v, int brickSize = 8)
    {
        ConvertOptions opt;
        opt.brickSize = brickSize;
        opt.progress = false;
        auto src = volumeSource(v);
        convertToStore(*src, path("s"), opt);
        return BrickStore::open(path("s"));
    }
    mesh::MeshReport meshes(const BrickStore& s, mesh::MeshOptions opt, const std::string& name = "m")
    {
        opt.progress = false;
        return mesh::writeMeshes(s, path(name), opt);
    }
    /// The surface 0 of a ball of 45^3 in bricks of 8 (6^3 bricks at level 0, the last ones
    /// partial, down to one brick) as the folder "m"; its store in @p s.
    MeshFolder ballFolder(std::unique_ptr<BrickStore>& s, mesh::MeshReport* report = nullptr)
    {
        s = store(ball(45, 15.3, {22.37, 21.61, 22.13}));
        mesh::MeshOptions opt;
        opt.iso = 0;
        const mesh::MeshReport rep = meshes(*s, opt);
        if (report) *report = rep;
        return MeshFolder::open(path("m"));
    }
};

TEST_F(MeshTest, DracoRoundTripKeepsEveryTriangleAndPutsPositionsWithinHalfAStep)
{
    const auto s = store(ball(40, 13.3, {19.37, 18.61, 20.13}));
    mesh::MeshOptions opt;
    opt.iso = 0;
    for (int bits : {10, 16}) {
        opt.quantizationBits = bits;
        opt.normals = bits == 16;  // normals as a second attribute must not split positions
        const std::string name = "m" + std::to_string(bits);
        meshes(*s, opt, name);
        const MeshFolder f = MeshFolder::open(path(name));
        const StoreInfo& info = s->info();
        mesh::IsoOptions iso;
        iso.finiteMin = info.valueMin;
        iso.finiteMax = info.valueMax;
        std::size_t checked = 0;
        for (std::size_t lod = 0; lod < f.manifest().lods.size(); ++lod) {
            const double scale = std::ldexp(1.0, int(lod));
            const double halfStep = 0.5 * info.brickSize * scale / (std::ldexp(1.0, bits) - 1);
            const auto& l = f.manifest().lods[lod];
            for (std::size_t i = 0; i < l.positions.size(); ++i) {
                const DracoMesh d = f.fragment(lod, i);
                const BrickData b = s->read(*s->record(int(lod), l.positions[i]));
                const mesh::BrickMesh exact = mesh::meshBrick(
                    b.values.data(), info.brickSize, info.apron, info.levels[lod].dims, l.positions[i], iso);
                ASSERT_EQ(d.triangleCount(), exact.triangleCount()) << "lod " << lod << " fragment " << i;
                ASSERT_EQ(d.pointCount(), exact.vertexCount());
                if (exact.empty()) continue;
                // Each decoded point is an exact vertex moved by at most half a step per axis.
                for (std::size_t p = 0; p < d.pointCount(); ++p) {
                    double best = 1e30;
                    for (std::size_t v = 0; v < exact.vertexCount(); ++v) {
                        double dist = 0;
                        for (std::size_t a = 0; a < 3; ++a)
                            dist = std::max(dist, std::abs(d.positions[3 * p + a] -
                                                           (exact.positions[3 * v + a] * scale + (scale - 1) / 2)));
                        best = std::min(best, dist);
                    }
                    ASSERT_LE(best, halfStep * (1 + 1e-9) + 1e-9) << "lod " << lod << " point " << p;
                }
                // The same triangles, turned the same way, at the integer positions neuroglancer's
                // rule gives the exact vertices: the box's origin + x / (2^bits - 1) * its extent.
                const DracoMesh q = storedFragment(f, lod, i);
                const double qmax = std::ldexp(1.0, bits) - 1;
                using Point = std::array<long long, 3>;
                // The smallest of the three rotations: Draco may start a triangle at any corner,
                // and quantisation may give two corners one position.
                auto canonical = [](const std::array<Point, 3>& t) {
                    return std::min({t, std::array<Point, 3>{t[1], t[2], t[0]},
                                     std::array<Point, 3>{t[2], t[0], t[1]}});
                };
                auto exactPoint = [&](std::uint32_t v) {
                    Point x;
                    for (std::size_t a = 0; a < 3; ++a)
                        x[a] = std::llround((exact.positions[3 * v + a] - double(l.positions[i][a]) * info.brickSize) /
                                            info.brickSize * qmax);
                    return x;
                };
                auto decodedPoint = [&](std::uint32_t v) {
                    return Point{std::llround(q.positions[3 * v]), std::llround(q.positions[3 * v + 1]),
                                 std::llround(q.positions[3 * v + 2])};
                };
                std::multiset<std::array<Point, 3>> want, got;
                for (std::size_t t = 0; t < exact.triangleCount(); ++t)
                    want.insert(canonical({exactPoint(exact.triangles[3 * t]), exactPoint(exact.triangles[3 * t + 1]),
                                           exactPoint(exact.triangles[3 * t + 2])}));
                for (std::size_t t = 0; t < q.triangleCount(); ++t)
                    got.insert(canonical({decodedPoint(q.triangles[3 * t]), decodedPoint(q.triangles[3 * t + 1]),
                                          decodedPoint(q.triangles[3 * t + 2])}));
                EXPECT_TRUE(got == want) << bits << " bits, lod " << lod << " fragment " << i;
                // What neuroglancer's decoder requires of a fragment.
                EXPECT_TRUE(d.integerPositions);
                EXPECT_EQ(d.positionValues, d.pointCount());
                ++checked;
            }
        }
        EXPECT_GT(checked, 8u);
    }
}

/// The decoded fragments of one level as one mesh: points inside a fragment stay its own, points
/// on a fragment's faces (quantised to 0 or the top) are welded by their exact position.
EdgeCheck levelMesh(const MeshFolder& f, std::size_t lod)
{
    EdgeCheck e;
    std::map<std::array<double, 3>, std::size_t> boundary;
    std::size_t next = 0;
    const double qmax = std::ldexp(1.0, f.quantizationBits()) - 1;
    const auto& l = f.manifest().lods[lod];
    for (std::size_t i = 0; i < l.positions.size(); ++i) {
        const DracoMesh q = storedFragment(f, lod, i);
        std::vector<std::size_t> id(q.pointCount());
        for (std::size_t p = 0; p < q.pointCount(); ++p) {
            const double* x = &q.positions[3 * p];
            const bool onFace = std::any_of(x, x + 3, [&](double c) { return c == 0 || c == qmax; });
            if (!onFace) {
                id[p] = next++;
                continue;
            }
            auto [it, fresh] = boundary.emplace(f.modelPosition(lod, i, x), next);
            if (fresh) ++next;
            id[p] = it->second;
        }
        for (std::size_t t = 0; t < q.triangleCount(); ++t)
            e.add(id[q.triangles[3 * t]], id[q.triangles[3 * t + 1]], id[q.triangles[3 * t + 2]]);
    }
    return e;
}

TEST_F(MeshTest, AClosedSurfaceStaysClosedAcrossBricksAtEveryLevel)
{
    std::unique_ptr<BrickStore> s;
    const MeshFolder f = ballFolder(s);
    ASSERT_EQ(f.manifest().lods.size(), s->info().levels.size());
    ASSERT_GE(f.manifest().lods.size(), 3u);
    for (std::size_t lod = 0; lod < f.manifest().lods.size(); ++lod) {
        const EdgeCheck e = levelMesh(f, lod);
        ASSERT_GT(e.triangles, 0u) << "lod " << lod;
        EXPECT_EQ(e.badEdges(), 0u) << "lod " << lod;
        EXPECT_EQ(e.euler(), 2) << "lod " << lod;
    }
    // Pieces of more than one brick were joined at level 0.
    EXPECT_GT(f.manifest().lods[0].positions.size(), 8u);
}

TEST_F(MeshTest, CoarseFragmentsSplitOnTheirOctantsAsNeuroglancerNeeds)
{
    std::unique_ptr<BrickStore> s;
    const MeshFolder f = ballFolder(s);
    // neuroglancer's rule: a coordinate below the partition point is in the low half, above it
    // in the high half, on it in both; every triangle must fit one octant.
    const std::uint32_t split = ((1u << f.quantizationBits()) - 1) / 2 + 1;
    std::size_t triangles = 0;
    for (std::size_t lod = 1; lod < f.manifest().lods.size(); ++lod)
        for (std::size_t i = 0; i < f.manifest().lods[lod].positions.size(); ++i) {
            const DracoMesh q = storedFragment(f, lod, i);
            for (std::size_t t = 0; t < q.triangleCount(); ++t) {
                unsigned mask = 0xFF;
                for (int k = 0; k < 3; ++k) {
                    const double* x = &q.positions[3 * q.triangles[3 * t + std::size_t(k)]];
                    for (int a = 0; a < 3; ++a) {
                        unsigned half = 0;
                        for (unsigned o = 0; o < 8; ++o) half |= ((o >> a) & 1u) ? (1u << o) : 0;
                        if (x[a] < split) mask &= ~half;
                        if (x[a] > split) mask &= half;
                    }
                }
                EXPECT_NE(mask, 0u) << "lod " << lod << " fragment " << i << " triangle " << t;
                ++triangles;
            }
        }
    EXPECT_GT(triangles, 100u);
}

TEST_F(MeshTest, TheManifestListsFragmentsInZOrderWithEveryParent)
{
    std::unique_ptr<BrickStore> s;
    mesh::MeshReport rep;
    const MeshFolder f = ballFolder(s, &rep);  // open() checks Z order and the data file's size
    const auto& lods = f.manifest().lods;
    EXPECT_EQ(lods.back().positions.size(), 1u);  // one root
    for (std::size_t lod = 0; lod + 1 < lods.size(); ++lod)
        for (const auto& p : lods[lod].positions) {
            const std::array<std::uint32_t, 3> parent = {p[0] / 2, p[1] / 2, p[2] / 2};
            EXPECT_NE(std::find(lods[lod + 1].positions.begin(), lods[lod + 1].positions.end(), parent),
                      lods[lod + 1].positions.end())
                << "lod " << lod;
        }
    std::uint64_t triangles = 0;
    for (std::size_t lod = 0; lod < lods.size(); ++lod)
        for (std::size_t i = 0; i < lods[lod].positions.size(); ++i)
            triangles += f.fragment(lod, i).triangleCount();
    EXPECT_EQ(triangles, rep.triangles());
    EXPECT_EQ(f.info().at("vertex_quantization_bits"), 16);
    EXPECT_EQ(f.details().at("levels").size(), lods.size());
    // Empty bricks of level 0 have no fragment.
    EXPECT_LT(lods[0].positions.size(), s->info().levels[0].brickCount());
}

TEST_F(MeshTest, TheGlbFileHoldsTheLevelWeldedIntoOneClosedMesh)
{
    Volume v = ball(45, 15.3, {22.37, 21.61, 22.13});
    const auto s = store(v);
    mesh::MeshOptions opt;
    opt.iso = 0;
    opt.normals = true;
    opt.glbPath = path("level1.glb");
    opt.glbLevel = 1;
    const mesh::MeshReport rep = meshes(*s, opt);
    const mesh::GlbContents g = mesh::readGlb(opt.glbPath);
    EXPECT_EQ(g.mesh.triangleCount(), rep.levels[1].triangles);
    EXPECT_EQ(rep.glbTriangles, rep.levels[1].triangles);
    const nlohmann::json j = nlohmann::json::parse(g.json);
    EXPECT_EQ(j.at("extensionsRequired").at(0), "KHR_draco_mesh_compression");
    EXPECT_EQ(j.at("accessors").at(0).at("count"), g.mesh.pointCount());
    EdgeCheck e;
    for (std::size_t t = 0; t < g.mesh.triangleCount(); ++t)
        e.add(g.mesh.triangles[3 * t], g.mesh.triangles[3 * t + 1], g.mesh.triangles[3 * t + 2]);
    EXPECT_EQ(e.badEdges(), 0u);
    EXPECT_EQ(e.euler(), 2);
    // Normals point away from the centre (values fall outwards); positions in physical units,
    // level-1 voxel centres at 2j + 1/2 of level 0.
    ASSERT_EQ(g.mesh.normals.size(), g.mesh.positions.size());
    for (std::size_t p = 0; p < g.mesh.pointCount(); ++p) {
        double r[3], len = 0, dot = 0;
        for (std::size_t a = 0; a < 3; ++a) {
            r[a] = g.mesh.positions[3 * p + a] - std::array<double, 3>{22.37, 21.61, 22.13}[a];
            len += r[a] * r[a];
            dot += r[a] * g.mesh.normals[3 * p + a];
        }
        len = std::sqrt(len);
        EXPECT_NEAR(len, 15.3, 1.0);
        EXPECT_GT(dot / len, 0.9) << "point " << p;
    }
}

TEST_F(MeshTest, NonFiniteVoxelsAreReadAsTheRendererReadsThem)
{
    Volume v = ball(40, 13.3, {19.37, 18.61, 20.13});
    // NaN inside the ball (read as the lowest value: a cavity), +Inf outside it (read as the
    // highest: a small solid), -Inf in the centre.
    v.set(24, 18, 20, std::nan(""));
    v.set(3, 4, 5, INFINITY);
    v.set(16, 19, 19, -INFINITY);
    const auto s = store(v);
    mesh::MeshOptions opt;
    opt.iso = 0;
    opt.normals = true;
    opt.glbPath = path("l0.glb");
    meshes(*s, opt);
    const mesh::GlbContents g = mesh::readGlb(opt.glbPath);
    for (double x : g.mesh.positions) ASSERT_TRUE(std::isfinite(x));
    for (float x : g.mesh.normals) ASSERT_TRUE(std::isfinite(x));
    EdgeCheck e;
    for (std::size_t t = 0; t < g.mesh.triangleCount(); ++t)
        e.add(g.mesh.triangles[3 * t], g.mesh.triangles[3 * t + 1], g.mesh.triangles[3 * t + 2]);
    EXPECT_EQ(e.badEdges(), 0u);
    // Four spheres: the ball, the cavities of the NaN and the -Inf voxels, the solid of the +Inf.
    EXPECT_EQ(e.euler(), 2 * 4);
}

TEST_F(MeshTest, BadOptionsAndOutputsAreRefusedNamingThem)
{
    const auto s = store(ball(20, 6.3, {9.4, 9.6, 9.2}));
    mesh::MeshOptions opt;
    opt.iso = 0;
    opt.quantizationBits = 12;
    EXPECT_THROW(meshes(*s, opt), OptionError);
    opt.quantizationBits = 16;
    opt.glbPath = path("x.glb");
    opt.glbLevel = 7;
    EXPECT_THROW(meshes(*s, opt), OptionError);
    opt.glbPath.clear();
    meshes(*s, opt);
    try {
        meshes(*s, opt);
        ADD_FAILURE() << "an existing folder was replaced without force";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("already exists"), std::string::npos) << e.what();
    }
    opt.force = true;
    EXPECT_NO_THROW(meshes(*s, opt));
    fs::create_directory(path("other"));
    std::ofstream(path("other/keep.txt")) << "x";
    EXPECT_THROW(meshes(*s, opt, "other"), ValueError);
    EXPECT_TRUE(fs::exists(path("other/keep.txt")));
    // No surface at this value: the folder holds none; a glTF file of nothing is refused.
    opt.iso = 100;
    const mesh::MeshReport empty = meshes(*s, opt, "empty");
    EXPECT_EQ(empty.triangles(), 0u);
    opt.glbPath = path("none.glb");
    EXPECT_THROW(meshes(*s, opt, "empty2"), ValueError);
    EXPECT_FALSE(fs::exists(path("empty2")));
    EXPECT_FALSE(fs::exists(path("none.glb")));
    // An existing glTF file is kept without force; a quantised store is refused, naming why.
    opt.iso = 0;
    opt.force = false;
    std::ofstream(path("old.glb")) << "x";
    opt.glbPath = path("old.glb");
    EXPECT_THROW(meshes(*s, opt, "g"), ValueError);
    EXPECT_FALSE(fs::exists(path("g")));
    opt.glbPath.clear();
    ConvertOptions q;
    q.progress = false;
    q.quantize = 0.01;
    convertToStore(*volumeSource(ball(20, 6.3, {9.4, 9.6, 9.2})), path("q"), q);
    try {
        meshes(*BrickStore::open(path("q")), opt, "qm");
        ADD_FAILURE() << "a quantised store was meshed";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("quantised"), std::string::npos) << e.what();
    }
    // No temporary folder is left behind.
    for (const auto& entry : fs::directory_iterator(mDir))
        EXPECT_EQ(entry.path().filename().string().find(".tmp-"), std::string::npos) << entry.path();
}

}  // namespace
}  // namespace brickcast
