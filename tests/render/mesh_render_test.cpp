// SPDX-License-Identifier: MIT
// Meshes with the volume: the GLSL path (rasterised surfaces ending rays) against the CPU
// reference (rays intersected with the triangles), in core and out of core; what an opaque or a
// translucent surface does to the volume's light; the sampler at pixel accuracy; a level-0 mesh
// against the volume's own iso-surface; loading mesh files in the volume's physical frame.
#include "render/bricked_raycaster.h"
#include "render/gpu_raycaster.h"
#include "render/mesh_layer.h"

#include "app/point_evaluators.h"
#include "mesh/mesh_folder.h"
#include "sampler/adaptive_sampler.h"
#include "scene/scene.h"
#include "shaders/raycast_layout.h"
#include "testing/gl_fixture.h"
#include "testing/sampler_runs.h"
#include "testing/scenes.h"
#include "testing/scratch_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace brickcast {
namespace {

using testing::pixelCentresD;

/// A ball of radius @p r voxels around the centre of an n^3 volume: value r - distance (inside
/// high), off the lattice so no voxel is exactly 0.
Volume ball(std::size_t n, double r)
{
    Volume v({n, n, n}, ValueType::F32);
    const double c = 0.5 * double(n - 1) + 0.137;
    for (std::size_t k = 0; k < n; ++k)
        for (std::size_t j = 0; j < n; ++j)
            for (std::size_t i = 0; i < n; ++i)
                v.set(i, j, k, r - std::sqrt((i - c) * (i - c) + (j - c + 0.21) * (j - c + 0.21) + (k - c) * (k - c)));
    return v;
}

/// A sphere of radius @p r around @p centre: an octahedron split @p levels times, on the sphere.
MeshSurface sphereMesh(glm::vec3 centre, float r, int levels, glm::vec3 color, float opacity)
{
    std::vector<glm::vec3> p = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    std::vector<std::array<std::uint32_t, 3>> t = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                                   {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
        auto middle = [&](std::uint32_t a, std::uint32_t b) {
            auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            p.push_back(glm::normalize(p[a] + p[b]));
            return mid[key] = std::uint32_t(p.size() - 1);
        };
        std::vector<std::array<std::uint32_t, 3>> next;
        for (auto [a, b, c] : t) {
            const std::uint32_t ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
            next.push_back({a, ab, ca});
            next.push_back({ab, b, bc});
            next.push_back({ca, bc, c});
            next.push_back({ab, bc, ca});
        }
        t = next;
    }
    MeshSurface s;
    for (const glm::vec3& q : p) s.positions.push_back(centre + r * q);
    for (auto [a, b, c] : t) s.triangles.insert(s.triangles.end(), {a, b, c});
    s.color = color;
    s.opacity = opacity;
    return s;
}

/// A square of side @p side facing +z at height @p z, centred on (cx, cy).
MeshSurface square(float cx, float cy, float z, float side, glm::vec3 color, float opacity)
{
    MeshSurface s;
    const float h = side / 2;
    s.positions = {{cx - h, cy - h, z}, {cx + h, cy - h, z}, {cx + h, cy + h, z}, {cx - h, cy + h, z}};
    s.triangles = {0, 1, 2, 0, 2, 3};
    s.color = color;
    s.opacity = opacity;
    return s;
}

void finish(MeshSurface& s) { s.computeNormals(); }

MeshSet scene(float sphereOpacity, float squareOpacity)
{
    MeshSet m;
    m.surfaces.push_back(sphereMesh({0.05f, -0.03f, 0.02f}, 0.22f, 3, {0.9f, 0.5f, 0.2f}, sphereOpacity));
    // In front of the volume for the camera (its box reaches z = 0.5): covers part of the image.
    m.surfaces.push_back(square(-0.25f, 0.2f, 0.7f, 0.5f, {0.2f, 0.8f, 0.4f}, squareOpacity));
    for (MeshSurface& s : m.surfaces) finish(s);
    return m;
}

/// The projected length, in pixels, of every triangle edge (interior ones too: a pixel centre
/// on one can fall to either triangle).
double edgePixels(const MeshSet& m, const CameraFrame& f)
{
    auto project = [&](glm::dvec3 p) {
        const glm::dvec3 rel = p - f.position;
        const double z = glm::dot(rel, f.forward);
        const double x = glm::dot(rel, f.right) / (z * f.halfWidth), y = glm::dot(rel, f.up) / (z * f.halfHeight);
        return glm::dvec2((x + 1) * 0.5 * f.width, (1 - y) * 0.5 * f.height);
    };
    double len = 0;
    for (const MeshSurface& s : m.surfaces)
        for (std::size_t t = 0; t < s.triangleCount(); ++t)
            for (int e = 0; e < 3; ++e)
                len += glm::length(project(glm::dvec3(s.positions[s.triangles[3 * t + std::size_t(e)]])) -
                                   project(glm::dvec3(s.positions[s.triangles[3 * t + std::size_t((e + 1) % 3)]])));
    return len / 2;  // each interior edge is counted twice; silhouettes too few to matter
}

/// Pixels whose colours differ by more than @p tol (those where the two paths met different
/// surfaces); elsewhere the worst difference and eta_rel of @p a against @p b (RGB, the paper's
/// norm).
struct Split {
    std::size_t off = 0;
    double worstElsewhere = 0, etaElsewhere = 0;
};
Split split(const std::vector<RayOutput>& a, const std::vector<RayOutput>& b, double tol)
{
    Split s;
    double num = 0, den = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        double d = 0;
        for (int k = 0; k < 4; ++k) d = std::max(d, std::abs(a[i].color[k] - b[i].color[k]));
        if (d > tol) {
            ++s.off;
            continue;
        }
        s.worstElsewhere = std::max(s.worstElsewhere, d);
        for (int k = 0; k < 3; ++k) {
            num += (a[i].color[k] - b[i].color[k]) * (a[i].color[k] - b[i].color[k]);
            den += b[i].color[k] * b[i].color[k];
        }
    }
    s.etaElsewhere = den > 0 ? std::sqrt(num / den) : 0;
    return s;
}

