// SPDX-License-Identifier: MIT
// The rays' own error estimates (docs/error.md): the integrator's (fixed steps: the 3h companion
// rule; step doubling: its summed local estimates) against the true error of analytic rays and of
// an iso-surface image, the same on the GLSL kernel as on the CPU reference; and the data error
// bound of lossy values, never below the true error.
#include "render/cpu_raycaster.h"

#include "app/point_evaluators.h"

#include "render/bricked_raycaster.h"
#include "render/error_bounds.h"
#include "render/gpu_raycaster.h"
#include "scene/scene.h"
#include "sources/generators.h"
#include "store/brick_store.h"
#include "store/store_layout.h"
#include "testing/gl_fixture.h"
#include "testing/scenes.h"
#include "testing/scratch_dir.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

namespace brickcast {
namespace {

using testing::orthoDownZ;
using testing::pixelCentresD;

/// A volume whose values rise linearly along z, from 0 to 1 across the box.
Volume rampAlongZ(int n)
{
    Volume v({std::size_t(n), std::size_t(n), std::size_t(n)}, ValueType::F32);
    std::size_t i = 0;
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) v.set(i++, (z + 0.5) / n);
    return v;
}

/// Emission and absorption rising with the value: the integrand varies smoothly along a ray.
TransferFunction risingTf() { return TransferFunction({{0.0, {0.1, 0.2, 0.3}, 0.5}, {1.0, {2.0, 1.5, 1.0}, 6.0}}); }

RenderSettings fixedStep(double h)
{
    RenderSettings s;
    s.estimates = true;
    s.integrator.kind = IntegratorKind::Fixed;
    s.integrator.step = h;
    s.integrator.termination = 0;
    return s;
}

/// Step doubling with estimates, no early termination, h_min 1/8192 and @p hMax (set the tolerance).
RenderSettings stepDoubling(double hMax)
{
    RenderSettings s;
    s.estimates = true;
    s.integrator.kind = IntegratorKind::StepDoubling;
    s.integrator.termination = 0;
    s.integrator.hMin = 1.0 / 8192;
    s.integrator.hMax = hMax;
    return s;
}

double rgbDistance(const glm::dvec4& a, const glm::dvec4& b) { return glm::length(glm::dvec3(a) - glm::dvec3(b)); }

/// ||estimate|| / ||true error|| over an image's rays (rgb), against rays of @p reference.
double effectivity(const std::vector<RayOutput>& rays, const std::vector<RayOutput>& reference)
{
    double est2 = 0, true2 = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        est2 += rays[i].rayError * rays[i].rayError;
        const double d = rgbDistance(rays[i].color, reference[i].color);
        true2 += d * d;
    }
    return true2 > 0 ? std::sqrt(est2 / true2) : 0.0;
}

TEST(RayError, TheFixedStepEstimateFollowsTheTrueErrorOfAnImage)
{
    // Trilinear values are piecewise smooth along a ray, with corners at every voxel plane, and
    // the transfer function adds its own: the midpoint rule's error gathers from corners at
    // random places between samples, which the 3h companion rule sees nine times larger. Per ray
    // that is an estimate with noise; over an image's rays (the norm the sampler uses) it
    // follows the true error, at every step.
    RenderVolume vol(generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32));
    const TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.3, {0.1, 0.1, 0.2}, 0.5}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 32, 32);
    const auto pts = pixelCentresD(32, 32);
    const auto exact = CpuRaycaster(vol, tf, fixedStep(1.0 / 3200)).castPoints(frame, pts);
    for (double h : {1.0 / 25, 1.0 / 50, 1.0 / 100}) {
        const auto rays = CpuRaycaster(vol, tf, fixedStep(h)).castPoints(frame, pts);
        const double e = effectivity(rays, exact);
        EXPECT_GT(e, 0.5) << "h " << h;
        EXPECT_LT(e, 2.0) << "h " << h;
    }
}

/// A ball of value 1 in a volume of 0 (trilinear: a ramp one voxel wide at its surface).
Volume ball(int n, double radius)
{
    Volume v({std::size_t(n), std::size_t(n), std::size_t(n)}, ValueType::F32);
    std::size_t i = 0;
    for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n; ++x) {
                const glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / double(n) - 0.5;
                v.set(i++, glm::length(p) < radius ? 1.0 : 0.0);
            }
    return v;
}

/// @p n rays from above the box, downwards within 6 degrees, their origins uniform over a disc
/// of radius 0.4: crossings at independent places between samples (a camera's neighbouring
/// rays cross a surface at nearly the same place).
std::vector<Ray> scatteredRays(int n)
{
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<Ray> rays;
    while (int(rays.size()) < n) {
        const double x = 0.4 * u(rng), y = 0.4 * u(rng);
        if (x * x + y * y > 0.16) continue;
        rays.push_back({{x, y, 2}, glm::normalize(glm::dvec3(0.1 * u(rng), 0.1 * u(rng), -1))});
    }
    return rays;
}

/// The rms over @p rays of what they estimate and of their true error against @p reference.
std::pair<double, double> rmsErrors(const CpuRaycaster& caster, const CpuRaycaster& reference, const std::vector<Ray>& rays)
{
    double est2 = 0, true2 = 0;
    for (const Ray& r : rays) {
        const RayOutput o = caster.cast(r);
        est2 += o.rayError * o.rayError;
        const double d = rgbDistance(o.color, reference.cast(r).color);
        true2 += d * d;
    }
    return {std::sqrt(est2 / double(rays.size())), std::sqrt(true2 / double(rays.size()))};
}

