// SPDX-License-Identifier: MIT
#include "sampler/adaptive_sampler.h"

#include "core/error.h"
#include "testing/sampler_runs.h"

#include <gtest/gtest.h>

#include <functional>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <set>

namespace brickcast {
namespace {

using testing::runToEnd;
using testing::samplerOptions;

/// Wraps an evaluator, recording every point asked for.
class Recorder final : public PointEvaluator {
public:
    explicit Recorder(PointEvaluator& inner) : mInner(inner) {}
    void evaluate(const std::vector<glm::dvec2>& p, std::vector<glm::dvec4>& out, std::vector<PointInfo>& info,
                  EvaluationCost& c) override
    {
        batches.push_back(p.size());
        points.insert(points.end(), p.begin(), p.end());
        mInner.evaluate(p, out, info, c);
    }
    std::vector<glm::dvec2> points;
    std::vector<std::size_t> batches;

private:
    PointEvaluator& mInner;
};

glm::dvec4 linear(glm::dvec2 p)
{
    return {0.01 * p.x + 0.002 * p.y + 0.1, 0.5 - 0.003 * p.x, 0.2 + 0.004 * p.y, 1};
}

TEST(Sampler, LinearImageHasZeroFemErrorAndNoRefinement)
{
    FunctionEvaluator f(linear);
    AdaptiveSampler fem(96, 64, samplerOptions(Estimator::Fem), f);
    IterationStats st = fem.step();
    for (const auto& c : fem.cells()) EXPECT_LE(std::sqrt(c.eta2), 1e-6) << c.i0 << "," << c.j0;
    EXPECT_TRUE(st.done);
    EXPECT_EQ(st.stopReason, "tolerance");
    fem.step();
    EXPECT_EQ(fem.last().iteration, 0) << "no refinement of a linear image";
    AdaptiveSampler levoy(96, 64, samplerOptions(Estimator::Levoy), f);
    levoy.step();
    double maxEta = 0;
    for (const auto& c : levoy.cells()) maxEta = std::max(maxEta, c.eta2);
    EXPECT_GT(maxEta, 1e-4) << "Levoy's variance sees the gradient of a linear image";
}

/// An image with per-ray error estimates: the integrator's @p ray and the data's @p data at every
/// point, uniform over the image.
class WithErrors final : public PointEvaluator {
public:
    WithErrors(std::function<glm::dvec4(glm::dvec2)> f, double ray, double data) : mF(std::move(f)), mRay(ray), mData(data) {}
    void evaluate(const std::vector<glm::dvec2>& p, std::vector<glm::dvec4>& out, std::vector<PointInfo>& info,
                  EvaluationCost& c) override
    {
        out.resize(p.size());
        info.assign(p.size(), PointInfo{mRay, mData, 0});
        for (std::size_t i = 0; i < p.size(); ++i) out[i] = mF(p[i]);
        c.rays += p.size();
    }

private:
    std::function<glm::dvec4(glm::dvec2)> mF;
    double mRay, mData;
};

TEST(SamplerError, RayAndDataErrorsAddUpOverTheImage)
{
    // A constant per-ray error e over a W x H image has L2 norm e sqrt(W H): Simpson's rule over
    // each leaf's nodes integrates a constant exactly. eta_total adds the three parts.
    const int w = 96, h = 64;
    WithErrors f(linear, 2e-3, 5e-4);
    AdaptiveSampler s(w, h, samplerOptions(Estimator::Fem, 0), f);
    const IterationStats st = s.step();
    EXPECT_NEAR(st.etaRay, 2e-3 * std::sqrt(double(w * h)), 1e-9);
    EXPECT_NEAR(st.etaData, 5e-4 * std::sqrt(double(w * h)), 1e-9);
    EXPECT_NEAR(st.eta, st.etaScreen + st.etaRay + st.etaData, 1e-12);
    EXPECT_NEAR(st.etaRel, st.eta / st.norm, 1e-12);
    const AdaptiveSampler::PixelErrors px = s.pixelErrors();
    for (std::size_t i = 0; i < px.ray.size(); ++i) {
        ASSERT_NEAR(px.ray[i], 2e-3, 1e-7);
        ASSERT_NEAR(px.data[i], 5e-4, 1e-7);
    }
}

TEST(SamplerError, AToleranceBelowTheIntegratorsErrorStopsWithTheReasonNotALoop)
{
    // A linear image (no screen error) whose rays each err by 1 % of its mean: more rays cannot
    // reach 3e-3, so the first iteration stops and says why, naming the integrator.
    WithErrors f(linear, 0.01 * 0.35, 0);
    AdaptiveSampler s(96, 64, samplerOptions(Estimator::Fem, 3e-3), f);
    const IterationStats st = runToEnd(s);
    EXPECT_TRUE(st.done);
    EXPECT_EQ(st.stopReason, "error-floor");
    EXPECT_EQ(st.iteration, 0);
    EXPECT_GT(st.etaRel, 3e-3);
    EXPECT_NE(st.message.find("integrator"), std::string::npos) << st.message;
    // Within reach, the same image stops on the tolerance.
    AdaptiveSampler loose(96, 64, samplerOptions(Estimator::Fem, 3e-2), f);
    EXPECT_EQ(runToEnd(loose).stopReason, "tolerance");
}

TEST(SamplerError, TheFloorWaitsForTheScreenErrorToBeWithinTheTolerance)
{
    // A sharp edge (screen error) with a data error above the tolerance: the loop refines the
    // edge until the screen part is within the tolerance, then stops on the data's floor.
    auto edge = [](glm::dvec2 p) { return p.x < 40.3 ? glm::dvec4(0.2, 0.2, 0.2, 1) : glm::dvec4(0.8, 0.6, 0.4, 1); };
    WithErrors f(edge, 0, 0.02);
    AdaptiveSampler s(128, 128, samplerOptions(Estimator::Fem, 1e-2, 50), f);
    const IterationStats st = runToEnd(s);
    EXPECT_EQ(st.stopReason, "error-floor");
    EXPECT_GT(st.iteration, 0);
    EXPECT_LE(st.relative(st.etaScreen), 1e-2);
    EXPECT_NE(st.message.find("data"), std::string::npos) << st.message;
}

TEST(Sampler, BiquadraticImageHasZeroFemErrorAfterOneRefinement)
{
    // Q2 reproduces a biquadratic exactly. The initial leaves compare Q2 with the corners'
    // bilinear interpolant, so they are refined once; every leaf after that has eta_T = 0.
    FunctionEvaluator f([](glm::dvec2 p) {
        double x = p.x / 64, y = p.y / 64;
        return glm::dvec4(0.3 + x * x - 0.5 * x * y * y + 0.2 * y, 0.4 * x * y, 0.1 + 0.3 * x * x * y * y, 1);
    });
    AdaptiveSampler s(64, 64, samplerOptions(Estimator::Fem, 1e-9), f);
    s.step();
    IterationStats st = s.step();
    EXPECT_GT(st.refined, 0u);
    for (const auto& c : s.cells())
        if (c.alive) {
            EXPECT_LE(std::sqrt(c.eta2), 1e-9) << c.i0 << "," << c.j0 << " s=" << c.s;
        }
    EXPECT_LE(st.etaRel, 1e-9);
}

TEST(SamplerError, TheScreenEstimateScalesTheParentsErrorByTheMeasuredContraction)
{
    // Q2 interpolates a cubic with the error omega_h(x) = x (x - h/2) (x - h) times its leading
    // coefficient: every refinement scales the error's L2 norm by exactly beta = 1/8, and so the
    // hierarchical eta_T = |u_P - u_T| (its parent's error, seen at T's nodes) too. The measured
    // contraction is then 1/8, and beta * eta = (|e_P - e_T| / |e_P|) |e_T| with
    // | |e_P| - |e_T| | <= |e_P - e_T| <= |e_P| + |e_T| and |e_T| = |e_P| / 8: the estimate lies
    // within [7/8, 9/8] of the true error (the paper's eta_T alone: 7 to 9 times it). The true
    // error is summed over pixel centres, the estimate integrated: for cells of 16 pixels and more
    // the midpoint rule adds under 1 % (its error ~ s^-2 |e''| / 24 relative).
    const int n = 257;
    auto cubic = [](glm::dvec2 p) {
        double x = p.x / 256, y = p.y / 256;
        return glm::dvec4(x * x * x, 0.5 * y * y * y, 0.2, 1);
    };
    FunctionEvaluator f(cubic);
    AdaptiveSampler s(n, n, samplerOptions(Estimator::Uniform, 0.0, 1, 64), f);
    s.step();                            // cells of 64: Q2 against bilinear
    IterationStats st = s.step();        // 32: no contraction measured yet (the parents are initial)
    EXPECT_EQ(st.contraction, 1.0);
    for (int size : {16, 8}) {
        st = s.step();
        // Exact but for the image's border half-pixels, where the interpolants are extended
        // beyond the first nodes and the cells are not similar (measured: up to 3e-5 relative).
        EXPECT_NEAR(st.contraction, 0.125, 1e-4) << size;
        const auto& img = s.image();
        double true2 = 0;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                glm::dvec4 d = img[std::size_t(j) * n + std::size_t(i)] - cubic({i + 0.5, j + 0.5});
                true2 += glm::dot(glm::dvec3(d), glm::dvec3(d));
            }
        const double effectivity = st.etaScreen / std::sqrt(true2);
        EXPECT_GE(effectivity, 7.0 / 8 * 0.99) << size;
        EXPECT_LE(effectivity, 9.0 / 8 * 1.01) << size;
    }
}

/// A linear image whose rays estimate e0 (h / h0)^p: an integrator of order p, as its rays'
/// 3h companions see it at any step.
class OrderedErrors final : public PointEvaluator {
public:
    OrderedErrors(double e0, double p) : mE0(e0), mP(p) {}
    void evaluate(const std::vector<glm::dvec2>& pts, std::vector<glm::dvec4>& out, std::vector<PointInfo>& info,
                  EvaluationCost& c) override
    {
        out.resize(pts.size());
        for (std::size_t i = 0; i < pts.size(); ++i) out[i] = linear(pts[i]);
        info.assign(pts.size(), PointInfo{mE0, 0, 0});
        c.rays += pts.size();
    }
    bool evaluateAtStepScale(const std::vector<glm::dvec2>& pts, double scale, std::vector<PointInfo>& info,
                             EvaluationCost& c) override
    {
        info.assign(pts.size(), PointInfo{mE0 * std::pow(scale, mP), 0, 0});
        c.rays += pts.size();
        return true;
    }

private:
    double mE0, mP;
};

TEST(SamplerError, TheRaysEstimatesAreScaledByTheOrderMeasuredAtThreeSteps)
{
    // The rays assume second order (|C - C3| = 8 e_h). Measured 3^p at 3 h: with unrelated
    // signs |C - C3| = (9^p + 1)^(1/2) e_h, so eta_ray takes 8 / (9^p + 1)^(1/2), capped at the
    // rays' own 8 (scale 1 from p = 1.89 on) and at first order's 10^(1/2) (below p = 1, a
    // bounded integrand's midpoint rule does not err): 1 at p = 2, 8 / 10^(1/2) at p = 1 and
    // below, 8 / 17^(1/2) at 3^p = 4.
    const int w = 64, h = 48;
    for (auto [p, scale] : {std::pair{2.0, 1.0}, {1.0, 8 / std::sqrt(10.0)}, {std::log(4.0) / std::log(3.0), 8 / std::sqrt(17.0)},
                            {3.0, 1.0}, {0.2, 8 / std::sqrt(10.0)}}) {
        OrderedErrors f(1e-3, p);
        AdaptiveSampler s(w, h, samplerOptions(Estimator::Fem, 0.0, 10, 16), f);
        const IterationStats st = s.step();
        EXPECT_NEAR(st.rayOrderRatio, std::pow(3.0, p), 1e-9) << p;
        EXPECT_NEAR(st.rayScale, scale, 1e-9) << p;
        EXPECT_NEAR(st.etaRay, scale * 1e-3 * std::sqrt(double(w * h)), 1e-9) << p;
        EXPECT_EQ(st.rays, 2 * st.newNodes) << "the casts at 3 h count";
        for (float e : s.pixelErrors().ray) ASSERT_NEAR(e, scale * 1e-3, 1e-7) << p;
    }
    // An evaluator that cannot cast at 3 h (the default): nothing measured, nothing scaled.
    WithErrors plain(linear, 1e-3, 0);
    AdaptiveSampler s(w, h, samplerOptions(Estimator::Fem, 0.0, 10, 16), plain);
    const IterationStats st = s.step();
    EXPECT_EQ(st.rayOrderRatio, 0.0);
    EXPECT_EQ(st.rayScale, 1.0);
    EXPECT_EQ(st.rays, st.newNodes);
}

TEST(SamplerError, AContractionNeedsSixteenRefinedLeaves)
{
    // One refined leaf whose children happen to be exact would zero its level's estimate: until
    // 16 leaves past the initial grid are refined (here 4 leaves an iteration) nothing is scaled;
    // then the cubic's contraction, 1/8, is.
    auto cubic = [](glm::dvec2 p) {
        double x = p.x / 256;
        return glm::dvec4(x * x * x, 0.3, 0.2, 1);
    };
    FunctionEvaluator f(cubic);
    AdaptiveSampler s(257, 257, samplerOptions(Estimator::Fem, 0.0, 4, 64), f);
    bool measured = false;
    for (int it = 0; it < 40 && !measured; ++it) {
        const IterationStats st = s.step();
        std::size_t refined = 0;
        double eta2 = 0;
        for (const auto& c : s.cells()) {
            refined += !c.alive && c.s < 64 ? 1 : 0;
            if (c.alive && c.s > 2) eta2 += c.eta2;
        }
        if (refined < 16) {
            ASSERT_EQ(st.contraction, 1.0) << refined;
            ASSERT_NEAR(st.etaScreen, std::sqrt(eta2), 1e-12 * std::sqrt(eta2)) << refined;
        } else {
            EXPECT_NEAR(st.contraction, 0.125, 1e-4) << refined;  // (border half-pixels: see above)
            measured = true;
        }
    }
    EXPECT_TRUE(measured);
}

TEST(SamplerError, LevoysEstimateIsNotScaled)
{
    FunctionEvaluator f([](glm::dvec2 p) { return glm::dvec4(std::sin(p.x * 0.3), 0, 0, 1); });
    AdaptiveSampler s(64, 64, samplerOptions(Estimator::Levoy, 0.0, 8, 16), f);
    IterationStats st;
    for (int k = 0; k < 4; ++k) st = s.step();
    EXPECT_EQ(st.contraction, 1.0);
    double eta2 = 0;
    for (const auto& c : s.cells())
        if (c.alive && c.s > 2) eta2 += c.eta2;
    EXPECT_NEAR(st.etaScreen, std::sqrt(eta2), 1e-9 * std::sqrt(eta2));
}

TEST(Sampler, NormIsTheL2NormOverTheImage)
{
    // ||u_n||^2 = integral over the image (each pixel a unit square) of |u|^2 (rgb), exact by
    // Gauss quadrature per leaf, overhanging cells clipped: W * H * |c|^2 for a constant image.
    FunctionEvaluator f([](glm::dvec2) { return glm::dvec4(0.5, 0.25, 1.0, 1.0); });
    AdaptiveSampler s(37, 21, samplerOptions(Estimator::Fem, 1e-2, 10, 8), f);
    IterationStats st = s.step();
    EXPECT_NEAR(st.norm * st.norm, 37.0 * 21.0 * (0.25 + 0.0625 + 1.0), 1e-9);
}

TEST(Sampler, HeapMarkingPicksTheLargestWithDeterministicTies)
{
    std::mt19937 rng(7);
    std::vector<double> eta(5000);
    for (auto& e : eta) e = double(rng() % 300);  // many ties
    for (std::size_t m : {std::size_t(1), std::size_t(17), std::size_t(1000), std::size_t(6000)}) {
        auto picked = AdaptiveSampler::largest(eta, m);
        std::vector<std::size_t> order(eta.size());
        std::iota(order.begin(), order.end(), 0);
        std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return eta[a] > eta[b]; });
        order.resize(std::min(m, eta.size()));
        EXPECT_EQ(picked, order) << "m = " << m << ": ties go to the lower index";
    }
}

