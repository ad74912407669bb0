// SPDX-License-Identifier: MIT
#pragma once
// Data-parallel loops on TBB's workers: every module's "do this for each brick / row / fragment".
#include <cstddef>
#include <functional>

namespace brickcast {

/// Runs body(i) for every i in [begin, end) on TBB's worker threads and the caller's (plain threads
/// under ThreadSanitizer: parallel.cpp says why), and returns when all are done; the first
/// exception a body throws is rethrown here (the others are dropped).
/// Bodies run in no particular order and must not touch each other's data.
void parallelFor(std::size_t begin, std::size_t end, const std::function<void(std::size_t)>& body);

}  // namespace brickcast