TEST(RayError, AJumpErrsAtFirstOrderWhichTheRatioAtThreeStepsMeasures)
{
    // A transfer function that steps within 1 % of the value range makes the ball's surface a
    // jump at these steps: the midpoint rule errs at first order there (by up to h/2 times the
    // jump, at a place uniform between samples), its 3h companion by 3 times that with an
    // unrelated sign, so |C - C3| is about sqrt(8) e_h in the mean square, not the 8 e_h the
    // rays assume: their estimate is about 2.8 times low. At 3 h the rms estimate grows by 3^p
    // = 3, and |C - C3| / (ratio^2 + 1)^(1/2), the sampler's scaling (docs/error.md; 10^(1/2)
    // at ratio 3, where this model's sawtooths give sqrt(8): 11 % apart), follows the truth.
    // 9 h stays about a voxel, so the rays resolve the ball at every step here.
    RenderVolume vol(ball(48, 0.3));
    const TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.495, {0, 0, 0}, 0}, {0.505, {1.2, 0.9, 0.5}, 8}, {1.0, {1.2, 0.9, 0.5}, 8}});
    const auto rays = scatteredRays(3000);
    const double h = 1.0 / 400;
    const CpuRaycaster reference(vol, tf, fixedStep(h / 16));
    const auto [est, truth] = rmsErrors(CpuRaycaster(vol, tf, fixedStep(h)), reference, rays);
    const double coarse = rmsErrors(CpuRaycaster(vol, tf, fixedStep(3 * h)), reference, rays).first;
    const double ratio = coarse / est;
    EXPECT_GT(ratio, 3.0 / 1.3) << "first order: 3";
    EXPECT_LT(ratio, 3.0 * 1.3);
    EXPECT_LT(est / truth, 0.5) << "the rays' own estimate assumes second order";
    const double scaled = est * 8 / std::clamp(std::sqrt(ratio * ratio + 1), std::sqrt(10.0), 8.0);
    EXPECT_GT(scaled / truth, 0.5);
    EXPECT_LT(scaled / truth, 2.0);
}

TEST(RayError, SmoothDataErrsAtSecondOrderWhichTheRatioAtThreeStepsMeasures)
{
    // Marschner-Lobb under a mild transfer function: corners at voxel planes, smooth between.
    RenderVolume vol(generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32));
    const TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.3, {0.1, 0.1, 0.2}, 0.5}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
    const auto rays = scatteredRays(1000);
    const double h = 1.0 / 400;
    const CpuRaycaster reference(vol, tf, fixedStep(h / 8));
    const double est = rmsErrors(CpuRaycaster(vol, tf, fixedStep(h)), reference, rays).first;
    const double coarse = rmsErrors(CpuRaycaster(vol, tf, fixedStep(3 * h)), reference, rays).first;
    EXPECT_GT(coarse / est, 9.0 / 1.3) << "second order: 9";
    EXPECT_LT(coarse / est, 9.0 * 1.3);
}

TEST(RayError, TheCpuEvaluatorCastsAtAScaledStepAndBackAtItsOwn)
{
    // What the sampler's order measure asks (AdaptiveSampler: its arithmetic is tested with
    // evaluators of known order in tests/sampler).
    RenderVolume vol(ball(24, 0.3));
    const TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.495, {0, 0, 0}, 0}, {0.505, {1.2, 0.9, 0.5}, 8}, {1.0, {1.2, 0.9, 0.5}, 8}});
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 12, 10);
    const auto pts = pixelCentresD(12, 10);
    CpuRaycaster cpu(vol, tf, fixedStep(1.0 / 100));
    app::CpuPointEvaluator eval(cpu, frame);
    std::vector<glm::dvec4> before, after;
    std::vector<PointInfo> info, coarse;
    EvaluationCost cost;
    eval.evaluate(pts, before, info, cost);
    ASSERT_TRUE(eval.evaluateAtStepScale(pts, 3.0, coarse, cost));
    const auto expected = CpuRaycaster(vol, tf, fixedStep(3.0 / 100)).castPoints(frame, pts);
    ASSERT_EQ(coarse.size(), pts.size());
    double fine2 = 0, coarse2 = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
        EXPECT_EQ(coarse[i].rayError, expected[i].rayError) << i;
        fine2 += info[i].rayError * info[i].rayError;
        coarse2 += coarse[i].rayError * coarse[i].rayError;
    }
    EXPECT_GT(coarse2, 2 * fine2) << "the estimates grow with the step: it was cast at 3 h";
    eval.evaluate(pts, after, info, cost);
    EXPECT_EQ(before, after) << "back at its own step";
    EXPECT_EQ(cost.rays, 3 * pts.size());
    // Where the order cannot be measured so: step doubling, an iso-surface.
    RenderSettings doubling = fixedStep(1.0 / 100);
    doubling.integrator.kind = IntegratorKind::StepDoubling;
    CpuRaycaster sd(vol, tf, doubling);
    EXPECT_FALSE(app::CpuPointEvaluator(sd, frame).evaluateAtStepScale(pts, 3.0, coarse, cost));
    RenderSettings iso = fixedStep(1.0 / 100);
    iso.effects.isoSurface = true;
    CpuRaycaster isoCaster(vol, tf, iso);
    EXPECT_FALSE(app::CpuPointEvaluator(isoCaster, frame).evaluateAtStepScale(pts, 3.0, coarse, cost));
    EXPECT_EQ(cost.rays, 3 * pts.size()) << "nothing cast";
}

TEST(RayError, AConstantSlabIntegratesExactlyAndEstimatesNoError)
{
    // Constant E and A: every segment is exact (e^{-Ah} in closed form), so are both rules.
    RenderVolume vol(testing::constantVolume({8, 8, 8}, 0.5));
    for (double a : {0.0, 1.0, 100.0}) {
        const RayOutput r = CpuRaycaster(vol, testing::constantTf(0.7, a), fixedStep(1.0 / 37)).cast({{0.1, 0.1, 2}, {0, 0, -1}});
        EXPECT_LE(r.rayError, 1e-12) << a;
    }
}

