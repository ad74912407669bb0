// SPDX-License-Identifier: MIT
// `brickcast view SCENE|STORE`: the large-data viewer (docs/viewer.md). A GLFW window shows the
// adaptive sampler's latest reconstruction while it refines. Each frame gives the sampler a slice
// of time (AdaptiveSampler::advance) so the window keeps its frame rate however large an
// iteration is; on brick stores rays never wait for bricks (StreamingPointEvaluator): coarser
// levels stand in for the first image while the bricks stream. Any camera, transfer-function or
// sampler change restarts the loop from the initial grid. Mouse: left drag orbits, right drag pans,
// the wheel zooms; a Dear ImGui HUD shows the counters and edits the transfer function and the
// sampler. `--script FILE` plays the same actions from a file (tests, measurements).
//
// This file parses the flags and builds the viewer; the rest of the folder is the viewer:
// view_state (scene, render session, edits), viewer (window and frame loop), viewer_input (keys,
// mouse), display (image to window), hud and tf_editor (ImGui panels), script (--script),
// scene_input (scene file or store), camera_control, lod_map, histogram.
#include "tools/cli_common.h"
#include "tools/commands.h"

#include "tools/view/scene_input.h"
#include "tools/view/view_state.h"
#include "tools/view/viewer.h"
#include "tools/view/viewer_input.h"
#include "core/error.h"

#include <optional>

namespace brickcast::tools {

int runView(const std::vector<std::string>& args)
{
    CLI::App app{
        "Interactive viewer: the adaptive sampler refines while you look; any camera change "
        "restarts it.\n" +
            std::string(kKeyHelp),
        "brickcast view"};
    std::string input, script, method = "fem", lod;
    std::optional<int> width, height;
    double tol = 1e-3, frameMs = 33;
    std::size_t m = 1000, gpuBudget = 512, hostBudget = 1024;
    bool debugGl = kDebugGlDefault;
    app.add_option("input", input, "scene file (JSON) or brick store folder")->required();
    app.add_option("--width", width, "window and image width (default: the scene's)");
    app.add_option("--height", height, "window and image height (default: the scene's)");
    app.add_option("--sampler", method, "fem, levoy or uniform")->capture_default_str();
    app.add_option("--m", m, "leaves refined per iteration")
        ->capture_default_str()
        ->transform(wholeNumber(1));
    app.add_option("--tol", tol,
                   "refine until the estimated eta_rel is below this (0: pixel accuracy)")
        ->capture_default_str();
    app.add_option("--frame-ms", frameMs, "milliseconds per frame the refinement's slices aim at")
        ->check(CLI::Range(1.0, 1000.0))
        ->capture_default_str();
    app.add_option("--lod", lod,
                   "brick stores: level of detail, full or footprint (default: the scene's; "
                   "footprint for a store opened directly)")
        ->check(CLI::IsMember({"full", "footprint"}));
    app.add_option("--gpu-budget", gpuBudget, "brick stores: MiB for the GPU brick pool")
        ->capture_default_str()
        ->transform(wholeNumber(0, kMaxMiB));
    app.add_option("--host-budget", hostBudget, "brick stores: MiB for decompressed bricks in RAM")
        ->capture_default_str()
        ->transform(wholeNumber(0, kMaxMiB));
    app.add_option("--script", script,
                   "play commands from FILE instead of waiting for input, then exit");
    app.add_flag("--debug-gl", debugGl, "KHR_debug context");
    if (int rc = parseArgs(app, args); rc >= 0) return rc;

    ViewState v;
    openViewInput(v, input);
    if (!lod.empty()) {
        if (v.scene.volume.kind != VolumeSource::Kind::Store)
            throw ValueError("--lod applies to brick stores; " + input +
                             " renders an in-core volume");
        v.scene.volume.lod = lod;
    }
    if (width) v.scene.width = *width;
    if (height) v.scene.height = *height;
    v.home = v.scene.camera;
    v.sampler.estimator = parseEstimator(method);
    v.sampler.m = m;
    v.sampler.tolerance = tol;
    v.sampler.validate();
    v.frameTarget = frameMs / 1000;
    v.budgets.gpuBudgetBytes = gpuBudget << 20;
    v.budgets.hostBudgetBytes = hostBudget << 20;
    // A brick that fails mid-session is reported in the HUD and read as its minimum; the viewer
    // keeps running. Rays never wait for bricks: coarser levels stand in while they stream.
    v.budgets.tolerateMissing = true;
    v.budgets.streaming = true;
    v.verbose = !script.empty();

    Viewer viewer(std::move(v), "brickcast view — " + input, debugGl);
    if (script.empty())
        viewer.run();
    else
        viewer.play(script);
    return 0;
}

}  // namespace brickcast::tools
