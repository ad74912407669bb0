// SPDX-License-Identifier: MIT
// The GLSL kernel against the double-precision CPU reference, on every generator, both
// integrators and every effect. Tolerance 2e-3 per channel: float arithmetic in the kernel over a
// few hundred segments (relative ~1e-6 each) plus the kernel's trilinear filtering, which on
// llvmpipe computes weights in float; the images' values are O(1).
#include "render/gpu_raycaster.h"

#include "gl/context.h"

#include "sources/generators.h"
#include "scene/scene.h"
#include "testing/gl_fixture.h"
#include "testing/scenes.h"
#include "shaders/raycast_layout.h"

#include <gtest/gtest.h>

namespace brickcast {
namespace {

using testing::compareGpuCpu;
using testing::pixelCentresD;

struct GeneratorCase {
    const char* generator;
    Dims dims;
    TransferFunction tf;
    bool iso;
};

std::vector<GeneratorCase> generatorCases()
{
    TransferFunction unitTf({{0.0, {0, 0, 0}, 0},
                             {0.3, {0.1, 0.1, 0.2}, 0.5},
                             {0.6, {1.5, 0.8, 0.2}, 6},
                             {1.0, {3, 3, 3}, 20}});
    TransferFunction sdfTf({{-0.05, {0.2, 0.6, 1.0}, 4}, {0.0, {0.0, 0.0, 0.0}, 0}});
    return {
        {"marschner-lobb", {41, 41, 41}, unitTf, false},
        {"ct-solid", {48, 48, 48}, unitTf, false},
        {"sdf", {40, 40, 40}, sdfTf, true},
        {"mixing-layer", {170, 15, 33}, unitTf, false},
        {"ramp", {32, 32, 32}, unitTf, false},
    };
}

class GpuVsCpu : public ::testing::TestWithParam<std::tuple<int, IntegratorKind, int>> {};

TEST_P(GpuVsCpu, MatchesReferenceWithin2e3)
{
    BC_REQUIRE_GL();
    auto [caseIndex, integrator, effects] = GetParam();
    GeneratorCase gc = generatorCases()[std::size_t(caseIndex)];
    RenderVolume vol(generateVolume(gc.generator, gc.dims, ValueType::F32));
    RenderSettings s;
    s.integrator.kind = integrator;
    s.integrator.step = 1.0 / 200;
    s.integrator.tolerance = 1e-3;
    s.integrator.hMin = 1.0 / 1024;
    s.integrator.hMax = 1.0 / 32;
    s.effects.shading = (effects & 1) != 0;
    s.effects.isoSurface = (effects & 2) != 0;
    s.background = {0.1, 0.2, 0.3};
    CameraFrame frame = CameraFrame::make(defaultCamera(), 64, 64);
    auto pts = pixelCentresD(64, 64);
    std::vector<RayOutput> g, c;
    auto cmp = compareGpuCpu(vol, gc.tf, s, frame, pts, &g, &c);
    EXPECT_FALSE(cmp.anyNonFinite);
    const RayOutput& gw = g[cmp.worst];
    const RayOutput& cw = c[cmp.worst];
    EXPECT_LE(cmp.maxDiff, 2e-3) << gc.generator << " worst ray " << cmp.worst << " gpu ("
                                 << gw.color.r << ", " << gw.color.g << ", " << gw.color.b << ", "
                                 << gw.color.a << ") samples " << gw.samples << " cpu ("
                                 << cw.color.r << ", " << cw.color.g << ", " << cw.color.b << ", "
                                 << cw.color.a << ") samples " << cw.samples;
}

std::string caseName(const ::testing::TestParamInfo<GpuVsCpu::ParamType>& info)
{
    auto [caseIndex, integrator, effects] = info.param;
    std::string n = generatorCases()[std::size_t(caseIndex)].generator;
    for (auto& ch : n)
        if (ch == '-') ch = '_';
    n += integrator == IntegratorKind::Fixed ? "_fixed" : "_stepdoubling";
    n += effects == 0   ? "_plain"
         : effects == 1 ? "_shading"
         : effects == 2 ? "_iso"
                        : "_shading_iso";
    return n;
}

INSTANTIATE_TEST_SUITE_P(Generators, GpuVsCpu,
                         ::testing::Combine(::testing::Range(0, 5),
                                            ::testing::Values(IntegratorKind::Fixed,
                                                              IntegratorKind::StepDoubling),
                                            ::testing::Values(0, 1, 2, 3)),
                         caseName);

TEST(GpuRaycaster, AutoFiltersByteVolumesWithTheWeightsOfFloatOnes)
{
    // Where the texture unit filters 16-bit texels with float weights (llvmpipe), auto holds u8
    // values as 16-bit texels (k * 257: the normalized value k / 255) and lets it filter them, so
    // the u8 volume renders as the same values held as floats do, to float rounding, shaded
    // (gradients magnify weight errors by about 1 / voxel). R8 under "texture" is 1e-3 away here
    // on llvmpipe (8-bit weights).
    BC_REQUIRE_GL();
    if (!gl::filtersWithFloatWeights()) GTEST_SKIP() << "this driver's texture unit weights are not float ones";
    const Volume bytes = generateVolume("ct-solid", {40, 36, 44}, ValueType::U8);
    Volume floats(bytes.dims(), ValueType::F32);
    for (std::size_t i = 0; i < bytes.voxelCount(); ++i) floats.set(i, bytes.value(i));
    RenderVolume u8(bytes), f32(floats);
    ASSERT_EQ(u8.sourceStats().max, f32.sourceStats().max);
    const double hi = f32.sourceStats().max;
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.3 * hi, {0.2, 0.3, 0.6}, 3}, {hi, {3, 2, 1}, 30}});
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 32, 28);
    const auto pts = pixelCentres(32, 28);
    for (IntegratorKind kind : {IntegratorKind::Fixed, IntegratorKind::StepDoubling}) {
        RenderSettings s;
        s.integrator.kind = kind;
        s.integrator.step = 1.0 / 200;
        s.effects.shading = true;
        ASSERT_EQ(s.filter, Filter::Auto);
        auto a = GpuRaycaster(u8, tf, s).castPoints(frame, pts);
        auto b = GpuRaycaster(f32, tf, s).castPoints(frame, pts);
        double worst = 0;
        for (std::size_t i = 0; i < a.size(); ++i)
            for (int k = 0; k < 4; ++k) worst = std::max(worst, double(std::fabs(a[i].color[k] - b[i].color[k])));
        EXPECT_LE(worst, 1e-5) << (kind == IntegratorKind::Fixed ? "fixed" : "step doubling");
    }
}