TransferFunction hazeTf() { return TransferFunction({{-4.0, {0, 0, 0}, 0}, {0.0, {0.4, 0.6, 1.2}, 3}, {6.0, {2, 1, 0.5}, 12}}); }

RenderSettings settings(IntegratorKind kind)
{
    RenderSettings s;
    s.integrator.kind = kind;
    s.integrator.step = 1.0 / 200;
    s.integrator.tolerance = 1e-3;
    s.integrator.hMin = 1.0 / 1024;
    s.integrator.hMax = 1.0 / 32;
    s.effects.meshes = true;
    s.background = {0.1, 0.2, 0.3};
    return s;
}

Camera frontCamera()
{
    Camera c;
    c.position = {0.3, 0.25, 2.4};
    c.lookAt = {0, 0, 0};
    c.fovY = 32;
    return c;
}

// GL rasterises pixel centres with a subpixel grid (llvmpipe: 1/256 pixel), the CPU reference
// intersects exactly: a centre within about 2^-8 px of an edge may fall to another triangle or
// none. The pixels allowed to differ: 4x the expected count, edge length x 2 x 2^-8 x sqrt 2.
std::size_t edgeAllowance(const MeshSet& m, const CameraFrame& f)
{
    return std::size_t(std::ceil(4 * edgePixels(m, f) * 2 * std::ldexp(1.0, -8) * std::sqrt(2.0))) + 2;
}

TEST(MeshRender, GlslEqualsTheCpuReferenceWithSurfacesInAndBeforeTheVolume)
{
    BC_REQUIRE_GL();
    RenderVolume vol(ball(32, 11.3));
    const CameraFrame frame = CameraFrame::make(frontCamera(), 64, 64);
    const auto pts = pixelCentresD(64, 64);
    std::vector<glm::vec2> fpts(pts.begin(), pts.end());
    for (IntegratorKind kind : {IntegratorKind::Fixed, IntegratorKind::StepDoubling})
        for (float opacity : {1.0f, 0.45f}) {
            MeshSet meshes = scene(opacity, opacity);
            RenderSettings s = settings(kind);
            s.effects.shading = opacity < 1;
            CpuRaycaster cpu(vol, hazeTf(), s);
            cpu.setMeshes(&meshes);
            GpuRaycaster gpu(vol, hazeTf(), s);
            gpu.setMeshes(meshes);
            const auto c = cpu.castPoints(frame, pts);
            const auto g = gpu.castPoints(frame, fpts);
            std::size_t hits = 0;
            for (const RayOutput& r : c) hits += (r.flags & BC_FLAG_HIT_MESH) ? 1 : 0;
            EXPECT_GT(hits, 400u);
            const Split d = split(g, c, 2e-3);
            EXPECT_LE(d.off, edgeAllowance(meshes, frame)) << "opacity " << opacity;
            EXPECT_LE(d.etaElsewhere, 1e-4);
            // The same frame again draws nothing new.
            gpu.castPoints(frame, fpts);
            EXPECT_EQ(gpu.meshLayer()->passes(), 1u);
        }
}