TEST(Sampler, NoNodeIsCastTwiceAndEveryBatchIsOneIteration)
{
    FunctionEvaluator f([](glm::dvec2 p) {
        double r = std::hypot(p.x - 40.3, p.y - 27.9);
        return glm::dvec4(r < 17 ? 1.0 : 0.1, std::sin(p.x * 0.2), 0.3, 1);
    });
    Recorder rec(f);
    AdaptiveSampler s(77, 53, samplerOptions(Estimator::Fem, 1e-4, 50, 8), rec);
    std::uint64_t newNodes = 0;
    int iterations = 0;
    while (!s.done()) {
        newNodes += s.step().newNodes;
        ++iterations;
    }
    std::set<std::pair<double, double>> distinct;
    for (auto p : rec.points) distinct.insert({p.x, p.y});
    EXPECT_EQ(distinct.size(), rec.points.size()) << "a node was cast twice";
    EXPECT_EQ(s.last().rays, rec.points.size());
    EXPECT_EQ(newNodes, s.last().rays);
    EXPECT_EQ(std::size_t(iterations), rec.batches.size()) << "each iteration casts its new nodes in one batch";
    for (auto p : rec.points) {
        EXPECT_EQ(p.x - std::floor(p.x), 0.5) << "nodes sit at pixel centres";
        EXPECT_EQ(p.y - std::floor(p.y), 0.5);
    }
}

