// SPDX-License-Identifier: MIT
// What the sampler asks of a renderer: RGBA at a batch of image-plane points. The sampler knows
// nothing else about rendering; the GLSL kernel and the CPU reference answer through adapters in
// app/point_evaluators.h, analytic test images through FunctionEvaluator.
#pragma once

#include "core/stopwatch.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <functional>
#include <vector>

namespace brickcast {

struct EvaluationCost {
    std::uint64_t rays = 0, samples = 0, lookups = 0;
};

/// What a ray reports beside its colour (docs/error.md): its error estimates and where its
/// values came from.
struct PointInfo {
    double rayError = 0;      ///< the integrator's error estimate (rgb norm; shaders/raycast_points.comp)
    double dataError = 0;     ///< first-order bound of the colour error from lossy values
    std::uint32_t flags = 0;  ///< BC_FLAG_* of shaders/raycast_layout.h (levels read, stand-in, missing)
};

class PointEvaluator {
public:
    virtual ~PointEvaluator() = default;
    /// Fills @p out with one RGBA per point (pixel coordinates) and @p info with what each ray
    /// reports beside it (or leaves @p info empty: no estimates, exact values), and adds what it
    /// cost to @p cost.
    virtual void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                          std::vector<PointInfo>& info, EvaluationCost& cost) = 0;
    /// Time-sliced form for interactive use: evaluates a leading part of @p points and returns
    /// how many (@p out holds their values; it may also hold stand-in values for all the others,
    /// then its size is points.size()). An evaluator that streams data may spend the time until
    /// @p deadline fetching what the points need instead, returning 0; called again with the same
    /// points it makes progress. The default evaluates all of them at once.
    virtual std::size_t evaluateSome(const std::vector<glm::dvec2>& points,
                                     std::vector<glm::dvec4>& out, std::vector<PointInfo>& info,
                                     EvaluationCost& cost, Clock::time_point deadline)
    {
        (void)deadline;
        evaluate(points, out, info, cost);
        return points.size();
    }
    /// Casts @p points again with the integrator's step times @p stepScale and fills @p info with
    /// what those rays report beside their colour, adding what it cost to @p cost: the sampler
    /// measures the order of the rays' error estimates so (docs/error.md "The integrator's
    /// order"). Returns false, casting nothing, where the rays carry no estimate whose order can
    /// be measured that way (RenderSettings::stepOrderMeasurable) or the evaluator cannot cast at
    /// once (the default).
    virtual bool evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale,
                                     std::vector<PointInfo>& info, EvaluationCost& cost)
    {
        (void)points, (void)stepScale, (void)info, (void)cost;
        return false;
    }
};

/// An image given as a function of the point (tests: linear and biquadratic images).
class FunctionEvaluator final : public PointEvaluator {
public:
    explicit FunctionEvaluator(std::function<glm::dvec4(glm::dvec2)> f) : mF(std::move(f)) {}
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                  std::vector<PointInfo>& info, EvaluationCost& cost) override;

private:
    std::function<glm::dvec4(glm::dvec2)> mF;
};

}  // namespace brickcast
