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
    d.deltas = deltas;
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

double DataSlack::lightBeyond(double pathLength, double background, const RenderSettings* s) const
{
    double medium = std::isfinite(radianceMax) ? std::min(radianceMax, emissionMax * pathLength) : emissionMax * pathLength;
    if (!s || !s->strictDataBound) return medium + background;
    // Lit, a sample emits at most E max(1, a0 + a1) + a2 A; the specular part gathers at most
    // a2 T over the rest of the ray (the integral of T A is the transmittance lost, at most T).
    const ShadingSettings& sh = s->shading;
    if (s->effects.shading) medium = medium * std::max(1.0, sh.ambient + sh.diffuse) + sh.specular;
    // An opaque surface beyond takes the background's place.
    if (s->effects.isoSurface) background = std::max(background, surfaceMax(sh, s->iso.color));
    return medium + background;
}

double gradientError(double delta, const glm::dvec3& h)
{
    return delta * glm::length(1.0 / h);
}

glm::dvec2 cosineRange(double cosine, double magnitude, double dg)
{
    if (!(dg > 0)) return {cosine, cosine};
    if (!(magnitude > dg)) return {0, 1};  // the exact gradient may point anywhere (or be flat)
    // |a/|a| - b/|b|| <= 2 |a - b| / |a|, and c moves by at most as much as the unit normal.
    const double dn = std::min(2.0, 2 * dg / magnitude);
    return {std::max(cosine - dn, 0.0), std::min(cosine + dn, 1.0)};
}

double litSlack(const LitSample& s, glm::dvec2 d, double dg, const ShadingSettings& sh, double reference,
                double emissionMax, const glm::dvec3& lit)
{
    const glm::dvec3 eLo = glm::max(s.emission - d.x, 0.0), eHi = glm::max(s.emission, glm::min(s.emission + d.x, emissionMax));
    const double aLo = std::max(s.absorption - d.y, 0.0), aHi = s.absorption + d.y;
    glm::dvec3 lo = eLo, hi = eHi;  // the exact sample absorbs nothing: unlit
    if (aHi > 0) {
        // The exact gradient's magnitude and cosine: within dg of this one's, or unknown where
        // none was read. k(|g|) = |g| / (|g| + r) rises with |g|; 0 where the exact sample may
        // be transparent (unlit is k = 0).
        const glm::dvec2 c = s.gradientTaken ? cosineRange(s.cosine, s.magnitude, dg) : glm::dvec2(0, 1);
        const double gLo = s.gradientTaken ? std::max(s.magnitude - dg, 0.0) : 0.0;
        const double gHi = s.gradientTaken ? s.magnitude + dg : INFINITY;
        auto weight = [&](double g) {
            if (!(g > 0)) return 0.0;
            return std::isinf(g) || !(reference > 0) ? 1.0 : g / (g + reference);
        };
        const double kLo = aLo > 0 ? weight(gLo) : 0.0, kHi = weight(gHi);
        // Rising in E, A and c; linear in k: the extremes at the box's corners, k at either end.
        auto shade = [&](const glm::dvec3& e, double a, double cos, double k) {
            return e * (1 - k + k * (sh.ambient + sh.diffuse * cos)) + k * sh.specular * std::pow(cos, sh.shininess) * a;
        };
        hi = glm::max(shade(eHi, aHi, c.y, kLo), shade(eHi, aHi, c.y, kHi));
        lo = glm::min(shade(eLo, aLo, c.x, kLo), shade(eLo, aLo, c.x, kHi));
    }
    const glm::dvec3 m = glm::max(hi - lit, lit - lo);
    return std::max({m.x, m.y, m.z, 0.0});
}

double surfaceMax(const ShadingSettings& sh, const std::array<double, 3>& color)
{
    const double c = std::max({color[0], color[1], color[2]});
    return c * (sh.ambient + sh.diffuse) + sh.specular;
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
