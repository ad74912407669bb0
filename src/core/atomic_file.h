// SPDX-License-Identifier: MIT
// Outputs are written under a temporary name beside the target and renamed over it only when
// complete, so an interrupted or failed write never leaves a partial file under the real name.
#pragma once

#include <functional>
#include <string>

namespace brickcast {

/// Calls @p write with a temporary path in the target's folder, then renames it to @p path.
/// On any exception the temporary file is removed and the exception propagates.
/// @throw IoError if the rename fails.
void writeAtomically(const std::string& path,
                     const std::function<void(const std::string& tmpPath)>& write);

/// Writes @p text to @p path atomically. @throw IoError "PATH: cannot write[ WHAT]" when it cannot
/// be written (@p what names the kind of file, e.g. "the scene file").
void writeTextAtomically(const std::string& path, const std::string& text, const std::string& what = {});

}  // namespace brickcast
