// SPDX-License-Identifier: MIT
// What `brickcast view` opens: a scene file or a brick store, with the store's value histogram.
#include "tools/view/scene_input.h"

#include "tools/view/histogram.h"
#include "store/brick_store.h"
#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

namespace brickcast::tools {

namespace {

namespace fs = std::filesystem;

/// The finite values of a store's coarsest level, sorted (empty, with a warning, when that level
/// cannot be read: the render then reports the bricks).
std::vector<double> coarsestValues(const BrickStore& store)
{
    std::vector<double> v;
    try {
        Volume coarse = readStoreLevel(store, int(store.info().levels.size()) - 1);
        for (std::size_t i = 0; i < coarse.voxelCount(); ++i)
            if (std::isfinite(coarse.value(i))) v.push_back(coarse.value(i));
    } catch (const FormatError& e) {
        std::printf(
            "warning: %s; no histogram, and a default transfer function from the value range "
            "only\n",
            e.what());
    }
    std::sort(v.begin(), v.end());
    return v;
}

/// A scene for a store opened directly: the default camera, footprint level of detail and a
/// transfer function from the store's range and @p values (its coarsest level): transparent below
/// the median, then a ramp to opaque white at the maximum.
Scene sceneForStore(const std::string& path, const StoreInfo& info,
                    const std::vector<double>& values)
{
    const double lo = info.valueMin,
                 hi = info.valueMax > info.valueMin ? info.valueMax : info.valueMin + 1;
    double start = values.empty() ? lo + 0.5 * (hi - lo) : values[values.size() / 2];
    start = std::clamp(start, lo, lo + 0.9 * (hi - lo));
    Scene s;
    s.volume.kind = VolumeSource::Kind::Store;
    s.volume.store = path;
    // Interactive use: voxels about a pixel wide (fewer bricks, coarser levels far away).
    s.volume.lod = "footprint";
    // Absorption per world unit: opaque within a tenth of the box at the top of the range.
    s.transferFunction = TransferFunction({{start, {0, 0, 0}, 0},
                                           {start + 0.5 * (hi - start), {6, 5, 4}, 8},
                                           {hi, {30, 30, 30}, 30}});
    s.camera = defaultCamera();
    s.width = 512;
    s.height = 512;
    return s;
}

}  // namespace

void openViewInput(ViewState& v, const std::string& input)
{
    // A store's coarsest level is read once: for the default transfer function and the histogram.
    std::unique_ptr<BrickStore> store;
    std::vector<double> coarse;
    if (fs::is_directory(input)) {
        store = BrickStore::open(input);
        coarse = coarsestValues(*store);
        v.scene = sceneForStore(input, store->info(), coarse);
    } else {
        v.scene = Scene::load(input);
        v.scenePath = input;
        if (v.scene.volume.kind == VolumeSource::Kind::Store) {
            store = BrickStore::open(v.scene.volume.store);
            coarse = coarsestValues(*store);
        }
    }
    if (!store) return;
    const StoreInfo& info = store->info();
    v.valueMin = info.valueMin;
    v.valueMax = info.valueMax > info.valueMin ? info.valueMax : info.valueMin + 1;
    v.levels = int(info.levels.size());
    v.histogram = logHistogram(
        coarse.size(), [&](std::size_t i) { return coarse[i]; }, v.valueMin, v.valueMax);
    // The store closes here: the renderer opens its own.
}

}  // namespace brickcast::tools
