// SPDX-License-Identifier: MIT
// The one way project code includes OpenGL: the glad loader generated at build time (OpenGL 4.5
// core + KHR_debug). It must precede any other GL, EGL, OSMesa or GLFW header.
#pragma once

#include <glad/gl.h>

#include <string>

namespace brickcast::gl {

/// Throws GlError naming @p where and the pending glGetError codes, if any.
void checkErrors(const char* where);

}  // namespace brickcast::gl
