// SPDX-License-Identifier: MIT
#include "sampler/point_evaluator.h"

namespace brickcast {

void FunctionEvaluator::evaluate(const std::vector<glm::dvec2>& points,
                                 std::vector<glm::dvec4>& out, std::vector<PointInfo>& info,
                                 EvaluationCost& cost)
{
    info.clear();
    out.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) out[i] = mF(points[i]);
    cost.rays += points.size();
}

}  // namespace brickcast
