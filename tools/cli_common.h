// SPDX-License-Identifier: MIT
// Flags shared by the rendering subcommands, and CLI11 glue.
#pragma once

#include "app/render_job.h"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace brickcast::tools {

#ifdef BRICKCAST_DEBUG_GL_DEFAULT
inline constexpr bool kDebugGlDefault = true;
#else
inline constexpr bool kDebugGlDefault = false;
#endif

struct CommonFlags {
    std::vector<std::string> outputs;
    std::string gl = "auto";
    bool verbose = false, json = false, noProgress = false, debugGl = kDebugGlDefault, cpu = false;
    std::optional<int> width, height;
    std::string sampler, everyIteration, quadtree, integrator;
    double tol = 1e-2;
    std::size_t m = 1000;
    int initialCell = 0;
    std::uint64_t maxRays = 0;
    std::optional<double> integratorTolerance;
    std::string filter;
    std::string gpuCodec, gpuDecode;
    std::optional<double> gpuDecodedShare;
    std::size_t gpuBudget = 512, hostBudget = 1024;
    bool tolerateMissing = false;
    bool strictDataBound = false;
    std::vector<std::string> preview;
    int repeat = 1;
    std::size_t benchLoader = 0;
};

/// Adds -o, --gl, --verbose, --json, --no-progress, --debug-gl, --cpu, --width, --height.
void addCommonFlags(CLI::App& app, CommonFlags& f);

/// Applies the flags to @p scene and returns the render options. @throw ValueError.
app::RenderOptions applyCommonFlags(const CommonFlags& f, Scene& scene);

/// For options that count (voxels, bytes, bricks, rays, MiB): the text must be a whole number of
/// at least @p min. CLI11 itself reads "-7" into an unsigned option as 2^64 - 7.
CLI::Validator wholeNumber(std::uint64_t min = 0,
                           std::uint64_t max = std::numeric_limits<std::uint64_t>::max());
/// The most MiB a budget option takes: its bytes must fit a size_t.
inline constexpr std::uint64_t kMaxMiB = std::numeric_limits<std::size_t>::max() >> 20;

/// Parses @p args into @p app. Returns 0 after printing help, or -1 to go on. @throw ValueError
/// with CLI11's message for a usage error (main prints it on one line and exits 1).
int parseArgs(CLI::App& app, const std::vector<std::string>& args);

/// Runs the job and prints either the JSON summary or the human one.
int renderAndReport(const Scene& scene, const app::RenderOptions& options, bool json);

}  // namespace brickcast::tools