TEST(GpuRaycaster, LongRaysThroughManyTransferFunctionPointsAreNotCutShort)
{
    // llvmpipe ends loops once a work group spent its iteration budget; a count of the transfer
    // function's points one loop iteration each cut rays short after about 900 samples. Rays of
    // 4,000 samples through an 11-point function: every one takes all its samples, as the CPU
    // reference does, and none carries BC_FLAG_TRUNCATED. (Perspective rays: their lanes part
    // ways, and each spends the budget on its own.)
    BC_REQUIRE_GL();
    RenderVolume vol(generateVolume("marschner-lobb", {32, 32, 32}, ValueType::F32));
    // Also 6 points: those are counted without a loop.
    for (int count : {6, 11}) {
        std::vector<TfPoint> pts;
        for (int k = 0; k < count; ++k) pts.push_back({0.1 * k, {0.2 * (k % 3), 0.1 * k, 0.3}, 0.02 * k});
        const TransferFunction tf(pts);
        RenderSettings s;
        s.integrator.step = 1.0 / 4096;
        s.integrator.termination = 0;
        const CameraFrame frame = CameraFrame::make(defaultCamera(), 16, 16);
        std::vector<RayOutput> gpu, cpu;
        const testing::Comparison c = compareGpuCpu(vol, tf, s, frame, pixelCentresD(16, 16), &gpu, &cpu);
        EXPECT_LE(c.maxDiff, 2e-3);
        std::uint32_t longest = 0;
        for (std::size_t i = 0; i < gpu.size(); ++i) {
            ASSERT_EQ(gpu[i].steps, cpu[i].steps) << i;  // every segment, taken or skipped as empty
            EXPECT_EQ(gpu[i].flags & BC_FLAG_TRUNCATED, 0u) << i;
            longest = std::max(longest, gpu[i].steps);
        }
        EXPECT_GE(longest, 4096u) << count << " points";
    }
}

