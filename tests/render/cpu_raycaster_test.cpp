// SPDX-License-Identifier: MIT
// Analytic and hard cases, on the CPU reference and (where a context exists) the GLSL kernel.
#include "render/cpu_raycaster.h"

#include "sources/generators.h"
#include "render/gpu_raycaster.h"
#include "scene/scene.h"
#include "shaders/raycast_layout.h"
#include "testing/gl_fixture.h"
#include "testing/scenes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace brickcast {
namespace {

using testing::constantTf;
using testing::constantVolume;
using testing::orthoDownZ;
using testing::pixelCentresD;

/// E (1 - e^{-A L}) / A, with its limit E L at A = 0.
double analytic(double e, double a, double len)
{
    return a * len < 1e-12 ? e * len : e * -std::expm1(-a * len) / a;
}

RenderSettings fixedSettings(double step, double termination = 0)
{
    RenderSettings s;
    s.integrator.kind = IntegratorKind::Fixed;
    s.integrator.step = step;
    s.integrator.termination = termination;
    return s;
}

const double kAbsorptions[] = {0.0, 1e-8, 1e-5, 1e-2, 1.0, 10.0, 100.0, 1e4};

TEST(Analytic, ConstantBoxMatchesClosedFormOnCpu)
{
    RenderVolume vol(constantVolume({8, 8, 8}, 0.5));
    CameraFrame frame = CameraFrame::make(orthoDownZ(), 4, 4);
    for (double a : kAbsorptions) {
        const double e = 0.7;
        CpuRaycaster cpu(vol, constantTf(e, a), fixedSettings(1.0 / 37));
        for (const RayOutput& r : cpu.castPoints(frame, pixelCentresD(4, 4))) {
            double expected = analytic(e, a, 1.0);
            ASSERT_TRUE(std::isfinite(r.color.r));
            EXPECT_LE(std::fabs(r.color.r - expected), 1e-6 * expected) << "A = " << a;
            EXPECT_NEAR(r.color.a, -std::expm1(-a), 1e-12) << "A = " << a;
        }
    }
}

TEST(Analytic, ObliqueAndInsideRaysUseTheirPathLength)
{
    RenderVolume vol(constantVolume({8, 8, 8}, 0.5));
    const double e = 1.3, a = 2.0;
    CpuRaycaster cpu(vol, constantTf(e, a), fixedSettings(1.0 / 50));
    // Oblique ray from (0,0,2) through (0.2,0.1,0): crosses z = 0.5 and z = -0.5 inside the box.
    glm::dvec3 d = glm::normalize(glm::dvec3(0.2, 0.1, -2.0));
    double len = 1.0 / std::fabs(d.z);
    RayOutput r = cpu.cast({{0, 0, 2}, d});
    EXPECT_LE(std::fabs(r.color.r - analytic(e, a, len)), 1e-6 * analytic(e, a, len));
    // Camera inside the volume at the centre looking down -z: the path is 0.5 long.
    RayOutput inside = cpu.cast({{0, 0, 0}, {0, 0, -1}});
    EXPECT_LE(std::fabs(inside.color.r - analytic(e, a, 0.5)), 1e-6 * analytic(e, a, 0.5));
    // Axis-parallel ray along x through a box of 16x8x8 voxels (extent 1 x 0.5 x 0.5).
    RenderVolume flat(constantVolume({16, 8, 8}, 0.5));
    CpuRaycaster cpuFlat(flat, constantTf(e, a), fixedSettings(1.0 / 50));
    RayOutput alongX = cpuFlat.cast({{-3, 0.1, -0.2}, {1, 0, 0}});
    EXPECT_LE(std::fabs(alongX.color.r - analytic(e, a, 1.0)), 1e-6 * analytic(e, a, 1.0));
    RayOutput alongZ = cpuFlat.cast({{0.1, 0.1, 3}, {0, 0, -1}});
    EXPECT_LE(std::fabs(alongZ.color.r - analytic(e, a, 0.5)), 1e-6 * analytic(e, a, 0.5));
}

TEST(Analytic, VoxelSpacingSetsTheBoxAspect)
{
    // 8x8x8 voxels with spacing (1, 1, 2): the box is 0.5 x 0.5 x 1 world units.
    Volume v = constantVolume({8, 8, 8}, 0.5);
    Volume spaced(v.dims(), v.type(), {1, 1, 2});
    std::copy(v.bytes(), v.bytes() + v.byteCount(), spaced.bytes());
    RenderVolume vol(std::move(spaced));
    EXPECT_EQ(vol.extent(), glm::dvec3(0.5, 0.5, 1.0));
    const double e = 1.0, a = 1.5;
    CpuRaycaster cpu(vol, constantTf(e, a), fixedSettings(1.0 / 64));
    EXPECT_NEAR(cpu.cast({{0, 0, 3}, {0, 0, -1}}).color.r, analytic(e, a, 1.0), 1e-6);
    EXPECT_NEAR(cpu.cast({{-3, 0, 0}, {1, 0, 0}}).color.r, analytic(e, a, 0.5), 1e-6);
}

TEST(Analytic, GrazingRaysAndCornersAreFiniteAndConsistent)
{
    RenderVolume vol(constantVolume({8, 8, 8}, 0.5));
    const double e = 1.0, a = 3.0;
    RenderSettings s = fixedSettings(1.0 / 40);
    s.background = {0.25, 0.5, 0.75};
    CpuRaycaster cpu(vol, constantTf(e, a), s);
    // Along a face (x = 0.5) and along an edge (x = y = 0.5): the closed box includes them.
    RayOutput face = cpu.cast({{0.5, 0.0, 2}, {0, 0, -1}});
    RayOutput edge = cpu.cast({{0.5, 0.5, 2}, {0, 0, -1}});
    EXPECT_NEAR(face.color.r, analytic(e, a, 1.0) + std::exp(-a) * 0.25, 1e-9);
    EXPECT_NEAR(edge.color.r, analytic(e, a, 1.0) + std::exp(-a) * 0.25, 1e-9);
    // Just outside the face: a miss, background exactly.
    RayOutput outside = cpu.cast({{std::nextafter(0.5, 1.0), 0.0, 2}, {0, 0, -1}});
    EXPECT_EQ(outside.color, glm::dvec4(0.25, 0.5, 0.75, 0.0));
    // Through a corner only (zero-length overlap): a miss.
    glm::dvec3 corner(0.5, 0.5, 0.5);
    glm::dvec3 dir = glm::normalize(glm::dvec3(1, 1, -1));
    RayOutput touch = cpu.cast({corner - 2.0 * dir, dir});
    EXPECT_EQ(touch.color, glm::dvec4(0.25, 0.5, 0.75, 0.0));
    EXPECT_EQ(touch.samples, 0u);
}

TEST(Analytic, EmptyVolumeAndMissesGiveTheBackgroundExactly)
{
    RenderVolume vol(constantVolume({8, 8, 8}, 0.5));
    RenderSettings s = fixedSettings(1.0 / 64);
    s.background = {0.1, 0.2, 0.3};
    CpuRaycaster empty(vol, constantTf(0.0, 0.0), s);
    for (const RayOutput& r :
         empty.castPoints(CameraFrame::make(defaultCamera(), 8, 8), pixelCentresD(8, 8)))
        EXPECT_EQ(r.color, glm::dvec4(0.1, 0.2, 0.3, 0.0));
    Camera away = defaultCamera();
    away.lookAt = 2.0 * away.position;  // looking away from the volume
    CpuRaycaster opaque(vol, constantTf(1.0, 10.0), s);
    for (const RayOutput& r :
         opaque.castPoints(CameraFrame::make(away, 8, 8), pixelCentresD(8, 8))) {
        EXPECT_EQ(r.color, glm::dvec4(0.1, 0.2, 0.3, 0.0));
        EXPECT_EQ(r.flags & BC_FLAG_HIT_BOX, 0u);
    }
}

TEST(Analytic, GlslConstantBoxWithin1e3AndNeverNaN)
{
    BC_REQUIRE_GL();
    RenderVolume vol(constantVolume({8, 8, 8}, 0.5));
    // Orthographic, height 2, 2x2 pixels: the four rays run exactly along the box's vertical
    // edges (x, y = +-0.5), grazing two faces at once. 8x8 pixels: interior rays and misses.
    for (auto [size, height] : {std::pair{2, 2.0}, std::pair{8, 1.0}, std::pair{8, 1.6}}) {
        CameraFrame frame = CameraFrame::make(orthoDownZ(height), size, size);
        auto pts = pixelCentresD(size, size);
        for (double a : kAbsorptions) {
            const double e = 0.7;
            RenderSettings s = fixedSettings(1.0 / 37);
            s.background = {0.0, 0.5, 0.0};
            GpuRaycaster gpu(vol, constantTf(e, a), s);
            std::vector<glm::vec2> fp(pts.begin(), pts.end());
            auto g = gpu.castPoints(frame, fp);
            auto c = CpuRaycaster(vol, constantTf(e, a), s).castPoints(frame, pts);
            for (std::size_t i = 0; i < g.size(); ++i) {
                for (int k = 0; k < 4; ++k) ASSERT_TRUE(std::isfinite(g[i].color[k]));
                EXPECT_EQ(g[i].flags & BC_FLAG_HIT_BOX, c[i].flags & BC_FLAG_HIT_BOX)
                    << "ray " << i;
                if (c[i].flags & BC_FLAG_HIT_BOX) {
                    double expected = analytic(e, a, 1.0);
                    EXPECT_LE(std::fabs(g[i].color.r - expected), 1e-3 * expected)
                        << "A = " << a << " ray " << i;
                    EXPECT_LE(std::fabs(g[i].color.a - c[i].color.a), 1e-5) << "A = " << a;
                } else {
                    EXPECT_EQ(g[i].color, glm::dvec4(0.0, 0.5, 0.0, 0.0))
                        << "miss must be the background exactly";
                }
            }
        }
    }
}

TEST(Analytic, GlslCameraInsideTheVolumeMatchesTheReference)
{
    BC_REQUIRE_GL();
    // Eye at the centre of a Marschner-Lobb volume, looking along -z: every ray starts inside.
    RenderVolume vol(generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32));
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.6, {1, 0.6, 0.3}, 5}, {1.0, {0.3, 0.6, 1}, 12}});
    Camera inside;
    inside.position = {0.05, -0.02, 0.1};
    inside.lookAt = {0.05, -0.02, -1};
    inside.fovY = 100;
    for (IntegratorKind k : {IntegratorKind::Fixed, IntegratorKind::StepDoubling}) {
        RenderSettings s = fixedSettings(1.0 / 128, 1e-4);
        s.integrator.kind = k;
        std::vector<RayOutput> g, c;
        auto cmp = testing::compareGpuCpu(vol, tf, s, CameraFrame::make(inside, 32, 32),
                                          pixelCentresD(32, 32), &g, &c);
        EXPECT_LE(cmp.maxDiff, 2e-3);
        EXPECT_FALSE(cmp.anyNonFinite);
        for (const RayOutput& r : c)
            EXPECT_NE(r.flags & BC_FLAG_HIT_BOX, 0u) << "an eye inside sees the volume everywhere";
    }
}

