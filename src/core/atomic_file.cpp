// SPDX-License-Identifier: MIT
#include "core/atomic_file.h"

#include "core/error.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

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

void writeTextAtomically(const std::string& path, const std::string& text, const std::string& what)
{
    writeAtomically(path, [&](const std::string& tmp) {
        std::ofstream out(tmp, std::ios::binary);
        out << text;
        if (!out.flush()) throw IoError(path + ": cannot write" + (what.empty() ? "" : " " + what));
    });
}

}  // namespace brickcast