class MeshStoreTest : public testing::ScratchDirTest {
protected:
    /// @p v as the store "s", in bricks of @p brickSize.
    std::unique_ptr<BrickStore> storeOf(const Volume& v, int brickSize)
    {
        ConvertOptions opt;
        opt.brickSize = brickSize;
        opt.progress = false;
        convertToStore(*volumeSource(v), path("s"), opt);
        return BrickStore::open(path("s"));
    }
    /// @p store's iso-surface 0 as the mesh folder "m" (replaced).
    void meshFolder(const BrickStore& store, bool normals = false)
    {
        mesh::MeshOptions mo;
        mo.progress = false;
        mo.normals = normals;
        mo.force = true;
        mesh::writeMeshes(store, path("m"), mo);
    }
};

TEST(MeshRender, TheSamplerRefinesAlongASurfacesSilhouette)
{
    // An opaque sphere before an empty volume on a flat background (CPU reference): the only
    // edge in the image is the sphere's outline, and the FEM sampler spends its rays there.
    RenderVolume vol(ball(16, 5.3));
    MeshSet meshes;
    meshes.surfaces.push_back(sphereMesh({0, 0, 0}, 0.3f, 4, {0.9f, 0.5f, 0.2f}, 1.0f));
    finish(meshes.surfaces[0]);
    RenderSettings s = settings(IntegratorKind::Fixed);
    CpuRaycaster cpu(vol, TransferFunction({{-100.0, {0, 0, 0}, 0}, {100.0, {0, 0, 0}, 0}}), s);
    cpu.setMeshes(&meshes);
    const int w = 96, h = 96;
    const CameraFrame frame = CameraFrame::make(frontCamera(), w, h);
    app::CpuPointEvaluator eval(cpu, frame);
    AdaptiveSampler sampler(w, h, testing::samplerOptions(Estimator::Fem, 2e-3, 200, 16), eval);
    testing::runToEnd(sampler);
    // Silhouette pixels: their ray meets the sphere and a neighbour's does not, or the reverse.
    std::vector<char> hit(std::size_t(w * h));
    for (int j = 0; j < h; ++j)
        for (int i = 0; i < w; ++i)
            hit[std::size_t(j * w + i)] = meshes.intersect(frame.ray(i + 0.5, j + 0.5), 0).has_value();
    std::vector<int> edge, flat;
    for (int j = 1; j + 1 < h; ++j)
        for (int i = 1; i + 1 < w; ++i) {
            bool differs = false;
            for (int dj = -1; dj <= 1; ++dj)
                for (int di = -1; di <= 1; ++di)
                    differs |= hit[std::size_t((j + dj) * w + i + di)] != hit[std::size_t(j * w + i)];
            (differs ? edge : flat).push_back(sampler.leafSize()[std::size_t(j * w + i)]);
        }
    auto median = [](std::vector<int> v) {
        std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
        return v[v.size() / 2];
    };
    ASSERT_GT(edge.size(), 50u);
    EXPECT_LE(4 * median(edge), median(flat)) << "edge " << median(edge) << " elsewhere " << median(flat);
    EXPECT_LT(sampler.last().rays, std::uint64_t(w * h) / 2);
}

