// SPDX-License-Identifier: MIT
#include "render/transfer_function.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace brickcast {

TransferFunction::TransferFunction(std::vector<TfPoint> points) : mPoints(std::move(points))
{
    if (mPoints.empty()) throw ValueError("transfer function: needs at least one control point");
    if (mPoints.size() > kMaxPoints)
        throw ValueError("transfer function: at most " + std::to_string(kMaxPoints) +
                         " control points, got " + std::to_string(mPoints.size()));
    for (std::size_t i = 0; i < mPoints.size(); ++i) {
        const TfPoint& p = mPoints[i];
        std::string where = "transfer function: point " + std::to_string(i);
        if (!std::isfinite(p.value)) throw ValueError(where + ": value must be finite");
        if (i > 0 && !(p.value > mPoints[i - 1].value))
            throw ValueError(where + ": values must be strictly increasing (" +
                             std::to_string(mPoints[i - 1].value) + " then " +
                             std::to_string(p.value) + ")");
        auto checkCoef = [&](double c, const char* name) {
            if (!(c >= 0 && c <= kMaxCoefficient))
                throw ValueError(where + ": " + name + " must be in [0, 1e12], got " +
                                 std::to_string(c));
        };
        for (double e : p.emission) checkCoef(e, "emission");
        checkCoef(p.absorption, "absorption");
    }
}

TfSample TransferFunction::evaluate(double v) const
{
    TfSample s;
    if (std::isnan(v)) return s;
    const std::size_t n = mPoints.size();
    std::size_t hi = 0;
    while (hi < n && mPoints[hi].value < v) ++hi;
    const TfPoint* a;
    const TfPoint* b;
    double w;
    if (hi == 0) {
        a = b = &mPoints[0];
        w = 0;
    } else if (hi == n) {
        a = b = &mPoints[n - 1];
        w = 0;
    } else {
        a = &mPoints[hi - 1];
        b = &mPoints[hi];
        w = (v - a->value) / (b->value - a->value);
    }
    for (int c = 0; c < 3; ++c)
        s.emission[c] = a->emission[c] + w * (b->emission[c] - a->emission[c]);
    s.absorption = a->absorption + w * (b->absorption - a->absorption);
    return s;
}

TfSample TransferFunction::maxOver(double lo, double hi) const
{
    // Piecewise linear: the maximum is at an end of the interval or at a control point inside it.
    TfSample m = evaluate(lo);
    auto take = [&](const TfSample& s) {
        for (int c = 0; c < 3; ++c) m.emission[std::size_t(c)] = std::max(m.emission[std::size_t(c)], s.emission[std::size_t(c)]);
        m.absorption = std::max(m.absorption, s.absorption);
    };
    take(evaluate(hi));
    for (const TfPoint& p : mPoints)
        if (p.value > lo && p.value < hi) take(evaluate(p.value));
    return m;
}

}  // namespace brickcast
