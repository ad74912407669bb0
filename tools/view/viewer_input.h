// SPDX-License-Identifier: MIT
// The viewer's keys and mouse: GLFW callbacks for keys, the wheel and resizes, and mouse drags
// polled each frame, applied to the ViewState.
#pragma once

#include "tools/view/view_state.h"

struct GLFWwindow;

namespace brickcast::tools {

/// The key bindings, as `brickcast view --help`, the start-up banner and the help overlay show
/// them.
inline constexpr const char* kKeyHelp =
    "keys: left drag orbit, right drag pan, wheel zoom, R reset camera, F fit the volume,\n"
    "      D next display (image, error density, quadtree, level of detail),\n"
    "      S screenshot (view_NNNN.exr/.png/.json), H help overlay, Q or Esc quit\n";

/// Input on the viewer's window: keys and the wheel through GLFW callbacks (installed before Dear
/// ImGui's GLFW backend, which chains to them; ignored while ImGui wants them), drags by drag().
class ViewerInput {
public:
    /// Installs the callbacks on @p window (whose user pointer it takes) for @p state.
    ViewerInput(GLFWwindow* window, ViewState& state);
    ViewerInput(const ViewerInput&) = delete;
    ViewerInput& operator=(const ViewerInput&) = delete;

    /// Polls the mouse: a left drag orbits, a right drag pans (not over the HUD).
    void drag();
    /// The window's size (screen coordinates), as the last resize reported it.
    int width() const { return mWidth; }
    int height() const { return mHeight; }

private:
    static ViewerInput& of(GLFWwindow* window);
    static void onResize(GLFWwindow* window, int width, int height);
    static void onScroll(GLFWwindow* window, double dx, double dy);
    static void onKey(GLFWwindow* window, int key, int scancode, int action, int mods);

    GLFWwindow* mWindow;
    ViewState& mState;
    double mX = 0, mY = 0;               ///< the cursor at the last drag()
    bool mLeft = false, mRight = false;  ///< the buttons at the last drag()
    int mWidth = 0, mHeight = 0;
};

}  // namespace brickcast::tools