TEST_F(MeshStoreTest, OutOfCoreWithTheFewestSlotsEqualsInCore)
{
    BC_REQUIRE_GL();
    const Volume v = ball(40, 14.3);
    const auto store = storeOf(v, 8);
    RenderVolume vol(v);
    const CameraFrame frame = CameraFrame::make(frontCamera(), 48, 48);
    const auto pts = pixelCentresD(48, 48);
    std::vector<glm::vec2> fpts(pts.begin(), pts.end());
    const MeshSet meshes = scene(0.45f, 0.6f);
    RenderSettings s = settings(IntegratorKind::Fixed);
    GpuRaycaster gpu(vol, hazeTf(), s);
    gpu.setMeshes(meshes);
    const auto in = gpu.castPoints(frame, fpts);
    // The least budget: a few slots, so rays suspend before and behind the surfaces.
    const std::size_t slotBytes = std::size_t(store->info().edge()) * store->info().edge() * store->info().edge() * 4;
    BrickedRaycaster br(*store, hazeTf(), s, Lod::Full, BrickPool::kMinSlots * slotBytes, 64 << 20);
    br.setMeshes(meshes);
    const auto out = br.castPoints(frame, fpts);
    EXPECT_GT(br.stats().passes, 2u);
    EXPECT_LE(testing::maxColorDiff(in, out), 1e-5);
}

/// A square covering the image in front of the ball's volume, of opacity @p alpha, rendered by
/// the GLSL path at 32^2; what its pixels should be: the square's shading along each ray.
struct FrontSquare {
    explicit FrontSquare(float alpha) : vol(ball(32, 11.3)), frame(CameraFrame::make(frontCamera(), 32, 32))
    {
        m.surfaces.push_back(square(0, 0, 0.8f, 3.0f, {0.3f, 0.6f, 0.9f}, alpha));
        finish(m.surfaces[0]);
        pts = pixelCentresD(32, 32);
        fpts.assign(pts.begin(), pts.end());
        GpuRaycaster gpu(vol, hazeTf(), s);
        gpu.setMeshes(m);
        rays = gpu.castPoints(frame, fpts);
    }
    double surface(std::size_t i, int channel) const
    {
        const double c = std::abs(frame.ray(pts[i].x, pts[i].y).dir.z);
        const ShadingSettings& sh = s.shading;
        return glm::dvec3(0.3, 0.6, 0.9)[channel] * (sh.ambient + sh.diffuse * c) + sh.specular * std::pow(c, sh.shininess);
    }
    RenderVolume vol;
    MeshSet m;
    CameraFrame frame;
    std::vector<glm::dvec2> pts;
    std::vector<glm::vec2> fpts;
    RenderSettings s = settings(IntegratorKind::Fixed);
    std::vector<RayOutput> rays;
};

TEST(MeshRender, AnOpaqueSurfaceBeforeTheVolumeHidesIt)
{
    BC_REQUIRE_GL();
    const FrontSquare f(1.0f);
    for (std::size_t i = 0; i < f.rays.size(); ++i) {
        for (int k = 0; k < 3; ++k) ASSERT_NEAR(f.rays[i].color[k], f.surface(i, k), 1e-5) << "pixel " << i;
        EXPECT_EQ(f.rays[i].color.a, 1.0);
        EXPECT_EQ(f.rays[i].samples, 0u);  // the volume lies behind the surface: never sampled
        EXPECT_TRUE(f.rays[i].flags & BC_FLAG_HIT_MESH);
    }
}

TEST(MeshRender, ATranslucentSurfaceBeforeTheVolumeLetsItsShareOfTheVolumeThrough)
{
    BC_REQUIRE_GL();
    const float alpha = 0.35f;
    const FrontSquare f(alpha);
    RenderSettings bare = f.s;
    bare.effects.meshes = false;
    const auto volumeOnly = GpuRaycaster(f.vol, hazeTf(), bare).castPoints(f.frame, f.fpts);
    for (std::size_t i = 0; i < f.rays.size(); ++i) {
        // C = alpha * surface + (1 - alpha) * (the volume's image, background included).
        for (int k = 0; k < 3; ++k)
            ASSERT_NEAR(f.rays[i].color[k], alpha * f.surface(i, k) + (1 - alpha) * volumeOnly[i].color[k], 2e-5)
                << "pixel " << i;
        EXPECT_NEAR(f.rays[i].color.a, alpha + (1 - alpha) * volumeOnly[i].color.a, 2e-5);
    }
}

