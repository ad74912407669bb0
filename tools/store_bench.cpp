// SPDX-License-Identifier: MIT
#include "tools/store_bench.h"

#include <blosc.h>

#include <algorithm>
#include <chrono>

namespace brickcast::tools {

nlohmann::json benchmarkReads(const BrickStore& store, const std::vector<BrickRecord>& picked)
{
    using Clock = std::chrono::steady_clock;
    if (picked.empty()) return {{"bricks", 0}};
    // Cold pass: the first read from each file opens it and reads its header. Warm pass: the same
    // bricks again with the files open, as a renderer's loader threads read them.
    std::vector<std::vector<float>> values;
    auto t0 = Clock::now();
    for (const BrickRecord& r : picked) values.push_back(store.read(r).values);
    double coldSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
    // Into one reused buffer, as raw Blosc below decompresses into one.
    std::vector<float> into(values.front().size());
    t0 = Clock::now();
    for (const BrickRecord& r : picked) store.readInto(r, into.data());
    double readSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
    // Once more with the stages timed (the clock reads cost a little, so the totals above stay apart).
    BrickStore::ReadTiming stages;
    for (const BrickRecord& r : picked) store.readInto(r, into.data(), &stages);
    const std::size_t leaf = 512 * sizeof(float);
    std::vector<std::vector<std::vector<char>>> packed(values.size());
    std::uint64_t bytes = 0;
    for (std::size_t b = 0; b < values.size(); ++b) {
        const char* src = reinterpret_cast<const char*>(values[b].data());
        std::size_t n = values[b].size() * sizeof(float);
        bytes += n;
        for (std::size_t off = 0; off < n; off += leaf) {
            std::size_t len = std::min(leaf, n - off);
            std::vector<char> out(len + BLOSC_MAX_OVERHEAD);
            int c = blosc_compress_ctx(9, BLOSC_SHUFFLE, sizeof(float), len, src + off, out.data(), out.size(), "lz4", 0, 1);
            out.resize(std::size_t(std::max(c, 0)));
            packed[b].push_back(std::move(out));
        }
    }
    std::vector<char> scratch(leaf);
    t0 = Clock::now();
    for (const auto& brick : packed)
        for (const auto& chunk : brick) blosc_decompress_ctx(chunk.data(), scratch.data(), scratch.size(), 1);
    double bloscSeconds = std::chrono::duration<double>(Clock::now() - t0).count();
    double storeRate = bytes / 1e6 / readSeconds, bloscRate = bytes / 1e6 / bloscSeconds;
    return {{"bricks", picked.size()},
            {"ms_per_brick", 1e3 * readSeconds / double(picked.size())},
            {"ms_per_brick_cold", 1e3 * coldSeconds / double(picked.size())},
            {"store_mb_per_second", storeRate},
            {"blosc_mb_per_second", bloscRate},
            {"fraction_of_blosc", storeRate / bloscRate},
            {"ms_per_brick_stages",
             {{"read", 1e3 * stages.read / double(picked.size())},
              {"hash", 1e3 * stages.hash / double(picked.size())},
              {"decode", 1e3 * stages.decode / double(picked.size())}}},
            {"ms_per_brick_blosc", 1e3 * bloscSeconds / double(picked.size())}};
}

}  // namespace brickcast::tools