TEST(RayError, StepDoublingSumsItsLocalEstimates)
{
    // Each accepted step's local error is a third of |one step - two half steps| (second order);
    // on a smooth ray the local errors share their sign, so their sum is the global error.
    RenderVolume vol(rampAlongZ(32));
    const Ray ray{{0.05, -0.02, 2}, glm::normalize(glm::dvec3(0.11, 0.07, -1))};
    const RayOutput exact = CpuRaycaster(vol, risingTf(), fixedStep(1.0 / 6400)).cast(ray);
    RenderSettings s = stepDoubling(1.0 / 8);
    for (double tol : {1e-3, 1e-4}) {
        s.integrator.tolerance = tol;
        const RayOutput r = CpuRaycaster(vol, risingTf(), s).cast(ray);
        const double truth = rgbDistance(r.color, exact.color);
        EXPECT_GT(r.rayError, 0.5 * truth) << "tol " << tol << ": true " << truth << ", estimate " << r.rayError;
        EXPECT_LT(r.rayError, 2.0 * truth) << "tol " << tol << ": true " << truth << ", estimate " << r.rayError;
    }
}

TEST(RayError, StepDoublingSeesAJumpBetweenItsSteps)
{
    // Under a transfer function that steps within 1 % of the value range the ball's surface is a
    // jump. Step doubling halves a step whose middle half holds the jump until its tolerance
    // holds, and accepts one whose three samples lie on one side of it: its two rules agree, and
    // the jump is placed at the step's boundary, up to a quarter step from where it lies. Its
    // local estimates miss that error (0.1 of the truth at tolerance 1e-3, 0.8 at 1e-2, in a run
    // without the jump term); with the jump between the steps, propagated to the ray's end
    // (docs/error.md), the rms over many rays follows the truth. An emissive medium as the
    // CT-like solid's (E / A near 1): its far side shows through.
    RenderVolume vol(ball(48, 0.3));
    const TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.495, {0, 0, 0}, 0}, {0.505, {12, 12, 12}, 15}, {1.0, {12, 12, 12}, 15}});
    const auto rays = scatteredRays(600);
    const CpuRaycaster reference(vol, tf, fixedStep(1.0 / 20000));
    RenderSettings s = stepDoubling(1.0 / 200);
    for (double tol : {1e-2, 1e-3}) {
        s.integrator.tolerance = tol;
        const auto [est, truth] = rmsErrors(CpuRaycaster(vol, tf, s), reference, rays);
        EXPECT_GT(est / truth, 0.5) << "tol " << tol << ": true " << truth << ", estimate " << est;
        EXPECT_LT(est / truth, 2.0) << "tol " << tol << ": true " << truth << ", estimate " << est;
    }
}

Scene isoScene()
{
    Scene sc = Scene::parse(nlohmann::json::parse(R"({
      "volume": {"generator": "sdf", "dims": [64, 64, 64]},
      "transfer_function": {"points": [{"value": -1.0, "emission": [0.2, 0.3, 0.4], "absorption": 0.5},
                                       {"value": 1.0, "emission": [0.0, 0.0, 0.0], "absorption": 0.0}]},
      "camera": {"position": [1.0, 0.9, 1.3], "look_at": [0, 0, 0], "fov_y": 35},
      "image": {"width": 96, "height": 96},
      "integrator": {"method": "fixed", "step": 0.004},
      "background": [0.05, 0.05, 0.08],
      "effects": ["iso-surface"],
      "iso_surface": {"value": 0.0, "color": [0.9, 0.7, 0.4]}})"),
                             "iso.json", ".");
    sc.settings.estimates = true;
    return sc;
}

TEST(RayError, AnIsoSurfaceImageEstimatesItsMissedSilhouettes)
{
    // Rays that graze the surface cross it for less than a step: some steps see the crossing,
    // others miss it, and the image's error sits in those few pixels. The companion rule misses
    // more of them (3h); its misses are first-order events, scaled to the ray's error in the
    // mean square over such rays, so the image's estimate follows its true error.
    const Scene sc = isoScene();
    RenderVolume vol(sc.volume.load());
    const CameraFrame frame = CameraFrame::make(sc.camera, sc.width, sc.height);
    const auto pts = pixelCentresD(sc.width, sc.height);
    RenderSettings fine = sc.settings;
    fine.integrator.step /= 16;
    const auto reference = CpuRaycaster(vol, sc.transferFunction, fine).castPoints(frame, pts);
    const auto cpu = CpuRaycaster(vol, sc.transferFunction, sc.settings).castPoints(frame, pts);
    const double e = effectivity(cpu, reference);
    EXPECT_GT(e, 0.5);
    EXPECT_LT(e, 2.0);
    std::size_t misses = 0;
    for (const RayOutput& r : cpu) misses += (r.flags & BC_FLAG_COMPANION_MISS) ? 1 : 0;
    EXPECT_GT(misses, 0u) << "the view has grazing rays";
    // Step doubling grows its steps where the medium is smooth and misses thin crossings the
    // same way; samples twice as far apart miss them as the ray's own do (in the mean square).
    RenderSettings doubling = sc.settings;
    doubling.integrator.kind = IntegratorKind::StepDoubling;
    doubling.integrator.tolerance = 1e-3;
    doubling.integrator.hMax = 1.0 / 64;
    const auto sd = CpuRaycaster(vol, sc.transferFunction, doubling).castPoints(frame, pts);
    const double ed = effectivity(sd, reference);
    EXPECT_GT(ed, 0.5) << "step doubling";
    EXPECT_LT(ed, 2.0) << "step doubling";
}

