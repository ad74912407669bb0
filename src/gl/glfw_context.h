// SPDX-License-Identifier: MIT
// A GLFW window with an OpenGL 4.5 core context, for the interactive viewer. Needs a display (X11);
// headless work uses createHeadlessContext instead.
#pragma once

#include "gl/context.h"

struct GLFWwindow;

namespace brickcast::gl {

class WindowContext final : public Context {
public:
    /// @throw GlError "no display (DISPLAY is not set): use brickcast render for headless work"
    /// when there is none, or naming what GLFW reported.
    WindowContext(int width, int height, const std::string& title, bool debug);
    ~WindowContext() override;

    void makeCurrent() override;
    const char* api() const override { return "glfw"; }
    GLFWwindow* window() const { return mWindow; }

private:
    GLFWwindow* mWindow = nullptr;
};

}  // namespace brickcast::gl
