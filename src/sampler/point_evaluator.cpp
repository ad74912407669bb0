// SPDX-License-Identifier: MIT
#include "sampler/point_evaluator.h"

namespace brickcast {

namespace {
void collect(const std::vector<RayOutput>& rays, std::vector<glm::dvec4>& out, EvaluationCost& cost)
{
    out.resize(rays.size());
    for (std::size_t i = 0; i < rays.size(); ++i) {
        out[i] = rays[i].color;
        cost.samples += rays[i].samples;
        cost.lookups += rays[i].lookups;
    }
    cost.rays += rays.size();
}
}  // namespace

void GpuPointEvaluator::evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out, EvaluationCost& cost)
{
    std::vector<glm::vec2> p(points.begin(), points.end());
    collect(mRaycaster.castPoints(mFrame, p), out, cost);
}

void BrickedPointEvaluator::evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out, EvaluationCost& cost)
{
    std::vector<glm::vec2> p(points.begin(), points.end());
    collect(mRaycaster.castPoints(mFrame, p), out, cost);
}

void CpuPointEvaluator::evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out, EvaluationCost& cost)
{
    collect(mRaycaster.castPoints(mFrame, points), out, cost);
}

void FunctionEvaluator::evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out, EvaluationCost& cost)
{
    out.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) out[i] = mF(points[i]);
    cost.rays += points.size();
}

}  // namespace brickcast
