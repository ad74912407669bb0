// SPDX-License-Identifier: MIT
#include "cache/host_brick_cache.h"

#include "core/error.h"

#include <algorithm>

namespace brickcast {

HostBrickCache::HostBrickCache(const BrickStore& store, std::size_t budgetBytes) : mStore(store), mBudget(budgetBytes)
{
    const std::size_t e = std::size_t(store.info().edge());
    mBrickBytes = e * e * e * sizeof(float);
    if (budgetBytes < mBrickBytes)
        throw OptionError("host_budget", std::to_string(budgetBytes >> 20) + " MiB holds no brick (one decompressed " +
                         std::to_string(e) + "^3 brick takes " + std::to_string(mBrickBytes) + " bytes)");
    // Spares for the bricks a renderer uploads and lets go between two groups of loads, at most
    // an eighth of the budget (and 128 bricks) beyond it.
    mSpares->most =
        std::min<std::size_t>(128, std::max<std::size_t>(1, budgetBytes / mBrickBytes / 8));
}

std::shared_ptr<const BrickData> HostBrickCache::readBrick(const BrickRecord& rec,
                                                           BrickStore::ReadTiming& timing)
{
    std::unique_ptr<BrickData> d;
    {
        std::lock_guard<std::mutex> lock(mSpares->mutex);
        if (!mSpares->free.empty()) {
            d = std::move(mSpares->free.back());
            mSpares->free.pop_back();
        }
    }
    if (!d) {
        d = std::make_unique<BrickData>();
        d->edge = mStore.info().edge();
        d->values.resize(mBrickBytes / sizeof(float));
    }
    mStore.readInto(rec, d->values.data(), &timing);  // every value; on a throw, d is freed
    std::weak_ptr<Spares> spares = mSpares;
    return std::shared_ptr<const BrickData>(d.release(), [spares](const BrickData* done) {
        std::unique_ptr<BrickData> owned(const_cast<BrickData*>(done));
        if (auto s = spares.lock()) {
            std::lock_guard<std::mutex> lock(s->mutex);
            if (s->free.size() < s->most) s->free.push_back(std::move(owned));
        }
    });
}

std::shared_ptr<const BrickData> HostBrickCache::get(std::size_t record)
{
    const BrickRecord& rec = mStore.records()[record];
    if (rec.constant()) {
        auto data = std::make_shared<const BrickData>(mStore.read(rec));
        std::lock_guard<std::mutex> lock(mMutex);
        ++mStats.constant;
        return data;
    }
    std::unique_lock<std::mutex> lock(mMutex);
    for (;;) {
        auto it = mEntries.find(record);
        if (it == mEntries.end()) break;
        if (it->second.data) {
            ++mStats.hits;
            mLru.splice(mLru.begin(), mLru, it->second.pos);
            return it->second.data;
        }
        mLoaded.wait(lock);  // another thread is reading it
    }
    ++mStats.misses;
    mLru.push_front(record);
    mEntries[record] = Entry{nullptr, mLru.begin()};
    lock.unlock();

    std::shared_ptr<const BrickData> data;
    BrickStore::ReadTiming timing;
    try {
        data = readBrick(rec, timing);
    } catch (...) {
        lock.lock();
        mLru.erase(mEntries[record].pos);
        mEntries.erase(record);
        mLoaded.notify_all();
        throw;
    }
    lock.lock();
    mStats.readSeconds += timing.read + timing.hash;
    mStats.decompressSeconds += timing.decode;
    mStats.bytesDecompressed += data->constant ? 0 : mBrickBytes;
    mEntries[record].data = data;
    mUsed += mBrickBytes;
    // Evict least recently used bricks that are loaded (never the one just read).
    for (auto it = mLru.end(); mUsed > mBudget && it != mLru.begin();) {
        --it;
        auto e = mEntries.find(*it);
        if (*it == record || !e->second.data) continue;
        mEntries.erase(e);
        it = mLru.erase(it);
        mUsed -= mBrickBytes;
        ++mStats.evictions;
    }
    mStats.peakBytes = std::max<std::uint64_t>(mStats.peakBytes, mUsed);
    mLoaded.notify_all();
    return data;
}

HostCacheStats HostBrickCache::stats() const
{
    std::lock_guard<std::mutex> lock(mMutex);
    return mStats;
}

}  // namespace brickcast