glm::dvec4 disc(glm::dvec2 p)
{
    const double r = std::hypot(p.x - 40.3, p.y - 27.9);
    return {r < 17 ? 1.0 : 0.1, 0.5 + 0.5 * std::sin(p.x * 0.2), 0.3, 1};
}

TEST(Sampler, TimeSlicedIterationsGiveTheSameResultAndShowOnlyCompletedOnes)
{
    FunctionEvaluator f(disc);
    AdaptiveSampler whole(77, 53, samplerOptions(Estimator::Fem, 1e-4, 50, 8), f);
    Recorder rec(f);
    AdaptiveSampler sliced(77, 53, samplerOptions(Estimator::Fem, 1e-4, 50, 8), rec);
    std::vector<IterationStats> wholeStats;
    std::vector<std::vector<glm::dvec4>> wholeImages;
    while (!whole.done()) {
        wholeStats.push_back(whole.step());
        wholeImages.push_back(whole.image());
    }
    // A deadline already past: every call casts one minimal chunk.
    std::vector<glm::dvec4> shown = sliced.image();
    std::size_t completed = 0, calls = 0;
    while (!sliced.done()) {
        const std::uint64_t version = sliced.version();
        const bool done = sliced.advance(Clock::now());
        ++calls;
        if (!done) {
            // Mid-iteration the screen keeps the last completed reconstruction.
            EXPECT_EQ(sliced.version(), version);
            ASSERT_EQ(sliced.image(), shown) << "a partly cast iteration showed on screen";
            EXPECT_LT(sliced.progress().first, sliced.progress().second);
            continue;
        }
        ASSERT_LT(completed, wholeStats.size());
        const IterationStats& a = sliced.last();
        const IterationStats& b = wholeStats[completed++];
        EXPECT_EQ(a.iteration, b.iteration);
        EXPECT_EQ(a.rays, b.rays);
        EXPECT_EQ(a.newNodes, b.newNodes);
        EXPECT_EQ(a.etaRel, b.etaRel);
        EXPECT_EQ(a.stopReason, b.stopReason);
        shown = sliced.image();
        EXPECT_EQ(shown, wholeImages[completed - 1]) << "iteration " << a.iteration;
    }
    EXPECT_EQ(completed, wholeStats.size());
    EXPECT_EQ(sliced.image(), whole.image());
    EXPECT_GT(calls, 2 * completed) << "iterations were split over several calls";
    // After the initial grid (one chunk: its values make the first image), chunks follow the deadline.
    for (std::size_t i = 1; i < rec.batches.size(); ++i) EXPECT_LE(rec.batches[i], 64u);
}

