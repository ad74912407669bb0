// SPDX-License-Identifier: MIT
// The read benchmark of `info --bench` and `render --bench-loader` on a tiny store of each codec:
// every figure is there, finite and measured, for exactly the bricks it was given.
#include "app/store_bench.h"

#include "sources/slice_source.h"
#include "store/brick_store.h"

#include "testing/scratch_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace brickcast {
namespace {

class StoreBench : public testing::ScratchDirTest {};

TEST_F(StoreBench, TimesExactlyThePickedBricksForEveryCodec)
{
    for (const std::string codec : {"blosc", "zip", "none"}) {
        SCOPED_TRACE(codec);
        auto src = openGeneratorSource("marschner-lobb:16:f32");
        ConvertOptions opt;
        opt.brickSize = 8;
        opt.codec = parseCodec(codec);
        opt.progress = false;
        convertToStore(*src, path(codec), opt);
        auto store = BrickStore::open(path(codec));
        std::vector<BrickRecord> picked;
        for (const BrickRecord& r : store->records())
            if (!r.constant() && picked.size() < 3) picked.push_back(r);
        ASSERT_EQ(picked.size(), 3u);

        const nlohmann::json b = app::benchmarkReads(*store, picked);
        EXPECT_EQ(b["bricks"], 3);
        EXPECT_EQ(b["raw_codec"], codec);
        for (const char* key :
             {"ms_per_brick", "ms_per_brick_cold", "store_mb_per_second", "leaf_buffers_per_brick",
              "ms_per_brick_raw", "raw_mb_per_second", "fraction_of_raw", "ms_per_brick_floor",
              "ms_per_brick_floor_decompress", "ms_per_brick_floor_write", "floor_fraction_of_raw",
              "fraction_of_floor", "ms_per_brick_blosc_dense", "blosc_dense_mb_per_second",
              "fraction_of_blosc_dense"}) {
            ASSERT_TRUE(b.contains(key)) << key;
            const double v = b[key].get<double>();
            EXPECT_TRUE(std::isfinite(v) && v > 0) << key << " = " << v;
        }
        for (const char* stage : {"read", "hash", "decode"}) {
            const double v = b["ms_per_brick_stages"][stage].get<double>();
            EXPECT_TRUE(std::isfinite(v) && v >= 0) << stage << " = " << v;
        }
        EXPECT_EQ(b.size(), 18u) << b.dump();
    }
}

TEST_F(StoreBench, NoBricksNothingToTime)
{
    auto src = openGeneratorSource("marschner-lobb:8:f32");
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.progress = false;
    convertToStore(*src, path("s"), opt);
    EXPECT_EQ(app::benchmarkReads(*BrickStore::open(path("s")), {}),
              nlohmann::json({{"bricks", 0}}));
}

}  // namespace
}  // namespace brickcast
