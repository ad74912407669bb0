// SPDX-License-Identifier: MIT
// The value histogram behind the transfer-function editor: log counts in 64 bins.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace brickcast::tools {

/// Log counts (log1p) of @p count values, @p value(i) each, in 64 bins over [lo, hi];
/// non-finite values are left out.
template <class Value>
std::vector<float> logHistogram(std::size_t count, Value value, double lo, double hi)
{
    std::vector<float> h(64, 0.0f);
    for (std::size_t i = 0; i < count; ++i) {
        const double x = value(i);
        if (std::isfinite(x))
            h[std::size_t(std::clamp(int((x - lo) / (hi - lo) * 64), 0, 63))] += 1;
    }
    for (float& c : h) c = std::log1p(c);
    return h;
}

}  // namespace brickcast::tools
