// SPDX-License-Identifier: MIT
// Wall-clock timing of stages (steady clock), as the reports and counters give it in seconds.
#pragma once

#include <chrono>

namespace brickcast {

using Clock = std::chrono::steady_clock;

/// Seconds from @p t0 until now.
inline double secondsSince(Clock::time_point t0)
{
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace brickcast
