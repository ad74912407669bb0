// SPDX-License-Identifier: MIT
// Decompressed bricks in RAM between the store and the GPU: an LRU cache with a byte budget. Safe
// for concurrent loader threads; a brick being read by one thread is not read again by another.
// A miss reads into the buffer of a brick let go before (evicted, and no longer held by the
// renderer) where there is one, rather than a fresh one: memory the allocator hands back to the
// system costs page faults when it is taken again. On the project's VM, one thread missing
// through a cache of 64 bricks took 47-60 % longer per miss than the read itself with fresh
// buffers, 11-16 % with reused ones; a render of a 512^3 CT store with --host-budget 16 spent
// 4-5 % less time loading.
#pragma once

#include "store/brick_store.h"

#include <condition_variable>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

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
    /// Buffers of bricks let go, for the next misses. Shared with the bricks' deleters, which
    /// may run after the cache is gone.
    struct Spares {
        std::mutex mutex;
        std::vector<std::unique_ptr<BrickData>> free;
        std::size_t most = 0;  ///< kept at most (beyond the budget); more are freed
    };
    std::shared_ptr<Spares> mSpares = std::make_shared<Spares>();
    /// Reads @p rec into a spare buffer (or a new one) that goes back to the spares when let go.
    std::shared_ptr<const BrickData> readBrick(const BrickRecord& rec,
                                               BrickStore::ReadTiming& timing);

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