TEST(Sampler, ARestartMidIterationDropsItsPartlyCastNodes)
{
    FunctionEvaluator f(disc);
    AdaptiveSampler whole(77, 53, samplerOptions(Estimator::Fem, 1e-3, 50, 8), f);
    runToEnd(whole);
    AdaptiveSampler s(77, 53, samplerOptions(Estimator::Fem, 1e-3, 50, 8), f);
    s.step();
    EXPECT_FALSE(s.advance(Clock::now()));
    ASSERT_GT(s.progress().first, 0u);
    ASSERT_EQ(s.iteration(), 1);
    s.restart();
    EXPECT_EQ(s.progress(), (std::pair<std::size_t, std::size_t>{0, 0}));
    EXPECT_EQ(s.iteration(), 0);
    for (const glm::dvec4& c : s.image()) ASSERT_EQ(c, glm::dvec4(0)) << "stale cells after the restart";
    runToEnd(s);
    EXPECT_EQ(s.image(), whole.image());
    EXPECT_EQ(s.last().rays, whole.last().rays);
}

/// Gives stand-in values (a constant) for its first @p waits calls, as a streaming evaluator does
/// while it fetches data, then the exact ones.
class Streaming final : public PointEvaluator {
public:
    Streaming(PointEvaluator& exact, int waits) : mExact(exact), mWaits(waits) {}
    void evaluate(const std::vector<glm::dvec2>& p, std::vector<glm::dvec4>& out, std::vector<PointInfo>& info,
                  EvaluationCost& c) override
    {
        mExact.evaluate(p, out, info, c);
    }
    std::size_t evaluateSome(const std::vector<glm::dvec2>& p, std::vector<glm::dvec4>& out,
                             std::vector<PointInfo>& info, EvaluationCost& c, Clock::time_point) override
    {
        if (mWaits-- > 0) {
            out.assign(p.size(), glm::dvec4(0.25, 0.5, 0.75, 1));
            return 0;
        }
        evaluate(p, out, info, c);
        return p.size();
    }

private:
    PointEvaluator& mExact;
    int mWaits;
};

