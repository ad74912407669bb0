// SPDX-License-Identifier: MIT
// Library errors name the option field at fault (OptionError); each subcommand names the flag
// that sets that field instead, so a user reads the flag they typed.
#pragma once

#include "core/error.h"

#include <string>

namespace brickcast::tools {

/// The flag of @p command that sets option field @p field, or "" when the command has none.
std::string flagFor(const std::string& command, const std::string& field);

/// The one-line message for @p e under @p command: "FLAG: DETAIL" where a flag sets the field,
/// else e.what() ("FIELD: DETAIL").
std::string optionMessage(const std::string& command, const OptionError& e);

}  // namespace brickcast::tools