TEST(NonFinite, NanAndInfVoxelsAreReplacedAndNoPixelIsNaN)
{
    Volume v = generateVolume("marschner-lobb", {16, 16, 16}, ValueType::F32);
    Volume substituted = v;
    ValueStats st = v.stats();
    v.set(3, 4, 5, std::nan(""));
    v.set(8, 8, 8, INFINITY);
    v.set(9, 2, 12, -INFINITY);
    substituted.set(3, 4, 5, st.min);
    substituted.set(8, 8, 8, st.max);
    substituted.set(9, 2, 12, st.min);
    RenderVolume withBad(v), reference(substituted);
    EXPECT_EQ(withBad.sourceStats().nan, 1u);
    EXPECT_EQ(withBad.sourceStats().posInf, 1u);
    EXPECT_EQ(withBad.sourceStats().negInf, 1u);
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.5, {1, 0.5, 0.2}, 4}, {1.0, {2, 2, 2}, 20}});
    RenderSettings s = fixedSettings(1.0 / 64, 1e-4);
    s.effects.shading = true;
    CameraFrame frame = CameraFrame::make(defaultCamera(), 24, 24);
    auto pts = pixelCentresD(24, 24);
    auto a = CpuRaycaster(withBad, tf, s).castPoints(frame, pts);
    auto b = CpuRaycaster(reference, tf, s).castPoints(frame, pts);
    for (std::size_t i = 0; i < a.size(); ++i) {
        for (int k = 0; k < 4; ++k) ASSERT_TRUE(std::isfinite(a[i].color[k]));
        EXPECT_EQ(a[i].color, b[i].color);
    }
}