TEST(MeshRender, TheSamplerAtPixelAccuracyEqualsThePerPixelImage)
{
    BC_REQUIRE_GL();
    RenderVolume vol(ball(24, 8.3));
    const MeshSet meshes = scene(0.7f, 1.0f);
    const CameraFrame frame = CameraFrame::make(frontCamera(), 40, 28);
    RenderSettings s = settings(IntegratorKind::Fixed);
    GpuRaycaster gpu(vol, hazeTf(), s);
    gpu.setMeshes(meshes);
    const auto full = gpu.castPoints(frame, pixelCentres(40, 28));
    app::GpuPointEvaluator eval(gpu, frame);
    AdaptiveSampler sampler(40, 28, testing::samplerOptions(Estimator::Fem, 0.0, 30, 8), eval);
    testing::runToEnd(sampler);
    for (std::size_t i = 0; i < full.size(); ++i) ASSERT_EQ(sampler.image()[i], full[i].color) << "pixel " << i;
}

TEST_F(MeshStoreTest, ALevelZeroMeshLiesWithinAVoxelOfTheVolumesIsoSurface)
{
    const Volume v = ball(40, 13.3);
    const auto store = storeOf(v, 16);
    meshFolder(*store);
    MeshSpec spec;
    spec.source = path("m");
    MeshPlacement where;
    where.dims = v.dims();
    const MeshSet meshes = MeshSet::load({spec}, where);
    RenderVolume vol(v);
    const double voxel = vol.voxelSize().x;
    const CameraFrame frame = CameraFrame::make(frontCamera(), 48, 48);
    std::size_t hits = 0;
    for (const glm::dvec2& p : pixelCentresD(48, 48)) {
        const Ray ray = frame.ray(p.x, p.y);
        const auto hit = meshes.intersect(ray, 0);
        if (!hit) continue;
        ++hits;
        // The volume's (trilinear) surface crosses the normal through the hit within a voxel.
        const glm::dvec3 at = ray.origin + hit->t * ray.dir;
        const double a = vol.sample(at - voxel * hit->normal), b = vol.sample(at + voxel * hit->normal);
        EXPECT_LT(a * b, 0) << "pixel (" << p.x << ", " << p.y << "): " << a << " and " << b;
    }
    EXPECT_GT(hits, 300u);
    // The iso-surface effect of the CPU reference meets the surface at the same pixels, but at
    // its silhouette (a pixel whose neighbour differs).
    RenderSettings iso;
    iso.effects.isoSurface = true;
    iso.iso.value = 0;
    iso.integrator.step = 1.0 / 400;
    const auto isoRays = CpuRaycaster(vol, hazeTf(), iso).castPoints(frame, pixelCentresD(48, 48));
    std::vector<char> meshHit(48 * 48), isoHit(48 * 48);
    for (int j = 0; j < 48; ++j)
        for (int i = 0; i < 48; ++i) {
            meshHit[std::size_t(j * 48 + i)] = meshes.intersect(frame.ray(i + 0.5, j + 0.5), 0).has_value();
            isoHit[std::size_t(j * 48 + i)] = (isoRays[std::size_t(j * 48 + i)].flags & BC_FLAG_HIT_ISO) != 0;
        }
    for (int j = 1; j < 47; ++j)
        for (int i = 1; i < 47; ++i) {
            const std::size_t p = std::size_t(j * 48 + i);
            if (meshHit[p] == isoHit[p]) continue;
            bool silhouette = false;
            for (int dj = -1; dj <= 1; ++dj)
                for (int di = -1; di <= 1; ++di) silhouette |= meshHit[std::size_t((j + dj) * 48 + i + di)] != meshHit[p];
            EXPECT_TRUE(silhouette) << "pixel (" << i << ", " << j << "): mesh " << int(meshHit[p]) << ", iso " << int(isoHit[p]);
        }
    // With the volume's gradient stored (--normals), those are the vertex normals: outwards.
    meshFolder(*store, true);
    const MeshSet withNormals = MeshSet::load({spec}, where);
    const MeshSurface& m = withNormals.surfaces.at(0);
    ASSERT_EQ(m.vertexNormals.size(), m.positions.size());
    const glm::dvec3 centre = -0.5 * vol.extent() + (glm::dvec3(0.5 * 39 + 0.137, 0.5 * 39 + 0.137 - 0.21, 0.5 * 39 + 0.137) + 0.5) / 40.0 * vol.extent();
    for (std::size_t k = 0; k < m.positions.size(); ++k)
        ASSERT_GT(glm::dot(glm::normalize(glm::dvec3(m.positions[k]) - centre), glm::dvec3(m.vertexNormals[k])), 0.95) << k;
}

