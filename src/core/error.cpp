// SPDX-License-Identifier: MIT
#include "core/error.h"

namespace brickcast::detail {

void checkFailed(const char* file, int line, const std::string& what)
{
    std::ostringstream s;
    s << "internal check failed at " << file << ":" << line << ": " << what;
    throw InvariantError(s.str());
}

}  // namespace brickcast::detail
