// SPDX-License-Identifier: MIT
// What `render` and `demo` share: render a scene's full image through the GLSL kernel (or the CPU
// reference), write the outputs, and report what it cost.
#pragma once

#include "gl/context.h"
#include "image/image.h"
#include "scene/scene.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace brickcast::tools {

struct RenderOptions {
    std::vector<std::string> outputs;  ///< .exr or .png paths
    gl::ContextKind gl = gl::ContextKind::Auto;
    bool cpu = false;  ///< use the CPU reference instead of the GLSL kernel
    bool verbose = false;
    bool progress = true;
    bool debugGl = false;
};

struct RenderReport {
    Image image;
    nlohmann::json summary;
};

/// @throw brickcast::Error for bad input, GL failures or unwritable outputs.
RenderReport renderScene(const Scene& scene, const RenderOptions& options);

/// Checks output names before any work: each must end in .exr or .png. @throw ValueError.
void checkOutputNames(const std::vector<std::string>& outputs);

/// Prints the one-paragraph human summary of @p summary to stdout.
void printSummary(const nlohmann::json& summary);

}  // namespace brickcast::tools