TEST(Sampler, StandInValuesShowTheFirstImageUntilTheExactOnesArrive)
{
    FunctionEvaluator f(disc);
    AdaptiveSampler exact(77, 53, samplerOptions(Estimator::Fem, 1e-3, 50, 8), f);
    exact.step();
    Streaming streaming(f, 2);
    AdaptiveSampler s(77, 53, samplerOptions(Estimator::Fem, 1e-3, 50, 8), streaming);
    for (int k = 0; k < 2; ++k) {
        EXPECT_FALSE(s.advance(Clock::now()));  // a slice already over: one call of the evaluator
        ASSERT_TRUE(s.provisional());
        // Constant node values reconstruct to that constant on every pixel (Q2 reproduces constants).
        for (const glm::dvec4& c : s.image()) ASSERT_NEAR(glm::length(c - glm::dvec4(0.25, 0.5, 0.75, 1)), 0.0, 1e-12);
        EXPECT_EQ(s.last().rays, 0u) << "stand-ins are not counted as cast";
    }
    EXPECT_TRUE(s.advance(Clock::now()));
    EXPECT_FALSE(s.provisional());
    EXPECT_EQ(s.image(), exact.image());
    EXPECT_EQ(s.last().rays, exact.last().rays);
}

TEST(Sampler, PixelAccuracyReproducesThePerPixelImageExactly)
{
    for (auto [w, h] : {std::pair{1, 1}, std::pair{1, 9}, std::pair{13, 1}, std::pair{37, 22}, std::pair{64, 64}}) {
        FunctionEvaluator f([](glm::dvec2 p) { return glm::dvec4(std::sin(p.x) * std::cos(0.7 * p.y), p.x * 0.01, 0.5, 1); });
        AdaptiveSampler s(w, h, samplerOptions(Estimator::Fem, 0.0, 7, 4), f);
        IterationStats st = runToEnd(s);
        EXPECT_EQ(st.stopReason, "pixel-accuracy") << w << "x" << h;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                glm::dvec4 want(std::sin(x + 0.5) * std::cos(0.7 * (y + 0.5)), (x + 0.5) * 0.01, 0.5, 1);
                ASSERT_EQ(s.image()[std::size_t(y) * std::size_t(w) + std::size_t(x)], want) << w << "x" << h << " at " << x << "," << y;
            }
    }
}

