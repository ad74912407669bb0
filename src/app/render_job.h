// SPDX-License-Identifier: MIT
// What `render` and `demo` share: render a scene's full image through the GLSL kernel (or the CPU
// reference), write the outputs, and report what it cost.
#pragma once

#include "gl/context.h"
#include "image/image.h"
#include "render/bricked_raycaster.h"
#include "render/cpu_raycaster.h"
#include "sampler/adaptive_sampler.h"
#include "scene/scene.h"

#include <nlohmann/json.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace brickcast::app {

struct RenderOptions {
    std::vector<std::string> outputs;  ///< .exr or .png paths
    gl::ContextKind gl = gl::ContextKind::Auto;
    bool cpu = false;  ///< use the CPU reference instead of the GLSL kernel
    bool verbose = false;
    bool progress = true;
    bool debugGl = false;
    std::optional<SamplerOptions> sampler;  ///< adaptive screen-space sampling instead of every pixel
    std::string everyIteration;             ///< adaptive: folder for each iteration's EXR and PNG
    std::string quadtree;                   ///< adaptive: PNG of the final quadtree over the image
    std::size_t gpuBudgetMiB = 512;         ///< brick stores: GPU brick pool
    std::size_t hostBudgetMiB = 1024;       ///< brick stores: host cache of decompressed bricks
    bool tolerateMissing = false;           ///< brick stores: render on past bricks that fail to read
    std::vector<std::string> preview;       ///< brick stores: write a preview first (coarser levels stand in)
    int repeat = 1;                         ///< brick stores: render this many times with the same caches
    bool storesInCore = false;              ///< brick stores: render level 0 in core (small stores, references)
    std::size_t benchLoader = 0;            ///< brick stores: afterwards, time reading this many loaded bricks against raw Blosc
};

struct RenderReport {
    Image image;
    nlohmann::json summary;
};

/// @throw brickcast::Error for bad input, GL failures or unwritable outputs.
RenderReport renderScene(const Scene& scene, const RenderOptions& options);

/// Creates the headless context, recording its time in @p seconds and its strings in @p glInfo.
std::unique_ptr<gl::Context> makeContext(const RenderOptions& opt, nlohmann::json& seconds, nlohmann::json& glInfo);

/// The adaptive path of renderScene (opt.sampler set): iterates the sampler to its stop, writes
/// the outputs, the quadtree and, when asked, every iteration, and reports each iteration.
RenderReport renderAdaptive(const Scene& scene, const RenderOptions& opt);

/// RGBA, samples and lookups of one ray per pixel; for brick stores (@p store) also the channels
/// level (finest pyramid level read, -1 without samples), level_max and missing, and the
/// attributes brickcast:complete, brickcast:rays_stand_in and brickcast:rays_missing.
Image raysToImage(const std::vector<RayOutput>& rays, int width, int height, bool store);

/// The sampler's current state as an image: reconstruction (R, G, B, A), error density and leaf size.
Image samplerImage(const AdaptiveSampler& s);

/// The reconstruction with every leaf's border drawn in green (like the paper's Figure 4 f/g).
Image quadtreeOverlay(const AdaptiveSampler& s);

/// The out-of-core counters as reported in --json and EXR attributes.
nlohmann::json outOfCoreSummary(const OutOfCoreStats& s);
/// The counters of @p br plus missing_bricks: each brick that failed to load, with its error.
nlohmann::json outOfCoreReport(const BrickedRaycaster& br, const BrickStore& store);
/// Every entry of @p report as an EXR attribute brickcast:KEY (its JSON text).
void addReportAttributes(Image& img, const nlohmann::json& report);

/// One line on stderr when @p rays (> 0) carry BC_FLAG_TRUNCATED: the driver ended their loops.
void warnTruncated(std::uint64_t rays);

/// Writes @p img to each of @p outputs by extension.
void writeOutputs(const Image& img, const std::vector<std::string>& outputs);

/// Checks output names before any work: each must end in .exr or .png. @throw ValueError.
void checkOutputNames(const std::vector<std::string>& outputs);

}  // namespace brickcast::app
