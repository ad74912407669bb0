// SPDX-License-Identifier: MIT
// The viewer's state: the scene, the progressive render that refines it, and the edits (camera,
// transfer function, sampler) after which the next frame restarts it from the initial grid.
#pragma once

#include "app/progressive_render.h"
#include "core/stopwatch.h"
#include "scene/scene.h"

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace brickcast::tools {

/// The displays, in the order the D key cycles through them (ViewState::display indexes this);
/// the script's `display` command takes these names.
inline constexpr const char* kDisplayNames[] = {"image", "error", "quadtree", "lod"};
constexpr int kDisplayImage = 0;     ///< the reconstruction
constexpr int kDisplayError = 1;     ///< the error density, log scale
constexpr int kDisplayQuadtree = 2;  ///< the sampler's quadtree over the image
constexpr int kDisplayLod = 3;       ///< the level of detail the rays read (lodMap)
constexpr int kDisplayCount = 4;

/// What the viewer shows and how it refines. The HUD, the keys and scripts edit it; a change to
/// the camera, transfer function or sampler sets `dirty`, and the next work() restarts.
struct ViewState {
    Scene scene;
    Camera home;  ///< the camera R returns to
    SamplerOptions sampler;
    app::OutOfCoreOptions budgets;
    std::unique_ptr<app::ProgressiveRender> render;  ///< made in the window's context (Viewer)
    bool dirty = true;    ///< changed since the last restart: restart before the next iteration
    int screenshots = 0;  ///< shots the S key took (view_NNNN)
    std::string screenshotPending;  ///< prefix of the shot the next frame takes after it drew
    bool quit = false;
    bool verbose = false;  ///< print restarts, iterations, frames and lod maps (scripts, tests)
    bool showHelp = false;
    int display = kDisplayImage;                ///< index into kDisplayNames
    double frameTarget = 0.033;                 ///< seconds per frame the sampler's slices aim at
    std::size_t failedReported = 0;             ///< failed bricks already reported
    std::string scenePath = "view_scene.json";  ///< where the editor saves and loads the scene
    /// Log counts of the values (a store's coarsest level); empty until known.
    std::vector<float> histogram;
    double valueMin = 0, valueMax = 1;
    int levels = 1;  ///< pyramid levels (1 in core)

    /// Replaces the transfer function (restarts).
    void setTransferFunction(const TransferFunction& tf);
    /// Inserts a control point halfway between point @p i and the next (or the range's end),
    /// with their mean colour and absorption. @throw ValueError when there is no room.
    void addTfPoint(std::size_t i);
    /// Removes control point @p i. @throw ValueError when it would leave fewer than two.
    void removeTfPoint(std::size_t i);
    /// Replaces the sampler's options (restarts).
    void setSampler(const SamplerOptions& o);
    /// Shows or hides mesh @p index of the scene (restarts). @throw ValueError for no such mesh.
    void setMeshVisible(std::size_t index, bool visible);

    /// Begins the render again from the initial grid; verbose, says what it abandoned.
    void restart();
    /// The sampler's slice of a frame, until @p deadline (restarting first after a change);
    /// reports newly failed bricks. Returns true when an iteration completed.
    bool work(Clock::time_point deadline);

    /// Left drag: turns the camera @p yawDeg about its up axis and @p pitchDeg towards it.
    void orbit(double yawDeg, double pitchDeg);
    /// Right drag: shifts the view by @p fx, @p fy of the image's height.
    void pan(double fx, double fy);
    /// The wheel: the camera's distance (or orthographic height) times @p factor.
    void zoom(double factor);
    /// R: the camera the viewer started with.
    void reset();
    /// F: frames the whole volume box from the camera's direction.
    void fit();

    /// The image on screen as EXR and PNG plus the scene file that reproduces it with
    /// `brickcast render FILE --sampler ... --tol ...` (the same image once the refinement has
    /// stopped). Called by the frame loop after it drew (the S key and scripts ask for it through
    /// screenshotPending), so the shot is what the window shows, after any change.
    void screenshot(const std::string& prefix);
};

}  // namespace brickcast::tools