TEST(RayError, TheKernelEstimatesWhatTheCpuReferenceEstimates)
{
    BC_REQUIRE_GL();
    const Scene iso = isoScene();
    RenderVolume vol(iso.volume.load());
    const CameraFrame frame = CameraFrame::make(iso.camera, iso.width, iso.height);
    const auto pts = pixelCentresD(iso.width, iso.height);
    const std::vector<glm::vec2> ptsF(pts.begin(), pts.end());
    // A narrow band of the distance field: errors far above float rounding, which the kernel's
    // estimate also holds (about 1e-6 of the colour, summed over a ray's samples).
    const TransferFunction band({{-0.2, {0, 0, 0}, 0}, {0.0, {2, 1.5, 1}, 20}, {0.2, {0, 0, 0}, 0}});
    for (IntegratorKind kind : {IntegratorKind::Fixed, IntegratorKind::StepDoubling})
        for (bool isoSurface : {false, true}) {
            RenderSettings s = iso.settings;
            s.integrator.kind = kind;
            s.integrator.tolerance = 1e-3;
            s.effects.isoSurface = isoSurface;
            const TransferFunction& tf = isoSurface ? iso.transferFunction : band;
            const auto cpu = CpuRaycaster(vol, tf, s).castPoints(frame, pts);
            GpuRaycaster gpu(vol, tf, s);
            const auto glsl = gpu.castPoints(frame, ptsF);
            // The image's estimate, sum of squares: rays whose float and double integrations part
            // ways (a crossing found one sample apart) are few and change it little.
            double a2 = 0, b2 = 0;
            std::size_t same = 0;
            for (std::size_t i = 0; i < pts.size(); ++i) {
                a2 += glsl[i].rayError * glsl[i].rayError;
                b2 += cpu[i].rayError * cpu[i].rayError;
                same += std::fabs(glsl[i].rayError - cpu[i].rayError) <= 1e-5 + 1e-3 * cpu[i].rayError ? 1 : 0;
            }
            const std::string what = std::string(kind == IntegratorKind::Fixed ? "fixed" : "step doubling") +
                                     (isoSurface ? " + iso" : "");
            ASSERT_GT(b2, 0) << what;
            EXPECT_NEAR(std::sqrt(a2 / b2), 1.0, 0.05) << what;
            EXPECT_GE(double(same), 0.97 * double(pts.size())) << what;
        }
}

class DataError : public testing::ScratchDirTest {
protected:
    TransferFunction tf() const
    {
        return TransferFunction({{0.0, {0, 0, 0}, 0}, {0.3, {0.1, 0.1, 0.2}, 0.5}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
    }
    RenderSettings settings() const
    {
        RenderSettings s = fixedStep(1.0 / 100);
        s.filter = Filter::Exact;
        return s;
    }
    /// @p v converted to a store (bricks of 8) quantised to @p q.
    std::unique_ptr<BrickStore> quantised(const Volume& v, double q) const
    {
        ConvertOptions opt;
        opt.brickSize = 8;
        opt.quantize = q;
        opt.progress = false;
        const std::string where = path("q" + std::to_string(q) + ".bcs");
        convertToStore(*volumeSource(v), where, opt);
        return BrickStore::open(where);
    }
};

TEST_F(DataError, TheBoundOfAQuantisedStoreIsNeverBelowTheTrueError)
{
    // Values off by up to q change E and A by at most the transfer function's range over
    // [v - q, v + q]; the bound carries that along the ray. Checked ray by ray, for a coarse and
    // a fine quantisation, against the same rays through the original values.
    const Volume original = generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32);
    RenderVolume exact{Volume(original)};
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 40, 32);
    const auto pts = pixelCentresD(40, 32);
    const auto truth = CpuRaycaster(exact, tf(), settings()).castPoints(frame, pts);
    for (double q : {0.05, 0.005}) {
        auto store = quantised(original, q);
        const double delta = valueErrorBound(*store, GpuCodec{});
        EXPECT_DOUBLE_EQ(delta, q);
        RenderVolume lossy(readStoreLevel(*store, 0));
        CpuRaycaster cpu(lossy, tf(), settings());
        cpu.setValueError(delta);
        const auto rays = cpu.castPoints(frame, pts);
        double worst = 0, est2 = 0, true2 = 0;
        for (std::size_t i = 0; i < rays.size(); ++i) {
            const double d = rgbDistance(rays[i].color, truth[i].color);
            ASSERT_LE(d, rays[i].dataError + 1e-12) << "q " << q << " ray " << i;
            worst = std::max(worst, d);
            est2 += rays[i].dataError * rays[i].dataError;
            true2 += d * d;
        }
        EXPECT_GT(worst, 0) << "the quantisation changes the image";
        // A bound, not an estimate: errors of random sign along a ray partly cancel, so it lies
        // well above the truth (docs/error.md gives the measured ratio).
        EXPECT_GT(std::sqrt(est2 / true2), 1.0) << q;
    }
}

TEST_F(DataError, ShadingAndIsoSurfacesInQuantisedDataStayWithinTheBound)
{
    // Lossy values also move gradients (each central difference by up to q / h per component, so
    // normals and the shading weight) and iso crossings (a value within q of the iso value may lie
    // on its other side). Ray by ray against the same rays through the original values, with
    // shading, with an iso-surface, and both, for a coarse to a fine quantisation.
    const Volume original = generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32);
    RenderVolume exact{Volume(original)};
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 40, 32);
    const auto pts = pixelCentresD(40, 32);
    for (double q : {0.05, 0.005, 0.0005}) {
        auto store = quantised(original, q);
        RenderVolume lossy(readStoreLevel(*store, 0));
        for (int effects : {1, 2, 3}) {
            RenderSettings s = settings();
            s.effects.shading = (effects & 1) != 0;
            s.effects.isoSurface = (effects & 2) != 0;
            s.iso.value = 0.55;
            s.strictDataBound = true;
            const auto truth = CpuRaycaster(exact, tf(), s).castPoints(frame, pts);
            CpuRaycaster cpu(lossy, tf(), s);
            cpu.setValueError(q);
            const auto rays = cpu.castPoints(frame, pts);
            double worst = 0, est2 = 0, true2 = 0;
            for (std::size_t i = 0; i < rays.size(); ++i) {
                const double d = rgbDistance(rays[i].color, truth[i].color);
                ASSERT_LE(d, rays[i].dataError + 1e-12) << "q " << q << " effects " << effects << " ray " << i;
                worst = std::max(worst, d);
                est2 += rays[i].dataError * rays[i].dataError;
                true2 += d * d;
            }
            EXPECT_GT(worst, 0) << "the quantisation changes the image";
            // A bound: above the truth over the image too (docs/error.md lists by how much).
            EXPECT_GT(std::sqrt(est2 / true2), 1.0) << "q " << q << " effects " << effects;
            RecordProperty("bound_over_truth_q" + std::to_string(q) + "_effects" + std::to_string(effects),
                           std::to_string(std::sqrt(est2 / true2)));
        }
    }
}