TEST(NonFinite, GlslImageHasNoNaNOnStiffOrHugeVolumes)
{
    BC_REQUIRE_GL();
    // Huge value range (1e30) with NaN/Inf voxels and extreme opacity.
    Volume v = generateVolume("ct-solid", {20, 20, 20}, ValueType::F32);
    for (std::size_t i = 0; i < v.voxelCount(); i += 7) v.set(i, v.value(i) * 1e30);
    v.set(10, 10, 10, std::nan(""));
    v.set(11, 10, 10, INFINITY);
    RenderVolume vol(std::move(v));
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {1e29, {1e4, 1e4, 1e4}, 1e4}});
    for (bool shading : {false, true}) {
        RenderSettings s = fixedSettings(1.0 / 64, 0);
        s.effects.shading = shading;
        auto cmp = testing::compareGpuCpu(vol, tf, s, CameraFrame::make(defaultCamera(), 24, 24),
                                          pixelCentresD(24, 24));
        EXPECT_FALSE(cmp.anyNonFinite);
    }
}

TEST(StepDoubling, ConvergesToFineFixedStepAsToleranceShrinks)
{
    RenderVolume vol(generateVolume("marschner-lobb", {32, 32, 32}, ValueType::F32));
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.5, {2, 1, 0.5}, 8}, {1.0, {1, 2, 3}, 30}});
    const double hMin = 1.0 / 1024;
    CameraFrame frame = CameraFrame::make(defaultCamera(), 16, 16);
    auto pts = pixelCentresD(16, 16);
    auto fine = CpuRaycaster(vol, tf, fixedSettings(hMin / 2)).castPoints(frame, pts);
    double previous = INFINITY;
    for (double tol : {1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 0.0}) {
        RenderSettings s;
        s.integrator = {IntegratorKind::StepDoubling, 1.0 / 64, tol, hMin, 1.0 / 16, 0.0, 1 << 20};
        auto r = CpuRaycaster(vol, tf, s).castPoints(frame, pts);
        double err = 0;
        for (std::size_t i = 0; i < r.size(); ++i)
            for (int k = 0; k < 4; ++k)
                err = std::max(err, std::fabs(r[i].color[k] - fine[i].color[k]));
        EXPECT_LE(err, previous + 1e-9) << "tolerance " << tol;
        previous = err;
    }
    // At tolerance 0 every step is refined down to h_min and split into halves: the fine fixed
    // step, up to the last partial segment of each ray (at most one h_min/2 segment).
    EXPECT_LE(previous, 30 * hMin);
}