TEST_F(MeshStoreTest, FootprintLevelOfDetailPicksCoarserFragmentsFartherAwayAndGlslAgrees)
{
    const Volume v = ball(64, 27.3);
    meshFolder(*storeOf(v, 8));
    MeshSpec spec;
    spec.source = path("m");
    spec.footprint = true;
    MeshPlacement where;
    where.dims = v.dims();
    MeshSet meshes = MeshSet::load({spec}, where);
    auto levels = [&](const Camera& cam, int size) {
        meshes.select(CameraFrame::make(cam, size, size));
        std::set<std::size_t> l;
        for (const auto& f : meshes.surfaces[0].fragments) l.insert(f.first);
        return l;
    };
    // Up close at 256 pixels a level-0 voxel is about a pixel: level 0 near the camera. From far
    // away at 16 pixels only coarse levels, the coarsest (one fragment) at the end.
    Camera nearCam = frontCamera();
    nearCam.position = {0.1, 0.1, 0.9};
    const auto nearLevels = levels(nearCam, 256);
    EXPECT_EQ(*nearLevels.begin(), 0u);
    Camera farCam = frontCamera();
    farCam.position = {30, 20, 60};
    const auto farLevels = levels(farCam, 16);
    EXPECT_EQ(farLevels, std::set<std::size_t>{3u});
    EXPECT_GT(meshes.surfaces[0].triangleCount(), 0u);
    // The GLSL path draws the same fragments as the CPU reference intersects.
    BC_REQUIRE_GL();
    RenderVolume vol(v);
    const CameraFrame frame = CameraFrame::make(frontCamera(), 48, 48);
    const auto pts = pixelCentresD(48, 48);
    std::vector<glm::vec2> fpts(pts.begin(), pts.end());
    RenderSettings s = settings(IntegratorKind::Fixed);
    CpuRaycaster cpu(vol, hazeTf(), s);
    cpu.setMeshes(&meshes);
    const auto c = cpu.castPoints(frame, pts);
    GpuRaycaster gpu(vol, hazeTf(), s);
    gpu.setMeshes(meshes);
    const auto g = gpu.castPoints(frame, fpts);
    const Split d = split(g, c, 2e-3);
    EXPECT_LE(d.off, edgeAllowance(meshes, frame));
    EXPECT_LE(d.etaElsewhere, 1e-4);
}

TEST_F(MeshStoreTest, MeshFilesAreReadInTheVolumesPhysicalFrame)
{
    // One triangle in physical units (spacing 2 1 1, origin (10, 0, 0)): voxels (0,0,0), (31,0,0)
    // and (0,15,7) of a 32 x 16 x 8 volume.
    {
        std::ofstream ply(path("t.ply"));
        ply << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
               "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
               "10 0 0\n72 0 0\n10 15 7\n3 0 1 2\n";
    }
    MeshPlacement where;
    where.dims = {32, 16, 8};
    where.spacing = {2, 1, 1};
    where.orientation.origin = {10, 0, 0};
    MeshSpec spec;
    spec.source = path("t.ply");
    const MeshSet m = MeshSet::load({spec}, where);
    ASSERT_EQ(m.surfaces.size(), 1u);
    ASSERT_EQ(m.surfaces[0].triangleCount(), 1u);
    const glm::dvec3 box = volumeExtent(where.dims, where.spacing);
    auto world = [&](glm::dvec3 voxel) {
        return -0.5 * box + (voxel + 0.5) / glm::dvec3(32, 16, 8) * box;
    };
    const glm::dvec3 want[3] = {world({0, 0, 0}), world({31, 0, 0}), world({0, 15, 7})};
    for (int k = 0; k < 3; ++k)
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(m.surfaces[0].positions[std::size_t(k)][a], want[k][a], 1e-6);
    // A mesh folder made from another volume is refused, naming both sizes.
    const Volume v = ball(20, 6.3);
    meshFolder(*storeOf(v, 32));
    spec.source = path("m");
    try {
        MeshSet::load({spec}, where);
        ADD_FAILURE() << "a folder of another volume was loaded";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("32x16x8"), std::string::npos) << e.what();
    }
    spec.level = 9;
    where.dims = v.dims();
    EXPECT_THROW(MeshSet::load({spec}, where), ValueError);
}

}  // namespace
}  // namespace brickcast