TEST_F(DataError, AValueErrorAsLargeAsTheDataKeepsTheBoundWithinWhatARayCanShow)
{
    // Quantised to +-0.5 on values in [0, 1]: every sample's slack is the transfer function's
    // whole range, and the first-order bound's e^S grows with the path's absorption slack (about
    // e^(20 * 1.5)). The cap keeps each ray's bound within what a ray can show at all: no channel
    // brighter than the largest emission (3) integrated over the longest path in the unit box
    // (sqrt 3) with no absorption, over a black background, so the rgb norm is at most 9; and it
    // stays a bound.
    const Volume original = generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32);
    RenderVolume exact{Volume(original)};
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 24, 20);
    const auto pts = pixelCentresD(24, 20);
    RenderSettings s = settings();
    s.background = {0, 0, 0};
    const auto truth = CpuRaycaster(exact, tf(), s).castPoints(frame, pts);
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.quantize = 0.5;
    opt.progress = false;
    convertToStore(*volumeSource(original), path("coarse.bcs"), opt);
    auto store = BrickStore::open(path("coarse.bcs"));
    RenderVolume lossy(readStoreLevel(*store, 0));
    CpuRaycaster cpu(lossy, tf(), s);
    cpu.setValueError(valueErrorBound(*store, GpuCodec{}));
    const auto rays = cpu.castPoints(frame, pts);
    std::size_t hit = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        const double d = rgbDistance(rays[i].color, truth[i].color);
        ASSERT_TRUE(std::isfinite(rays[i].dataError)) << i;
        ASSERT_LE(d, rays[i].dataError + 1e-12) << i;
        EXPECT_LE(rays[i].dataError, 3.0 * std::sqrt(3.0) * std::sqrt(3.0)) << i;
        hit += (rays[i].flags & BC_FLAG_HIT_BOX) ? 1 : 0;
    }
    EXPECT_GT(hit, rays.size() / 2);
}

/// Layers along z (rays of testing::orthoDownZ cross them front to back): @p front, @p mid, @p back.
Volume layers(double front, double mid, double back)
{
    const std::size_t n = 24;
    Volume v(Dims{n, n, n}, ValueType::F32);
    for (std::size_t z = 0; z < n; ++z)
        for (std::size_t y = 0; y < n; ++y)
            for (std::size_t x = 0; x < n; ++x) v.set(x, y, z, z < n / 3 ? back : z < 2 * n / 3 ? mid : front);
    return v;
}

TEST_F(DataError, ARayThatStopsEarlyStillBoundsWhatTheExactRayGoesOnToSee)
{
    // A black absorber in front of a bright layer: the lossy ray reads 0.5 (absorption 50) and
    // stops at transmittance 1e-4 before the bright layer; the exact values, 0.4, absorb nothing,
    // so the exact ray sees the bright layer in full. Within the value error 0.1, so the bound
    // must cover it, on the CPU and in the kernel. Then an absorber whose slack makes e^S overflow
    // a float: still a number, still a bound.
    BC_REQUIRE_GL();
    const TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.4, {0, 0, 0}, 0}, {0.5, {0, 0, 0}, 50}, {1.5, {0, 0, 0}, 50}, {2.0, {3, 3, 3}, 5}});
    RenderSettings s = settings();
    s.integrator.termination = 1e-4;
    s.background = {0, 0, 0};
    const CameraFrame frame = CameraFrame::make(testing::orthoDownZ(), 4, 4);
    const auto ptsD = pixelCentresD(4, 4);
    const std::vector<glm::vec2> pts(ptsD.begin(), ptsD.end());
    RenderVolume lossy(layers(0, 0.5, 2.0)), exact(layers(0, 0.4, 2.0));
    CpuRaycaster cpu(lossy, tf, s);
    cpu.setValueError(0.1);
    const auto a = cpu.castPoints(frame, ptsD);
    const auto truth = CpuRaycaster(exact, tf, s).castPoints(frame, ptsD);
    std::vector<RayOutput> g = GpuRaycaster(lossy, tf, s, nullptr, 0.1).castPoints(frame, pts);
    for (std::size_t i = 0; i < a.size(); ++i) {
        ASSERT_TRUE(a[i].flags & BC_FLAG_TERMINATED) << i;
        const double d = rgbDistance(a[i].color, truth[i].color);
        EXPECT_GT(d, 0.1) << i;
        EXPECT_LE(d, a[i].dataError) << i;
        EXPECT_LE(d, g[i].dataError + 1e-5) << i;
    }
    // What a medium can still give per unit of transmittance: the largest E / A, 3 / 5 at 2.0
    // (the pieces from 0.4 up absorb before they emit); unbounded where a value emits without
    // absorbing, so then the box's length of the largest emission.
    EXPECT_DOUBLE_EQ(dataSlack(tf, 0.1, 1024).radianceMax, 0.6);
    const TransferFunction glow({{0.0, {0, 0, 0}, 0}, {1.0, {2, 1, 1}, 0}});
    EXPECT_TRUE(std::isinf(dataSlack(glow, 0.1, 1024).radianceMax));
    EXPECT_DOUBLE_EQ(dataSlack(glow, 0.1, 1024).lightBeyond(1.5, 0.25), 2 * 1.5 + 0.25);
    const TransferFunction black({{0.0, {0, 0, 0}, 0}, {0.4, {0, 0, 0}, 0}, {0.5, {0, 0, 0}, 300}});
    s.integrator.termination = 0;
    RenderVolume dark(layers(0.5, 0.5, 0.5)), lighter(layers(0.45, 0.45, 0.45));
    CpuRaycaster cpuDark(dark, black, s);
    cpuDark.setValueError(0.1);
    const auto b = cpuDark.castPoints(frame, ptsD);
    const auto bTruth = CpuRaycaster(lighter, black, s).castPoints(frame, ptsD);
    g = GpuRaycaster(dark, black, s, nullptr, 0.1).castPoints(frame, pts);
    for (std::size_t i = 0; i < b.size(); ++i) {
        const double d = rgbDistance(b[i].color, bTruth[i].color);
        ASSERT_TRUE(std::isfinite(b[i].dataError)) << i;
        EXPECT_LE(d, b[i].dataError) << i;
        ASSERT_TRUE(std::isfinite(g[i].dataError)) << i;
        EXPECT_LE(d, g[i].dataError + 1e-5) << i;
    }
}