TEST(StepDoubling, StiffAbsorptionStopsInBoundedStepsWithTheAnalyticValue)
{
    // A dense cube (absorption 1e4 per unit) in empty space; emission = k * absorption everywhere,
    // so each segment adds k (T - T') and the colour telescopes to k (1 - T_end) whatever the
    // steps.
    Volume v(Dims{16, 16, 16}, ValueType::F32);
    for (std::size_t k = 4; k < 12; ++k)
        for (std::size_t j = 4; j < 12; ++j)
            for (std::size_t i = 4; i < 12; ++i) v.set(i, j, k, 1.0);
    RenderVolume vol(std::move(v));
    const double kRatio = 0.8;
    TransferFunction tf(
        {{0.0, {0, 0, 0}, 0}, {1.0, {kRatio * 1e4, kRatio * 1e4, kRatio * 1e4}, 1e4}});
    RenderSettings s;
    s.integrator = {
        IntegratorKind::StepDoubling, 1.0 / 16, 1e-3, 1.0 / 4096, 1.0 / 16, 1e-4, 1 << 20};
    CpuRaycaster cpu(vol, tf, s);
    RayOutput r = cpu.cast({{0, 0, 2}, {0, 0, -1}});
    EXPECT_NEAR(r.color.r, kRatio * (1 - (1 - r.color.a)), 1e-12);
    EXPECT_LE(std::fabs(r.color.r - kRatio), kRatio * 1e-4);
    EXPECT_EQ(r.flags & BC_FLAG_STEP_CAP, 0u);
    EXPECT_NE(r.flags & BC_FLAG_TERMINATED, 0u);
    // Bound: each accepted step advances at least h_min or ends the ray; between accepts at most
    // log2(h_max/h_min) + 1 rejections. Over a path of 1 that is 4097 * 9 iterations; the dense
    // cube ends the ray long before.
    EXPECT_LE(r.steps, 4097u * 9u);
    EXPECT_LE(r.samples, 3 * r.steps);
    EXPECT_GT(r.samples, 0u);

    if (std::string reason; testing::sharedContext(reason)) {
        GpuRaycaster gpu(vol, tf, s);
        auto g = gpu.castPoints(CameraFrame::make(orthoDownZ(0.2), 3, 3),
                                std::vector<glm::vec2>(1, glm::vec2(1.5f, 1.5f)));
        EXPECT_LE(std::fabs(g[0].color.r - kRatio), 1e-3 * kRatio);
        EXPECT_EQ(g[0].flags & BC_FLAG_STEP_CAP, 0u);
        EXPECT_LE(g[0].steps, 4097u * 9u);
    }
}

TEST(StepDoubling, StepCapEndsEveryRay)
{
    RenderVolume vol(generateVolume("marschner-lobb", {16, 16, 16}, ValueType::F32));
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {1.0, {5, 5, 5}, 50}});
    RenderSettings s;
    s.integrator = {IntegratorKind::StepDoubling, 1.0 / 16, 0.0, 1e-6, 1.0 / 16, 0.0, 1000};
    RayOutput r = CpuRaycaster(vol, tf, s).cast({{0, 0, 2}, {0, 0, -1}});
    EXPECT_EQ(r.steps, 1000u);
    EXPECT_NE(r.flags & BC_FLAG_STEP_CAP, 0u);
    EXPECT_TRUE(std::isfinite(r.color.r));
}

}  // namespace
}  // namespace brickcast
