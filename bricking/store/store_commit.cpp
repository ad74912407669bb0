// SPDX-License-Identifier: MIT
// Finishing a store: its brick index and then its manifest, which marks it complete, written
// into the temporary folder (core/atomic_file.h moves the folder into place).
#include "store/convert_steps.h"
#include "store/store_layout.h"

#include "core/atomic_file.h"
#include "core/error.h"

#include <algorithm>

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

}  // namespace brickcast::convert