TEST_F(DataError, AnIsoSurfaceWithinTheValueErrorMayBeMetOrPassed)
{
    // A bright layer whose values, 0.45 or 0.55, lie within the value error 0.1 of the iso value
    // 0.5, under a transfer function flat over both: read as 0.45 the ray passes through the
    // layer's light; read as 0.55 it meets a black surface at the layer's start. Either way round
    // the other's colour must lie within the bound, on the CPU and in the kernel.
    BC_REQUIRE_GL();
    const TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.3, {0, 0, 0}, 0}, {0.35, {2, 2, 2}, 2}, {0.6, {2, 2, 2}, 2}, {0.65, {0, 0, 0}, 0}});
    RenderSettings s = settings();
    s.background = {0, 0, 0};
    s.effects.isoSurface = true;
    s.iso.value = 0.5;
    s.iso.color = {0, 0, 0};
    s.shading.specular = 0;
    s.strictDataBound = true;
    const CameraFrame frame = CameraFrame::make(testing::orthoDownZ(), 4, 4);
    const auto ptsD = pixelCentresD(4, 4);
    const std::vector<glm::vec2> pts(ptsD.begin(), ptsD.end());
    RenderVolume passes(layers(0, 0.45, 0)), meets(layers(0, 0.55, 0));
    for (int k = 0; k < 2; ++k) {
        const RenderVolume& lossy = k == 0 ? passes : meets;
        const RenderVolume& exact = k == 0 ? meets : passes;
        CpuRaycaster cpu(lossy, tf, s);
        cpu.setValueError(0.1);
        const auto a = cpu.castPoints(frame, ptsD);
        const auto truth = CpuRaycaster(exact, tf, s).castPoints(frame, ptsD);
        const auto g = GpuRaycaster(lossy, tf, s, nullptr, 0.1).castPoints(frame, pts);
        for (std::size_t i = 0; i < a.size(); ++i) {
            const double d = rgbDistance(a[i].color, truth[i].color);
            EXPECT_GT(d, 0.1) << k << " " << i;
            EXPECT_LE(d, a[i].dataError) << k << " " << i;
            EXPECT_LE(d, g[i].dataError + 1e-5) << k << " " << i;
        }
    }
}

TEST_F(DataError, TheKernelsCastAtAScaledStepAndBackAtTheirOwn)
{
    // The sampler's order measure through the GLSL drivers, in core and out of core: the rays at
    // 3 h estimate what a driver built with step 3 h estimates, and the next cast is at h again.
    BC_REQUIRE_GL();
    const Volume v = ball(24, 0.3);
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.progress = false;
    convertToStore(*volumeSource(v), path("ball.bcs"), opt);
    auto store = BrickStore::open(path("ball.bcs"));
    RenderVolume vol(v);
    const TransferFunction step({{0.0, {0, 0, 0}, 0}, {0.495, {0, 0, 0}, 0}, {0.505, {1.2, 0.9, 0.5}, 8}, {1.0, {1.2, 0.9, 0.5}, 8}});
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 24, 20);
    const auto pts = pixelCentresD(24, 20);
    const std::vector<glm::vec2> ptsF(pts.begin(), pts.end());
    constexpr std::size_t kRoomy = std::size_t(1) << 28;
    GpuRaycaster gpu(vol, step, fixedStep(1.0 / 100)), gpu3(vol, step, fixedStep(3.0 / 100));
    BrickedRaycaster bricked(*store, step, fixedStep(1.0 / 100), Lod::Full, kRoomy, kRoomy),
        bricked3(*store, step, fixedStep(3.0 / 100), Lod::Full, kRoomy, kRoomy);
    app::GpuPointEvaluator inCore(gpu, frame);
    app::BrickedPointEvaluator outOfCore(bricked, frame);
    const std::vector<RayOutput> expect[2] = {gpu3.castPoints(frame, ptsF), bricked3.castPoints(frame, ptsF)};
    PointEvaluator* evals[2] = {&inCore, &outOfCore};
    for (int k = 0; k < 2; ++k) {
        std::vector<glm::dvec4> before, after;
        std::vector<PointInfo> info, coarse;
        EvaluationCost cost;
        evals[k]->evaluate(pts, before, info, cost);
        ASSERT_TRUE(evals[k]->evaluateAtStepScale(pts, 3.0, coarse, cost)) << k;
        ASSERT_EQ(coarse.size(), pts.size());
        double fine2 = 0, coarse2 = 0;
        for (std::size_t i = 0; i < pts.size(); ++i) {
            EXPECT_NEAR(coarse[i].rayError, expect[k][i].rayError, 1e-6 + 1e-5 * expect[k][i].rayError) << k << " " << i;
            fine2 += info[i].rayError * info[i].rayError;
            coarse2 += coarse[i].rayError * coarse[i].rayError;
        }
        EXPECT_GT(coarse2, 2 * fine2) << k << ": cast at 3 h, not h";
        evals[k]->evaluate(pts, after, info, cost);
        EXPECT_EQ(before, after) << k << ": back at its own step";
    }
}

