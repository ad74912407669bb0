// SPDX-License-Identifier: MIT
// The viewer's keys and mouse.
#include "gl/gl.h"

#include "tools/view/viewer_input.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <imgui.h>

#include <cmath>
#include <cstdio>

namespace brickcast::tools {

ViewerInput::ViewerInput(GLFWwindow* window, ViewState& state)
    : mWindow(window), mState(state), mWidth(state.scene.width), mHeight(state.scene.height)
{
    glfwSetWindowUserPointer(window, this);
    glfwSetWindowSizeCallback(window, onResize);
    glfwSetScrollCallback(window, onScroll);
    glfwSetKeyCallback(window, onKey);
}

void ViewerInput::drag()
{
    double x, y;
    glfwGetCursorPos(mWindow, &x, &y);
    const bool left = glfwGetMouseButton(mWindow, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
    const bool right = glfwGetMouseButton(mWindow, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
    const bool ui = ImGui::GetIO().WantCaptureMouse;
    if (left && mLeft && !ui) mState.orbit(-(x - mX) * 0.4, (y - mY) * 0.4);
    if (right && mRight && !ui)
        mState.pan((x - mX) / mState.scene.height, (y - mY) / mState.scene.height);
    mX = x, mY = y, mLeft = left, mRight = right;
}

ViewerInput& ViewerInput::of(GLFWwindow* window)
{
    return *static_cast<ViewerInput*>(glfwGetWindowUserPointer(window));
}

void ViewerInput::onResize(GLFWwindow* window, int width, int height)
{
    ViewerInput& in = of(window);
    in.mWidth = width, in.mHeight = height;
}

void ViewerInput::onScroll(GLFWwindow* window, double, double dy)
{
    if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureMouse) return;
    of(window).mState.zoom(std::pow(0.9, dy));
}

void ViewerInput::onKey(GLFWwindow* window, int key, int, int action, int)
{
    if (action != GLFW_PRESS || (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureKeyboard))
        return;
    ViewState& v = of(window).mState;
    if (key == GLFW_KEY_Q || key == GLFW_KEY_ESCAPE)
        v.quit = true;
    else if (key == GLFW_KEY_R)
        v.reset();
    else if (key == GLFW_KEY_F)
        v.fit();
    else if (key == GLFW_KEY_D)
        v.display = (v.display + 1) % kDisplayCount;
    else if (key == GLFW_KEY_H)
        v.showHelp = !v.showHelp;
    else if (key == GLFW_KEY_S) {
        char name[32];
        std::snprintf(name, sizeof name, "view_%04d", v.screenshots++);
        v.screenshotPending = name;
    }
}

}  // namespace brickcast::tools
