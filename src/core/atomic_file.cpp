// SPDX-License-Identifier: MIT
#include "core/atomic_file.h"

#include "core/error.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace brickcast {

void writeAtomically(const std::string& path,
                     const std::function<void(const std::string& tmpPath)>& write)
{
    std::filesystem::path target(path);
    std::string tmp = (target.parent_path() /
                       ("." + target.filename().string() + ".tmp-" + std::to_string(getpid())))
                          .string();
    try {
        write(tmp);
    } catch (...) {
        std::remove(tmp.c_str());
        throw;
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        int err = errno;
        std::remove(tmp.c_str());
        throw IoError(path + ": cannot rename the finished output into place (" +
                      std::strerror(err) + ")");
    }
}

}  // namespace brickcast
