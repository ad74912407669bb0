// SPDX-License-Identifier: MIT
// The viewer's transfer-function editor: a HUD panel over the value histogram.
#pragma once

#include "tools/view/view_state.h"

namespace brickcast::tools {

/// The "transfer function" panel (inside an ImGui frame): the values' histogram (in core made
/// from the renderer's volume the first time), a value, emission and absorption per control
/// point with buttons that add one after it or remove it, and buttons that save the scene to
/// @p state.scenePath or load its transfer function from there. An edit that would break the
/// points' order keeps the last valid function.
void drawTfEditor(ViewState& state);

}  // namespace brickcast::tools
