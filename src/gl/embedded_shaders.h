// SPDX-License-Identifier: MIT
// The shaders the binary carries: every file of shaders/ at build time (tools/embed_shaders.cmake),
// so an installed or copied brickcast renders without its source tree.
#pragma once

#include <string>
#include <vector>

namespace brickcast::gl {

struct EmbeddedShader {
    const char* name;  ///< the file's name in shaders/
    const char* text;
};

/// Every embedded file, by name.
const std::vector<EmbeddedShader>& embeddedShaders();

}  // namespace brickcast::gl
