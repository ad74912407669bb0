// SPDX-License-Identifier: MIT
// Decompressed bricks in RAM between the store and the GPU: an LRU cache with a byte budget. Safe
// for concurrent loader threads; a brick being read by one thread is not read again by another.
#pragma once

#include "bricking/brick_store.h"

#include <condition_variable>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>

namespace brickcast {

struct HostCacheStats {
    std::uint64_t hits = 0, misses = 0, evictions = 0;
    std::uint64_t constant = 0;      ///< constant bricks: made from the index, never cached
    std::uint64_t bytesDecompressed = 0;
    std::uint64_t peakBytes = 0;     ///< most bytes of bricks the cache held at once
    double readSeconds = 0;        ///< summed over loader threads: reading the bricks' bytes and checking their hash
    double decompressSeconds = 0;  ///< summed over loader threads: decoding them into dense bricks
};

class HostBrickCache {
public:
    /// @param budgetBytes at least one brick's worth. @throw ValueError otherwise.
    HostBrickCache(const BrickStore& store, std::size_t budgetBytes);

    /// The brick of index record @p record, read on a miss (constant bricks are made from their
    /// index record and take no room). @throw FormatError naming the brick.
    std::shared_ptr<const BrickData> get(std::size_t record);
    HostCacheStats stats() const;
    std::size_t brickBytes() const { return mBrickBytes; }

private:
    const BrickStore& mStore;
    std::size_t mBudget, mBrickBytes, mUsed = 0;
    mutable std::mutex mMutex;
    std::condition_variable mLoaded;
    std::list<std::size_t> mLru;  ///< most recent first
    struct Entry {
        std::shared_ptr<const BrickData> data;  ///< null while a thread reads it
        std::list<std::size_t>::iterator pos;
    };
    std::unordered_map<std::size_t, Entry> mEntries;
    HostCacheStats mStats;
};

}  // namespace brickcast
