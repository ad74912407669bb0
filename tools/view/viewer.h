// SPDX-License-Identifier: MIT
// The viewer's window and frame loop: each frame gives the sampler a slice of time, then shows the
// latest reconstruction and the HUD; interactive, or played from a script.
#pragma once

#include "tools/view/display.h"
#include "tools/view/hud.h"
#include "tools/view/view_state.h"
#include "tools/view/viewer_input.h"
#include "gl/glfw_context.h"

#include <memory>
#include <string>

namespace brickcast::tools {

/// A GLFW window on a ViewState, with the renderer, the display, the input handling and the HUD
/// made in its context (and gone before it). The window's size is the image's: a resize restarts
/// the render at the new size.
class Viewer {
public:
    /// Opens the window titled @p title at @p state's image size (a KHR_debug context with
    /// @p debugGl), prints the GL renderer and the keys, and makes the renderer in it.
    /// @throw GlError when there is no display or no OpenGL 4.5 core context.
    Viewer(ViewState state, const std::string& title, bool debugGl);
    Viewer(const Viewer&) = delete;
    Viewer& operator=(const Viewer&) = delete;

    /// Interactive: frames back to back while refining, on events (or ten a second) when idle,
    /// until Q or Esc, the window closes or an interrupt.
    void run();
    /// Plays the script at @p path (playScript) instead of waiting for input.
    void play(const std::string& path);

private:
    /// The state's renderer, made in the window's context and dropped (its GL objects with it)
    /// while that context is still there.
    class RendererInContext {
    public:
        explicit RendererInContext(ViewState& state);
        ~RendererInContext() { mState.render.reset(); }
        RendererInContext(const RendererInContext&) = delete;
        RendererInContext& operator=(const RendererInContext&) = delete;

    private:
        ViewState& mState;
    };

    /// Opens the window and prints what it got and the keys.
    static std::unique_ptr<gl::WindowContext> openWindow(const ViewState& state,
                                                         const std::string& title, bool debugGl);
    /// One frame: the sampler's slice of time (what is left of the frame after the display's
    /// measured cost, at least 5 ms or the whole frame target if less), then the display and the
    /// HUD, then any screenshot asked for. Returns true when an iteration completed in it.
    bool frame();
    /// A new window size: the image follows it (a minimised window, 0 x 0, keeps the last).
    void followWindowSize();

    ViewState mState;
    std::unique_ptr<gl::WindowContext> mWindow;
    RendererInContext mRenderer;
    Display mDisplay;
    ViewerInput mInput;
    Hud mHud;
    double mFrameSeconds = 0, mDrawSeconds = 0;  ///< moving averages, for the HUD and the slices
    int mFrames = 0;
};

}  // namespace brickcast::tools
