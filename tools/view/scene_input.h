// SPDX-License-Identifier: MIT
// What `brickcast view` opens: a scene file, or a brick store folder that gets a scene of its own.
#pragma once

#include "tools/view/view_state.h"

#include <string>

namespace brickcast::tools {

/// Sets @p state's scene from @p input: a scene file (JSON), which is then also where the editor
/// saves, or a brick store folder, which gets the default camera, footprint level of detail and a
/// transfer function from its range and coarsest level. For a store, directly or through the
/// scene, also its value range, pyramid levels and the histogram of its coarsest level (read
/// once; a warning, and no histogram, when it cannot be read).
/// @throw IoError or FormatError when the scene or store cannot be read.
void openViewInput(ViewState& state, const std::string& input);

}  // namespace brickcast::tools
