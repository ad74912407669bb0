// SPDX-License-Identifier: MIT
// Sampler options and runs the sampler tests share (header only: the GL-free sampler tests use it
// without the rest of the test support library).
#pragma once

#include "sampler/adaptive_sampler.h"

#include <cstddef>

namespace brickcast::testing {

inline SamplerOptions samplerOptions(Estimator e, double tol = 1e-2, std::size_t m = 1000,
                                     int cell = 0)
{
    SamplerOptions o;
    o.estimator = e;
    o.tolerance = tol;
    o.m = m;
    o.initialCell = cell;
    return o;
}

/// Iterates @p s until it stops (or @p maxIterations), returning the last iteration's stats.
inline IterationStats runToEnd(AdaptiveSampler& s, int maxIterations = 10000)
{
    IterationStats st;
    for (int i = 0; i < maxIterations && !s.done(); ++i) st = s.step();
    return st;
}

}  // namespace brickcast::testing
