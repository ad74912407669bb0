// SPDX-License-Identifier: MIT
#include "render/error_bounds.h"

#include "store/brick_store.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace brickcast {

double valueErrorBound(const BrickStore& store, const GpuCodec& codec)
{
    const StoreInfo& info = store.info();
    double delta = 0;
    if (info.quantize > 0) delta += info.quantize;
    if (info.half) {
        // Rounding to half: relative error 2^-11 for normal values, absolute 2^-25 below 2^-14.
        const double peak = std::max(std::fabs(info.valueMin), std::fabs(info.valueMax));
        delta += peak * std::ldexp(1.0, -11) + std::ldexp(1.0, -25);
    }
    if (!codec.raw() && store.hasPayloads(codec)) delta += store.payloads(codec).info.maxError;
    return delta;
}

int DataSlack::binOf(double v) const
{
    const float k = std::floor((float(v) - float(v0)) * float(binsPerUnit));
    if (!(k >= 0.0f && k < float(binsPerRow))) return -1;
    return int(k);
}

namespace {
/// Component-wise range (max - min) of emission and absorption over [lo, hi]: a piecewise-linear
/// function takes its extremes at the interval's ends or at control points inside it.
glm::dvec2 rangeOver(const TransferFunction& tf, double lo, double hi)
{
    std::vector<double> at{lo, hi};
    for (const TfPoint& p : tf.points())
        if (p.value > lo && p.value < hi) at.push_back(p.value);
    glm::dvec4 mn(INFINITY), mx(-INFINITY);
    for (double v : at) {
        TfSample s = tf.evaluate(v);
        glm::dvec4 x(s.emission[0], s.emission[1], s.emission[2], s.absorption);
        mn = glm::min(mn, x);
        mx = glm::max(mx, x);
    }
    glm::dvec4 r = mx - mn;
    return {std::max({r.x, r.y, r.z}), r.w};
}

/// The steepest slope of emission (over rgb) and of absorption over [lo, hi]: the largest of
/// the linear pieces that meet it (flat beyond the end points).
glm::dvec2 slopeOver(const TransferFunction& tf, double lo, double hi)
{
    const auto& pts = tf.points();
    glm::dvec2 m(0);
    for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
        const TfPoint &a = pts[i], &b = pts[i + 1];
        if (b.value <= lo || a.value >= hi) continue;
        const double w = b.value - a.value;
        for (int c = 0; c < 3; ++c) m.x = std::max(m.x, std::fabs(b.emission[std::size_t(c)] - a.emission[std::size_t(c)]) / w);
        m.y = std::max(m.y, std::fabs(b.absorption - a.absorption) / w);
    }
    return m;
}
}  // namespace

DataSlack dataSlack(const TransferFunction& tf, double delta, int bins)
{
    if (!(delta > 0)) return DataSlack{};
    return dataSlackRows(tf, {delta}, bins);
}

DataSlack dataSlackRows(const TransferFunction& tf, const std::vector<double>& deltas, int bins)
{
    DataSlack d;
    const auto& pts = tf.points();
    const double widest = deltas.empty() ? 0.0 : *std::max_element(deltas.begin(), deltas.end());
    if (pts.empty() || bins < 1 || !(widest > 0)) return d;
    const double lo = pts.front().value - widest, hi = pts.back().value + widest;
    if (!(hi > lo)) return d;
    const double width = (hi - lo) / bins;
    d.v0 = lo;
    d.binsPerUnit = 1.0 / width;
    d.binsPerRow = bins;
    for (const TfPoint& p : pts)
        for (double e : p.emission) d.emissionMax = std::max(d.emissionMax, e);
    // E / A of a linear piece is monotonic: its largest is at an end, or unbounded where an end
    // absorbs nothing and emits; an end with neither takes the piece's limit, the other end's.
    auto ratio = [](const TfPoint& p, const TfPoint& other) {
        double r = 0;
        for (int c = 0; c < 3; ++c) {
            const double e = p.emission[std::size_t(c)];
            if (p.absorption > 0) r = std::max(r, e / p.absorption);
            else if (e > 0) return std::numeric_limits<double>::infinity();
            else if (other.absorption > 0) r = std::max(r, other.emission[std::size_t(c)] / other.absorption);
            else if (other.emission[std::size_t(c)] > 0) return std::numeric_limits<double>::infinity();
        }
        return r;
    };
    if (pts.size() == 1) d.radianceMax = ratio(pts.front(), pts.front());  // flat: its one value
    for (std::size_t i = 0; i + 1 < pts.size(); ++i)
        d.radianceMax = std::max({d.radianceMax, ratio(pts[i], pts[i + 1]), ratio(pts[i + 1], pts[i])});
    d.bins.assign(deltas.size() * std::size_t(bins), glm::dvec2(0));
    for (std::size_t r = 0; r < deltas.size(); ++r) {
        const double delta = deltas[r];
        if (!(delta > 0)) continue;
        for (int k = 0; k < bins; ++k) {
            const double b0 = lo + k * width, b1 = b0 + width;
            // Two bounds of |f(w) - f(v)| for |w - v| <= delta, v in the bin: the range of f over
            // the widened bin, and delta times its steepest slope there (tight where delta is much
            // smaller than a bin); the smaller holds.
            const double a = b0 - width - delta, b = b1 + width + delta;
            d.bins[r * std::size_t(bins) + std::size_t(k)] = glm::min(rangeOver(tf, a, b), delta * slopeOver(tf, a, b));
        }
    }
    return d;
}

double DataSlack::lightBeyond(double pathLength, double background) const
{
    const double medium = std::isfinite(radianceMax) ? std::min(radianceMax, emissionMax * pathLength) : emissionMax * pathLength;
    return medium + background;
}

std::vector<double> LodLadder::deltas() const
{
    std::vector<double> out(std::size_t(rows), base);
    for (int r = 1; r < rows; ++r) out[std::size_t(r)] = base + std::ldexp(epsMax, r - rows + 1);
    return out;
}

std::uint32_t LodLadder::rowOf(double eps) const
{
    if (!(eps > 0)) return 0;
    if (!(epsMax > 0) || rows < 2) return std::uint32_t(std::max(0, rows - 1));
    int r = rows - 1 - int(std::floor(std::log2(epsMax / eps)));
    r = std::clamp(r, 1, rows - 1);
    while (r > 1 && std::ldexp(epsMax, r - 1 - rows + 1) >= eps) --r;  // the first that covers it
    while (r < rows - 1 && std::ldexp(epsMax, r - rows + 1) < eps) ++r;
    return std::uint32_t(r);
}

}  // namespace brickcast