TEST_F(DataError, TheKernelBoundsALossyGpuCodecAsTheCpuReferenceDoes)
{
    BC_REQUIRE_GL();
    const Volume original = generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.apron = 2;
    opt.progress = false;
    opt.gpuCodecs = {GpuCodec::parse("q8")};
    convertToStore(*volumeSource(original), path("ml.bcs"), opt);
    auto store = BrickStore::open(path("ml.bcs"));
    const GpuCodec q8 = GpuCodec::parse("q8");
    const double delta = valueErrorBound(*store, q8);
    EXPECT_GT(delta, 0);
    EXPECT_EQ(valueErrorBound(*store, GpuCodec{}), 0.0);
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 40, 32);
    const auto ptsF = pixelCentres(40, 32);
    constexpr std::size_t kRoomy = std::size_t(1) << 28;
    BrickedRaycaster raw(*store, tf(), settings(), Lod::Full, kRoomy, kRoomy);
    BrickedRaycaster lossy(*store, tf(), settings(), Lod::Full, kRoomy, kRoomy, nullptr, q8, GpuDecode::Direct);
    EXPECT_EQ(lossy.valueError(), delta);
    const auto truth = raw.castPoints(frame, ptsF);
    const auto rays = lossy.castPoints(frame, ptsF);
    // The CPU reference with the codec's values and the same bound.
    RenderVolume vol(readStoreLevel(*store, 0));
    vol.setDecodedBricks(std::make_shared<DecodedLevel>(*store, 0, q8));
    CpuRaycaster cpu(vol, tf(), settings());
    cpu.setValueError(delta);
    const std::vector<glm::dvec2> pts(ptsF.begin(), ptsF.end());
    const auto ref = cpu.castPoints(frame, pts);
    EXPECT_EQ(raw.valueError(), 0.0);
    double a2 = 0, b2 = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        EXPECT_EQ(truth[i].dataError, 0.0);
        // Float against the lossless image's float rounding (the kernel's 1e-5).
        EXPECT_LE(rgbDistance(rays[i].color, truth[i].color), rays[i].dataError + 1e-5) << i;
        a2 += rays[i].dataError * rays[i].dataError;
        b2 += ref[i].dataError * ref[i].dataError;
    }
    // Per ray the two may read a value in neighbouring slack bins (float against double), each
    // a valid bound; over the image they agree closely.
    EXPECT_NEAR(std::sqrt(a2 / b2), 1.0, 0.02);
}

TEST_F(DataError, TheKernelBoundsShadingAndIsoSurfacesAsTheCpuReferenceDoes)
{
    BC_REQUIRE_GL();
    // In core: a quantised store's values, shaded, with an iso-surface in front of the medium,
    // against the kernel's own image of the original values (float against float).
    const Volume original = generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32);
    const double q = 0.005;
    auto store = quantised(original, q);
    RenderVolume exact{Volume(original)}, lossy(readStoreLevel(*store, 0));
    RenderSettings s = settings();
    s.effects.shading = true;
    s.effects.isoSurface = true;
    s.iso.value = 0.55;
    s.strictDataBound = true;
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 40, 32);
    const auto ptsF = pixelCentres(40, 32);
    const std::vector<glm::dvec2> pts(ptsF.begin(), ptsF.end());
    const auto truth = GpuRaycaster(exact, tf(), s).castPoints(frame, ptsF);
    const auto rays = GpuRaycaster(lossy, tf(), s, nullptr, q).castPoints(frame, ptsF);
    CpuRaycaster cpu(lossy, tf(), s);
    cpu.setValueError(q);
    const auto ref = cpu.castPoints(frame, pts);
    double a2 = 0, b2 = 0;
    std::size_t near = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        // Float against the lossless image's float rounding (the kernel's 1e-5).
        ASSERT_LE(rgbDistance(rays[i].color, truth[i].color), rays[i].dataError + 1e-5) << "ray " << i;
        a2 += rays[i].dataError * rays[i].dataError;
        b2 += ref[i].dataError * ref[i].dataError;
        near += std::fabs(rays[i].dataError - ref[i].dataError) <= 1e-4 + 1e-2 * ref[i].dataError ? 1 : 0;
    }
    // Float and double may read a value in neighbouring slack bins, or a value within q of the
    // iso value on one side and not the other: each a valid bound, and nearly all rays agree.
    EXPECT_GE(double(near), 0.97 * double(rays.size()));
    EXPECT_NEAR(std::sqrt(a2 / b2), 1.0, 0.1);
    // Out of core, the same stores and effects: gradients beside a crossing may read bricks left
    // out as empty (their minimum stands in for them).
    convertToStore(*volumeSource(original), path("ml.bcs"), [] {
        ConvertOptions o;
        o.brickSize = 8;
        o.progress = false;
        return o;
    }());
    auto ml = BrickStore::open(path("ml.bcs"));
    constexpr std::size_t kRoomy = std::size_t(1) << 28;
    const auto exactOoc = BrickedRaycaster(*ml, tf(), s, Lod::Full, kRoomy, kRoomy).castPoints(frame, ptsF);
    BrickedRaycaster lossyOoc(*store, tf(), s, Lod::Full, kRoomy, kRoomy);
    ASSERT_EQ(lossyOoc.valueError(), q);
    const auto ooc = lossyOoc.castPoints(frame, ptsF);
    for (std::size_t i = 0; i < ooc.size(); ++i)
        ASSERT_LE(rgbDistance(ooc[i].color, exactOoc[i].color), ooc[i].dataError + 1e-5) << "out of core, ray " << i;
    // Footprint level of detail, shaded: gradients read across brick faces, in bricks of other
    // levels' rows, against the same rays reading level 0.
    RenderSettings shaded = settings();
    shaded.effects.shading = true;
    shaded.strictDataBound = true;
    const CameraFrame small = CameraFrame::make(defaultCamera(), 12, 10);
    const auto smallPts = pixelCentres(12, 10);
    const auto full = BrickedRaycaster(*ml, tf(), shaded, Lod::Full, kRoomy, kRoomy).castPoints(small, smallPts);
    const auto coarse = BrickedRaycaster(*ml, tf(), shaded, Lod::Footprint, kRoomy, kRoomy).castPoints(small, smallPts);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < coarse.size(); ++i) {
        const double d = rgbDistance(coarse[i].color, full[i].color);
        differ += d > 1e-4 ? 1 : 0;
        EXPECT_LE(d, coarse[i].dataError + 1e-5) << "ray " << i;
    }
    EXPECT_GT(differ, coarse.size() / 4) << "the coarser levels change the image";
}

