// SPDX-License-Identifier: MIT
// What lossy values cost a ray (docs/error.md): the largest error of the values a renderer reads,
// and the slack table through which the GLSL kernel and the CPU reference turn it into a
// first-order bound of each ray's colour error.
#pragma once

#include "render/transfer_function.h"

#include <glm/glm.hpp>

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
    std::vector<glm::dvec2> bins;  ///< x: emission change, y: absorption change
    /// The bin of @p v, as the kernel finds it (in float), or -1 beyond the table.
    int binOf(double v) const;
};

/// The slack table of @p tf for values off by up to @p delta (> 0), @p bins bins.
DataSlack dataSlack(const TransferFunction& tf, double delta, int bins);

}  // namespace brickcast
