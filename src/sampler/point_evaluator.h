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

class PointEvaluator {
public:
    virtual ~PointEvaluator() = default;
    /// Fills @p out with one RGBA per point (pixel coordinates) and adds what it cost to @p cost.
    virtual void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                          EvaluationCost& cost) = 0;
    /// Time-sliced form for interactive use: evaluates a leading part of @p points and returns
    /// how many (@p out holds their values; it may also hold stand-in values for all the others,
    /// then its size is points.size()). An evaluator that streams data may spend the time until
    /// @p deadline fetching what the points need instead, returning 0; called again with the same
    /// points it makes progress. The default evaluates all of them at once.
    virtual std::size_t evaluateSome(const std::vector<glm::dvec2>& points,
                                     std::vector<glm::dvec4>& out, EvaluationCost& cost,
                                     Clock::time_point deadline)
    {
        (void)deadline;
        evaluate(points, out, cost);
        return points.size();
    }
};

/// An image given as a function of the point (tests: linear and biquadratic images).
class FunctionEvaluator final : public PointEvaluator {
public:
    explicit FunctionEvaluator(std::function<glm::dvec4(glm::dvec2)> f) : mF(std::move(f)) {}
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                  EvaluationCost& cost) override;

private:
    std::function<glm::dvec4(glm::dvec2)> mF;
};

}  // namespace brickcast
