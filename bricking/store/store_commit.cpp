// SPDX-License-Identifier: MIT
// Finishing a store: its brick index and then its manifest, which marks it complete, written
// into the temporary folder, and the folder renamed into place in one step where it can be.
#include "store/convert_steps.h"
#include "store/store_layout.h"

#include "core/atomic_file.h"
#include "core/error.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>

namespace brickcast::convert {

namespace fs = std::filesystem;

namespace {

void writeWholeFile(const std::string& path, const std::string& bytes)
{
    writeBytes(path, bytes, path + ": cannot write");
    syncToDisk(path);
}

}  // namespace

bool isBrickStore(const fs::path& p)
{
    std::error_code ec;
    return fs::is_directory(p, ec) && fs::is_regular_file(p / store::kManifest, ec) &&
           fs::is_regular_file(p / store::kIndex, ec);
}

void writeIndexAndManifest(const std::string& tmp, std::vector<BrickRecord>& records,
                           StoreInfo& info)
{
    std::sort(records.begin(), records.end(), [&](const BrickRecord& a, const BrickRecord& b) {
        auto key = [&](const BrickRecord& r) {
            const LevelInfo& l = info.levels[r.level];
            return l.firstRecord + r.coord[0] +
                   std::size_t(l.bricks[0]) * (r.coord[1] + std::size_t(l.bricks[1]) * r.coord[2]);
        };
        return key(a) < key(b);
    });
    info.bricks = records.size();
    for (const BrickRecord& r : records) info.constantBricks += r.constant() ? 1 : 0;
    std::vector<std::uint8_t> index = store::encodeIndex(records);
    writeWholeFile(tmp + "/" + store::kIndex, std::string(index.begin(), index.end()));
    // Last: the manifest marks the store complete.
    writeManifest(tmp, info);
}

void writeManifest(const std::string& tmp, const StoreInfo& info)
{
    writeWholeFile(tmp + "/" + store::kManifest, store::manifestJson(info).dump(2) + "\n");
    syncToDisk(tmp);
}

std::string moveIntoPlace(const std::string& tmp, const std::string& path, bool replace)
{
    std::error_code ec;
    if (!replace) {
        if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) == 0)
            return {};
        if (errno == EEXIST)
            throw ValueError(path + ": appeared while the store was written; it was left as it is");
        if (errno != EINVAL && errno != ENOSYS)
            throw IoError(path + ": cannot rename the finished store into place (" +
                          std::strerror(errno) + ")");
        fs::rename(tmp, path, ec);
        if (ec)
            throw IoError(path + ": cannot rename the finished store into place (" + ec.message() +
                          ")");
        return {};
    }
    // The old store, once the new one is in place: what of it cannot be removed is reported.
    auto removeOld = [&](const std::string& old) -> std::string {
        fs::remove_all(old, ec);
        if (!ec) return {};
        return path + ": the replaced store could not be removed entirely (" + ec.message() +
               "); what is left of it is at " + old;
    };
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_EXCHANGE) == 0)
        return removeOld(tmp);
    if (errno == ENOENT) return moveIntoPlace(tmp, path, false);  // the old store went meanwhile
    if (errno != EINVAL && errno != ENOSYS)
        throw IoError(path + ": cannot exchange the finished store with the old one (" +
                      std::strerror(errno) + ")");
    const std::string old = tmp + ".old";
    fs::rename(path, old, ec);
    if (ec) throw IoError(path + ": cannot move the existing store aside (" + ec.message() + ")");
    fs::rename(tmp, path, ec);
    if (ec) {
        std::error_code back;
        fs::rename(old, path, back);
        throw IoError(
            path + ": cannot rename the finished store into place (" + ec.message() + "); " +
            (back ? "the old store is at " + old : std::string("the old store was kept")));
    }
    return removeOld(old);
}

}  // namespace brickcast::convert
