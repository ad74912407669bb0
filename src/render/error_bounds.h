// SPDX-License-Identifier: MIT
// What lossy values cost a ray (docs/error.md): the largest error of the values a renderer reads,
// and the slack table through which the GLSL kernel and the CPU reference turn it into a
// first-order bound of each ray's colour error.
#pragma once

#include "render/render_settings.h"
#include "render/transfer_function.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace brickcast {

class BrickStore;
struct GpuCodec;

/// The largest |value read - value converted| a renderer of @p store sees through @p codec: the
/// store's quantisation bound (--quantize), the rounding of half floats (--half), plus the GPU
/// codec's error measured at conversion (against the grid, so the two add). 0 when lossless.
double valueErrorBound(const BrickStore& store, const GpuCodec& codec);

/// For values known to within +-delta: per bin of values, how much the transfer function's
/// emission (the largest change over rgb) and absorption can change: the smaller of their range
/// and delta times their steepest slope, over the bin widened by delta and by one bin each way (so
/// a value rounded into a neighbouring bin is still covered). Beyond the table the function is
/// flat within delta: no change.
struct DataSlack {
    double v0 = 0;           ///< value where bin 0 begins
    double binsPerUnit = 0;  ///< bins per data unit
    int binsPerRow = 0;      ///< bins of one row
    double emissionMax = 0;  ///< the transfer function's largest emission (over rgb): what no value exceeds
    /// The most light a ray can gather from any medium and remaining transmittance T, over T: the
    /// largest emission over absorption (over rgb) of any value; infinite where some value emits
    /// without absorbing. (A segment adds T (1 - t) E / A while T falls by T (1 - t).)
    double radianceMax = 0;
    /// With @p pathLength the longest path and @p background the largest background channel: the
    /// most light a ray still gathers beyond where it stops, over its transmittance there. Under
    /// @p s's strict data bound (RenderSettings::strictDataBound) the medium is lit where @p s
    /// shades, and an iso-surface beyond may take the background's place.
    double lightBeyond(double pathLength, double background, const RenderSettings* s = nullptr) const;
    std::vector<glm::dvec2> bins;  ///< x: emission change, y: absorption change; row after row
    std::vector<double> deltas;    ///< each row's value error
    /// The bin of @p v, as the kernel finds it (in float), or -1 beyond the table.
    int binOf(double v) const;
    std::size_t rows() const { return binsPerRow > 0 ? bins.size() / std::size_t(binsPerRow) : 0; }
};

/// Shading under lossy values (docs/error.md): a lit sample's colour is
/// E (1 - k + k (a0 + a1 c)) + k a2 c^w A, with c = |n . d| and k = |g| / (|g| + r). Where each value
/// read (the sample's and its gradient's six) is off by up to delta, E and A are off by up to the
/// slack table's dE and dA, each gradient component i by delta / h_i, so the gradient by up to
/// dg = delta |1/h| (gradientError()), and its unit normal by up to min(2, 2 dg / |g|).
struct LitSample {
    glm::dvec3 emission{0};      ///< E, before shading
    double absorption = 0;       ///< A
    bool gradientTaken = false;  ///< its gradient was read (A > 0): magnitude and cosine hold
    double magnitude = 0;        ///< |g|, 0 where flat
    double cosine = 0;           ///< c, where |g| > 0
};

/// dg of gradients by central differences of spacing @p h from values off by up to @p delta.
double gradientError(double delta, const glm::dvec3& h);

/// The range of c = |n . d| when the gradient of magnitude @p magnitude (0: flat, no normal) and
/// cosine @p cosine is off by up to @p dg.
glm::dvec2 cosineRange(double cosine, double magnitude, double dg);

/// How far (largest over rgb) the lit colour of sample @p s, @p lit as shaded, can lie from what
/// the exact values give, with @p d the slack table's emission and absorption change at its value,
/// @p dg its gradient's error, @p reference r, @p emissionMax the largest emission of any value.
/// Unlit samples (A = 0: no gradient read) may be lit in the exact data if A + dA > 0: any normal,
/// k up to 1.
double litSlack(const LitSample& s, glm::dvec2 d, double dg, const ShadingSettings& sh, double reference,
                double emissionMax, const glm::dvec3& lit);

/// The largest channel of an iso-surface of @p color as brightly as it can be shaded (c = 1).
double surfaceMax(const ShadingSettings& sh, const std::array<double, 3>& color);

/// The slack table of @p tf for values off by up to @p delta (> 0), @p bins bins.
DataSlack dataSlack(const TransferFunction& tf, double delta, int bins);

/// Slack tables for values off by up to each of @p deltas (>= 0, the largest > 0), one row each,
/// on one bin layout: the transfer function's points widened by the largest.
DataSlack dataSlackRows(const TransferFunction& tf, const std::vector<double>& deltas, int bins);

/// Footprint level of detail (docs/error.md): a brick at level L reads values within
/// base + eps of level 0's, eps its bound from the store (BrickStore::lodErrors()). The slack
/// table's rows cover a ladder of eps: row 0 none, row r > 0 epsMax 2^(r - rows + 1).
struct LodLadder {
    double base = 0, epsMax = 0;
    int rows = 1;
    /// The value error of each row: base + its eps.
    std::vector<double> deltas() const;
    /// The first row whose eps is at least @p eps (<= epsMax).
    std::uint32_t rowOf(double eps) const;
};

}  // namespace brickcast
