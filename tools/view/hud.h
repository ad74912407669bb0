// SPDX-License-Identifier: MIT
// The viewer's Dear ImGui HUD: its context on the window, the counters and sampler panel, the
// transfer-function editor and the help overlay.
#pragma once

#include "tools/view/view_state.h"

#include <string>

struct GLFWwindow;

namespace brickcast::tools {

/// Dear ImGui on the viewer's window, for as long as it lives. Made after the viewer's own GLFW
/// callbacks, which its GLFW backend chains to.
class Hud {
public:
    /// ImGui on @p window (no ini file); @p glRenderer is shown in the counters.
    Hud(GLFWwindow* window, std::string glRenderer);
    ~Hud();
    Hud(const Hud&) = delete;
    Hud& operator=(const Hud&) = delete;

    /// Draws one frame of the HUD over the image; its widgets edit @p state. @p frameSeconds and
    /// @p drawSeconds are the frame's and the display's moving averages.
    void draw(ViewState& state, double frameSeconds, double drawSeconds) const;

private:
    /// The counters: iteration, rays, error estimate, frame times, bricks, GL renderer.
    void counters(const ViewState& state, double frameSeconds, double drawSeconds) const;
    /// The sampler's method, m and tolerance, and the display chooser.
    static void controls(ViewState& state);

    std::string mGlRenderer;
};

}  // namespace brickcast::tools
