// SPDX-License-Identifier: MIT
// The bench harness's cache (BenchOptions::cache): converted stores and reference images, each
// kept under a name holding a hash of what determines it (the store's source and layout; the
// reference's scene, store manifest and shaders), so that a change rebuilds it and nothing else
// does. Internal to the harness (bench_job.cpp).
#pragma once

#include "app/bench_suite.h"
#include "image/image.h"
#include "scene/scene.h"

#include <nlohmann/json.hpp>

#include <string>

namespace brickcast::app::bench {

/// A name safe in file names: letters, digits, '-' and '.' kept, anything else '_'.
std::string slug(std::string s);

/// Converts the entry's volume into a store in @p cache (once, or again with @p refresh) and
/// returns its path. @throw IoError for a missing source; ValueError for one the bench cannot read.
std::string ensureStore(const StoreSpec& st, const std::string& cache, bool refresh, bool progress);

/// The reference image of @p scene by the paper's protocol: every pixel, fixed @p step, full level
/// of detail; read from @p cache, or rendered and kept there. @p info receives path, step and
/// cached (false when rendered now, then with seconds and samples).
/// @throw brickcast::Error from the render.
Image ensureReference(const Scene& scene, const std::string& name, double step,
                      const std::string& cache, bool refresh, bool progress, nlohmann::json& info);

}  // namespace brickcast::app::bench
