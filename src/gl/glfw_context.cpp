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

/// What the display offers when a 4.5 core context is refused: the version and renderer of a
/// default context in a hidden window, or why there is none.
std::string foundContext()
{
    glfwDefaultWindowHints();
    glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
    GLFWwindow* w = glfwCreateWindow(16, 16, "probe", nullptr, nullptr);
    if (!w) return "no OpenGL context at all (" + glfwLastError() + ")";
    glfwMakeContextCurrent(w);
    using GetString = const unsigned char* (*)(unsigned);
    auto getString = reinterpret_cast<GetString>(glfwGetProcAddress("glGetString"));
    std::string found = "found OpenGL";
    if (getString) {
        const unsigned char* version = getString(0x1F02);   // GL_VERSION
        const unsigned char* renderer = getString(0x1F01);  // GL_RENDERER
        found += std::string(" ") + (version ? reinterpret_cast<const char*>(version) : "?") + " (" +
                 (renderer ? reinterpret_cast<const char*>(renderer) : "?") + ")";
    }
    glfwMakeContextCurrent(nullptr);
    glfwDestroyWindow(w);
    return found;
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
        std::string found = foundContext();
        glfwTerminate();
        throw GlError("no OpenGL 4.5 core window context (" + err + "); " + found +
                      ": the viewer needs OpenGL 4.5 compute shaders");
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