TEST_F(DataError, FootprintLevelOfDetailIsBoundedByEachBricksDifferenceFromLevelZero)
{
    BC_REQUIRE_GL();
    // Rays that read coarser levels bound how far their colour lies from the same rays reading
    // level 0 (the lossless reference), from the bounds the store records per brick
    // (BrickStore::lodErrors()); with the footprint of a small image most rays read level 1 or 2.
    const Volume original = generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.progress = false;
    convertToStore(*volumeSource(original), path("ml.bcs"), opt);
    auto store = BrickStore::open(path("ml.bcs"));
    ASSERT_FALSE(store->lodErrors().empty());
    const int w = 12, h = 10;
    const CameraFrame frame = CameraFrame::make(defaultCamera(), w, h);
    const auto pts = pixelCentres(w, h);
    constexpr std::size_t kRoomy = std::size_t(1) << 28;
    BrickedRaycaster full(*store, tf(), settings(), Lod::Full, kRoomy, kRoomy);
    BrickedRaycaster coarse(*store, tf(), settings(), Lod::Footprint, kRoomy, kRoomy);
    EXPECT_FALSE(full.boundsLevelOfDetail());
    EXPECT_TRUE(coarse.boundsLevelOfDetail());
    const auto truth = full.castPoints(frame, pts);
    const auto rays = coarse.castPoints(frame, pts);
    std::size_t coarser = 0, differ = 0;
    double est2 = 0, true2 = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        EXPECT_EQ(truth[i].dataError, 0.0);
        const std::uint32_t level = (rays[i].flags >> (BC_FLAG_LEVEL_SHIFT + 4)) & 15u;
        coarser += level > 0 ? 1 : 0;
        const double d = rgbDistance(rays[i].color, truth[i].color);
        differ += d > 1e-4 ? 1 : 0;
        // Float against the lossless image's float rounding (the kernel's 1e-5).
        EXPECT_LE(d, rays[i].dataError + 1e-5) << "ray " << i << " level " << level;
        est2 += rays[i].dataError * rays[i].dataError;
        true2 += d * d;
    }
    EXPECT_GT(coarser, rays.size() / 2);
    EXPECT_GT(differ, rays.size() / 4) << "the coarser levels change the image";
    EXPECT_GT(std::sqrt(est2 / true2), 1.0);
    // A ramp along the rays, emission only and linear in the value: the colour error is the sum
    // of the value errors along the ray, all of it in the bricks at the volume's faces (within
    // (2^L - 1) / 2 voxels of them), so every sample there must read its own brick's row (fast
    // steps too). A brick's bound is its largest difference, so the bound exceeds the truth by
    // about the brick's width over that of the band that differs.
    convertToStore(*volumeSource(generateVolume("ramp", {64, 16, 16}, ValueType::F32)), path("ramp.bcs"), opt);
    auto ramp = BrickStore::open(path("ramp.bcs"));
    const TransferFunction glow({{0.0, {0, 0, 0}, 0}, {1.0, {2, 2, 2}, 0}});
    Camera along;
    along.position = {3, 0.011, 0.017};
    along.fovY = 6;
    const CameraFrame alongFrame = CameraFrame::make(along, 6, 6);
    const auto alongPts = pixelCentres(6, 6);
    BrickedRaycaster rampFull(*ramp, glow, settings(), Lod::Full, kRoomy, kRoomy);
    BrickedRaycaster rampCoarse(*ramp, glow, settings(), Lod::Footprint, kRoomy, kRoomy);
    const auto rampTruth = rampFull.castPoints(alongFrame, alongPts);
    const auto rampRays = rampCoarse.castPoints(alongFrame, alongPts);
    std::size_t through = 0;
    for (std::size_t i = 0; i < rampRays.size(); ++i) {
        const double d = rgbDistance(rampRays[i].color, rampTruth[i].color);
        through += d > 1e-4 ? 1 : 0;
        EXPECT_LE(d, rampRays[i].dataError + 1e-5) << "ramp ray " << i;
    }
    EXPECT_GE(through, 4u) << "rays through both faces of the ramp";
    // Without the store's record (written before it was measured) no bound is claimed.
    const std::string manifest = path("ml.bcs") + "/" + store::kManifest;
    nlohmann::json doc = nlohmann::json::parse(std::ifstream(manifest));
    doc.erase("lod_error");
    std::ofstream(manifest) << doc.dump(2);
    auto old = BrickStore::open(path("ml.bcs"));
    BrickedRaycaster unbounded(*old, tf(), settings(), Lod::Footprint, kRoomy, kRoomy);
    EXPECT_FALSE(unbounded.boundsLevelOfDetail());
    const auto plain = unbounded.castPoints(frame, pts);
    for (std::size_t i = 0; i < plain.size(); ++i) {
        EXPECT_EQ(plain[i].dataError, 0.0);
        EXPECT_EQ(plain[i].color, rays[i].color) << "the bound changes no image, ray " << i;
    }
}

}  // namespace
}  // namespace brickcast
