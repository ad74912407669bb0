// SPDX-License-Identifier: MIT
// `brickcast bench SUITE`: the sample-count benchmark harness (docs/bench.md). A suite lists scenes
// (each optionally converted into a brick store), sampler methods with their parameters and
// integrators; every run records one row per sampler iteration with its cost (rays, samples,
// bricks, bytes, seconds per stage) and its estimated and true error against a cached reference
// image, then the harness writes the rows, the "what accuracy costs" tables and the plots.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace brickcast::app {

struct BenchOptions {
    std::string suite;         ///< the suite file
    std::string out;           ///< folder for rows, tables, images and plots
    std::string cache;         ///< folder for converted stores and reference images
    bool refresh = false;      ///< rebuild the cached references (and stores)
    bool plots = true;         ///< run tools/bench_plots.py afterwards
    bool progress = true;
};

/// Runs the suite and returns its summary (what `--json` prints). @throw brickcast::Error for bad
/// suites, scenes or outputs.
nlohmann::json runBenchSuite(const BenchOptions& options);

}  // namespace brickcast::app
