// SPDX-License-Identifier: MIT
// The store description behind `brickcast info`: sizes, per-level constant bricks, the summary's
// fields, verification (and its failure on a corrupt brick) and the bricks the benchmark samples.
#include "app/store_report.h"

#include "core/error.h"
#include "sources/slice_source.h"
#include "store/brick_store.h"

#include "testing/scratch_dir.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

class DescribeStore : public testing::ScratchDirTest {
protected:
    /// A 16^3 f32 store of 8^3 bricks whose half x >= 8 is 0: four of level 0's eight bricks
    /// are constant.
    std::string makeStore()
    {
        Volume v({16, 16, 16}, ValueType::F32);
        for (std::size_t k = 0; k < 16; ++k)
            for (std::size_t j = 0; j < 16; ++j)
                for (std::size_t i = 0; i < 6; ++i) v.set(i, j, k, double(1 + i + j + k));
        ConvertOptions opt;
        opt.brickSize = 8;
        opt.progress = false;
        auto src = volumeSource(v);
        convertToStore(*src, path("s.bcs"), opt);
        return path("s.bcs");
    }
};

std::uint64_t folderBytes(const std::string& dir)
{
    std::uint64_t n = 0;
    for (const auto& e : fs::directory_iterator(dir)) n += fs::file_size(e.path());
    return n;
}

TEST_F(DescribeStore, DescribesSizesLevelsAndConstantBricks)
{
    app::StoreReportOptions o;
    o.store = makeStore();
    o.progress = false;
    const app::StoreReport r = app::describeStore(o);
    EXPECT_EQ(r.path, o.store);
    EXPECT_EQ(r.info.dims.x, 16u);
    EXPECT_EQ(r.bytes, folderBytes(o.store));
    EXPECT_EQ(r.sourceBytes, 16u * 16 * 16 * 4);
    EXPECT_DOUBLE_EQ(r.ratio, double(r.sourceBytes) / double(r.bytes));
    EXPECT_GE(r.openSeconds, 0);
    ASSERT_EQ(r.constantPerLevel.size(), r.info.levels.size());
    EXPECT_EQ(r.constantPerLevel[0], 4u) << "the bricks of x >= 8";
    EXPECT_EQ(
        std::accumulate(r.constantPerLevel.begin(), r.constantPerLevel.end(), std::uint64_t(0)),
        r.info.constantBricks);
    EXPECT_TRUE(r.verify.is_null());
    EXPECT_TRUE(r.bench.is_null());

    const nlohmann::json j = app::storeSummary(r);
    EXPECT_EQ(j["store"], o.store);
    EXPECT_EQ(j["files"], r.info.files.size()) << "the count, not the list";
    EXPECT_FALSE(j.contains("index"));
    EXPECT_FALSE(j.contains("format"));
    EXPECT_EQ(j["bytes"], r.bytes);
    EXPECT_EQ(j["source_bytes"], r.sourceBytes);
    EXPECT_EQ(j["ratio"].get<double>(), r.ratio);
    ASSERT_EQ(j["levels"].size(), r.info.levels.size());
    EXPECT_EQ(j["levels"][0]["brick_count"], 8);
    EXPECT_EQ(j["levels"][0]["bricks"], nlohmann::json({2, 2, 2}));
    EXPECT_EQ(j["levels"][0]["constant_bricks"], 4);
    EXPECT_TRUE(j["verify"].is_null());
    EXPECT_TRUE(j["bench"].is_null());
    EXPECT_EQ(j["brick_size"], 8);
}

TEST_F(DescribeStore, VerifiesEveryBrickAndBenchmarksThoseItPicks)
{
    app::StoreReportOptions o;
    o.store = makeStore();
    o.progress = false;
    o.verify = true;
    o.bench = true;
    o.benchBricks = 2;
    const app::StoreReport r = app::describeStore(o);
    ASSERT_TRUE(r.verify.is_object());
    EXPECT_EQ(r.verify["ok"], true);
    EXPECT_EQ(r.verify["bricks"], r.info.bricks);
    EXPECT_GE(r.verify["seconds"].get<double>(), 0);
    EXPECT_TRUE(r.verify.contains("decompressed_mb_per_second"));
    ASSERT_TRUE(r.bench.is_object());
    EXPECT_EQ(r.bench["bricks"], 2);
    EXPECT_EQ(app::storeSummary(r)["verify"], r.verify);
    EXPECT_EQ(app::storeSummary(r)["bench"], r.bench);

    // The benchmark's bricks: non-constant ones, evenly over the store, at most as many as asked.
    auto store = BrickStore::open(o.store);
    const std::size_t varying = r.info.bricks - r.info.constantBricks;
    EXPECT_EQ(app::benchBricks(*store, 1000).size(), varying);
    const std::vector<BrickRecord> two = app::benchBricks(*store, 2);
    ASSERT_EQ(two.size(), 2u);
    for (const BrickRecord& b : two) EXPECT_FALSE(b.constant());
    EXPECT_EQ(brickName(two[0]), brickName(app::benchBricks(*store, 1000)[0]));
    EXPECT_EQ(brickName(two[1]), brickName(app::benchBricks(*store, 1000)[varying / 2]));
}

TEST_F(DescribeStore, VerifyCountsTheBadBricksAndNamesTheFirst)
{
    app::StoreReportOptions o;
    o.store = makeStore();
    o.progress = false;
    o.verify = true;
    const std::string vdb =
        (fs::path(o.store) / BrickStore::open(o.store)->info().files[0]).string();
    {
        std::fstream f(vdb, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(std::streamoff(fs::file_size(vdb) / 2));
        const std::string junk(64, '\x5a');
        f.write(junk.data(), 64);
    }
    try {
        app::describeStore(o);
        FAIL() << "a corrupt brick verified";
    } catch (const FormatError& e) {
        const std::string m = e.what();
        EXPECT_EQ(m.rfind("verify failed: ", 0), 0u) << m;
        EXPECT_NE(m.find(" bricks are bad; the first: "), std::string::npos) << m;
        EXPECT_NE(m.find("bricks-0000.vdb"), std::string::npos) << m;
    }
    o.verify = false;
    EXPECT_NO_THROW(app::describeStore(o)) << "describing reads no brick";
}

}  // namespace
}  // namespace brickcast
