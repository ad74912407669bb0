// SPDX-License-Identifier: MIT
// The host brick cache: bricks as the store reads them, buffers of bricks let go read into again,
// and bricks still held never overwritten.
#include "cache/host_brick_cache.h"

#include "sources/generators.h"
#include "sources/slice_source.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"

namespace brickcast {
namespace {

class HostBrickCacheTest : public testing::ScratchDirTest {
protected:
    void SetUp() override
    {
        ScratchDirTest::SetUp();
        Volume v = generateVolume("marschner-lobb", {32, 32, 32}, ValueType::F32);
        ConvertOptions opt;
        opt.brickSize = 8;
        opt.progress = false;
        auto src = volumeSource(v);
        convertToStore(*src, path("s"), opt);
        mStore = BrickStore::open(path("s"));
        for (std::size_t i = 0; i < mStore->records().size(); ++i)
            if (!mStore->records()[i].constant()) mDense.push_back(i);
        ASSERT_GE(mDense.size(), 20u);
    }
    std::vector<float> fresh(std::size_t record) const
    {
        return mStore->read(mStore->records()[record]).values;
    }

    std::unique_ptr<BrickStore> mStore;
    std::vector<std::size_t> mDense;  ///< records of bricks with voxel data
};

TEST_F(HostBrickCacheTest, MissesReuseTheBuffersOfBricksLetGoAndReadEveryValueAgain)
{
    // A budget of 16 bricks keeps 2 spare buffers: after the first 16 misses, each miss evicts
    // the least recently used brick, and the next one reads into its buffer, over the values of
    // another brick.
    HostBrickCache cache(
        *mStore,
        16 * std::size_t(mStore->info().edge() * mStore->info().edge() * mStore->info().edge()) *
            4);
    for (std::size_t i : mDense) {
        auto d = cache.get(i);
        ASSERT_FALSE(d->constant);
        ASSERT_EQ(d->edge, mStore->info().edge());
        ASSERT_EQ(d->values, fresh(i)) << "record " << i;
    }
    const HostCacheStats st = cache.stats();
    EXPECT_EQ(st.misses, mDense.size());
    EXPECT_EQ(st.evictions, mDense.size() - 16);
    EXPECT_LE(st.peakBytes, 16 * cache.brickBytes());
}

TEST_F(HostBrickCacheTest, ABrickHeldAfterItsEvictionKeepsItsValues)
{
    // The renderer holds a group of bricks while it uploads them; the cache may evict them
    // meanwhile, and their buffers must not be read into until they are let go.
    const std::size_t brick =
        std::size_t(mStore->info().edge() * mStore->info().edge() * mStore->info().edge()) * 4;
    HostBrickCache cache(*mStore, 2 * brick);
    std::vector<std::shared_ptr<const BrickData>> held;
    for (std::size_t k = 0; k < 8; ++k) held.push_back(cache.get(mDense[k]));
    for (std::size_t k = 8; k < mDense.size(); ++k)
        cache.get(mDense[k]);  // evicts, reuses what it may
    for (std::size_t k = 0; k < 8; ++k)
        EXPECT_EQ(held[k]->values, fresh(mDense[k])) << "record " << mDense[k];
    // Let go after the cache is gone: the buffers are simply freed.
    {
        HostBrickCache gone(*mStore, 2 * brick);
        held.push_back(gone.get(mDense[0]));
    }
    EXPECT_EQ(held.back()->values, fresh(mDense[0]));
    held.clear();
}

}  // namespace
}  // namespace brickcast