TEST(Sampler, HardCasesStayFinite)
{
    // All black: ||u|| = 0, eta_rel defined, immediate stop.
    FunctionEvaluator black([](glm::dvec2) { return glm::dvec4(0); });
    AdaptiveSampler b(50, 30, samplerOptions(Estimator::Fem), black);
    IterationStats st = b.step();
    EXPECT_EQ(st.etaRel, 0.0);
    EXPECT_TRUE(st.done);
    // m larger than the refinable leaves; non-power-of-two sizes with overhanging cells.
    FunctionEvaluator f([](glm::dvec2 p) { return glm::dvec4(p.x > 20 ? 1 : 0, 0, 0, 1); });
    AdaptiveSampler big(45, 31, samplerOptions(Estimator::Fem, 1e-6, 1000000, 16), f);
    st = runToEnd(big);
    EXPECT_TRUE(std::isfinite(st.etaRel));
    EXPECT_TRUE(st.done);
    for (Estimator e : {Estimator::Levoy, Estimator::Uniform}) {
        AdaptiveSampler o(45, 31, samplerOptions(e, 1e-3, 5, 8), f);
        st = runToEnd(o);
        EXPECT_TRUE(std::isfinite(st.eta));
        EXPECT_TRUE(st.done);
    }
    EXPECT_THROW(AdaptiveSampler(0, 5, samplerOptions(Estimator::Fem), f), ValueError);
    EXPECT_THROW(AdaptiveSampler(5, 5, samplerOptions(Estimator::Fem, 1e-2, 10, 6), f), ValueError);
}

TEST(Sampler, RayBudgetIsRespected)
{
    FunctionEvaluator f([](glm::dvec2 p) { return glm::dvec4(std::sin(p.x * 0.3) * std::sin(p.y * 0.3), 0, 0, 1); });
    SamplerOptions o = samplerOptions(Estimator::Fem, 0.0, 100, 16);
    o.maxRays = 2000;
    AdaptiveSampler s(128, 128, o, f);
    IterationStats st = runToEnd(s);
    EXPECT_EQ(st.stopReason, "max-rays");
    EXPECT_LE(st.rays, 2000u);
}

TEST(Sampler, UniformRefinesEveryLeafEachIteration)
{
    FunctionEvaluator f([](glm::dvec2 p) { return glm::dvec4(std::sin(p.x * 0.3), 0, 0, 1); });
    AdaptiveSampler s(64, 64, samplerOptions(Estimator::Uniform, 0.0, 1, 16), f);
    s.step();
    IterationStats st = s.step();
    EXPECT_EQ(st.refined, 16u);  // 4x4 cells of 16 px -> all refined
    for (const auto& c : s.cells())
        if (c.alive) {
            EXPECT_EQ(c.s, 8);
        }
}

}  // namespace
}  // namespace brickcast
