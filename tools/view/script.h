// SPDX-License-Identifier: MIT
// `brickcast view --script FILE`: the viewer driven by a file of commands (tests, measurements).
#pragma once

#include "tools/view/view_state.h"

#include <functional>
#include <string>

namespace brickcast::gl {
class WindowContext;
}

namespace brickcast::tools {

/// Plays the script at @p path: one command per line (# comments), see docs/viewer.md. Camera,
/// transfer-function and sampler commands edit @p state; `steps`, `frames`, `refine` and others
/// run @p frame, the same frame as in interactive use (the sampler's slice, then the display),
/// which returns true when an iteration completed in it. Stops at `quit` or when @p window closes.
/// @throw IoError when the script cannot be opened; FormatError naming the file and line of a
/// bad command.
void playScript(ViewState& state, const std::string& path, gl::WindowContext& window,
                const std::function<bool()>& frame);

}  // namespace brickcast::tools
