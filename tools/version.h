// SPDX-License-Identifier: MIT
// What `brickcast --version` prints of the build (tools/version_info.cmake writes them).
#pragma once

namespace brickcast::tools {

const char* brickcastVersion();  ///< the project's version (CMakeLists.txt)
const char* brickcastCommit();   ///< git describe --always --dirty of the checkout built

}  // namespace brickcast::tools
