// SPDX-License-Identifier: MIT
// Compiled ray-cast kernels by variant key, for one GL context. A driver built again for the same
// variant (a changed step, a new scene with the same effects) takes the program from here instead
// of compiling it again; the progressive session keeps one for the life of its context.
#pragma once

#include "gl/shader.h"
#include "render/shader_variant.h"

#include <cstddef>
#include <map>
#include <string>

namespace brickcast {

class KernelCache {
public:
    /// The program of @p variant, compiled on first use. Needs the cache's context current.
    /// @throw GlError naming the shader file and line of a compile error.
    const gl::Program& program(const ShaderVariant& variant);
    /// Programs compiled so far (one per distinct key).
    std::size_t compiled() const { return mPrograms.size(); }

private:
    std::map<std::string, gl::Program> mPrograms;
};

}  // namespace brickcast
