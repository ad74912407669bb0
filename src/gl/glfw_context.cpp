// SPDX-License-Identifier: MIT
#include "gl/gl.h"

#include "gl/glfw_context.h"

#include "core/error.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <cstdlib>

namespace brickcast::gl {

namespace {
std::string glfwLastError()
{
    const char* desc = nullptr;
    glfwGetError(&desc);
    return desc ? desc : "unknown GLFW error";
}

void* glfwLoader(const char* name)
{
    return reinterpret_cast<void*>(glfwGetProcAddress(name));
}
}  // namespace

WindowContext::WindowContext(int width, int height, const std::string& title, bool debug)
{
    const char* display = std::getenv("DISPLAY");
    if (!display || !*display)
        throw GlError("no display (DISPLAY is not set): use 'brickcast render' for headless work");
    if (!glfwInit())
        throw GlError("cannot open the display '" + std::string(display) + "': " + glfwLastError());
    glfwWindowHint(GLFW_CLIENT_API, GLFW_OPENGL_API);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    glfwWindowHint(GLFW_OPENGL_DEBUG_CONTEXT, debug ? GLFW_TRUE : GLFW_FALSE);
    mWindow = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
    if (!mWindow) {
        std::string err = glfwLastError();
        glfwTerminate();
        throw GlError("no OpenGL 4.5 core window context: " + err);
    }
    makeCurrent();
    if (debug) installDebugOutput();
}

WindowContext::~WindowContext()
{
    glfwDestroyWindow(mWindow);
    glfwTerminate();
}

void WindowContext::makeCurrent()
{
    glfwMakeContextCurrent(mWindow);
    loadFunctions(glfwLoader);
}

}  // namespace brickcast::gl