TEST(GpuRaycaster, TransferPointsThatChangeNoValueAreLeftToTheHost)
{
    // The kernel compares each sample with every point it is given: points whose emission and
    // absorption equal their neighbours' (both, or the one at an end) change no value and are
    // not given; the others all are, in order.
    const TfPoint zero{0, {0, 0, 0}, 0}, a{0, {1.2f, 0.8f, 0.6f}, 3}, b{0, {2, 1.6f, 1.4f}, 10};
    auto at = [](TfPoint p, double v) {
        p.value = v;
        return p;
    };
    auto positions = [](const TransferFunction& tf) {
        std::vector<float> out;
        for (const gpu::TfPoint& p : packTransferFunction(tf)) out.push_back(p.position.x);
        return out;
    };
    // The MRI's: two zero points before the first visible one; the first changes nothing.
    EXPECT_EQ(positions(TransferFunction({at(zero, 0), at(zero, 35), at(a, 60), at(b, 110), at(a, 254)})),
              (std::vector<float>{35, 60, 110, 254}));
    // A plateau keeps its ends, loses its middle; the same value at the far end too.
    EXPECT_EQ(positions(TransferFunction({at(zero, 0), at(a, 1), at(a, 2), at(a, 3), at(b, 4), at(b, 5)})),
              (std::vector<float>{0, 1, 3, 4}));
    // A point equal to one neighbour only bends the function: kept.
    EXPECT_EQ(positions(TransferFunction({at(zero, 0), at(a, 1), at(a, 2), at(b, 3)})), (std::vector<float>{0, 1, 2, 3}));
    // One value everywhere: one point.
    EXPECT_EQ(positions(TransferFunction({at(b, -1), at(b, 0), at(b, 7)})), (std::vector<float>{-1}));
    // A plateau wider than float can hold keeps its middle: the joined segment's weight would be
    // inf / inf.
    EXPECT_EQ(positions(TransferFunction({at(zero, -3e38), at(a, -2e38), at(a, 0), at(a, 2e38), at(b, 3e38)})),
              (std::vector<float>{-3e38f, -2e38f, 0, 2e38f, 3e38f}));
}

TEST(GpuRaycaster, ATransferFunctionOfAnotherSizeSwitchesTheKernelItCompiles)
{
    // Each sample compares its value with a number of points compiled into the kernel (4, 8, or
    // a loop for more): a driver given a function of another size takes the kernel of that size,
    // and renders what a driver made for that function does. With too few compares compiled, the
    // later points of the function would never be reached.
    BC_REQUIRE_GL();
    RenderVolume vol(generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32));
    auto ramp = [](int count) {
        std::vector<TfPoint> pts;
        // Nothing linear in k, so a search cut short (extrapolating the last segment it reached)
        // shows in every channel.
        for (int k = 0; k < count; ++k) pts.push_back({k / (count - 1.0), {0.2 * (k % 3), 0.1 * k * k, 0.4 * (k % 2)}, 0.3 * k * k});
        return TransferFunction(pts);
    };
    RenderSettings s;
    s.integrator.step = 1.0 / 100;
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 12, 12);
    const auto pts = pixelCentres(12, 12);
    GpuRaycaster g(vol, ramp(3), s);
    EXPECT_EQ(g.variant().transferCompares(), 4);
    for (auto [count, compares] : {std::pair{11, 0}, std::pair{6, 8}, std::pair{4, 4}, std::pair{9, 0}}) {
        const TransferFunction tf = ramp(count);
        g.setTransferFunction(tf);
        EXPECT_EQ(g.variant().transferCompares(), compares) << count << " points";
        const auto fresh = GpuRaycaster(vol, tf, s).castPoints(frame, pts);
        const auto switched = g.castPoints(frame, pts);
        for (std::size_t i = 0; i < pts.size(); ++i)
            for (int k = 0; k < 4; ++k) ASSERT_EQ(switched[i].color[k], fresh[i].color[k]) << count << " points, ray " << i;
    }
}

}  // namespace
}  // namespace brickcast
