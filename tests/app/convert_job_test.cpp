// SPDX-License-Identifier: MIT
// The conversion job behind `brickcast convert`: a generated volume and raw and NRRD files into
// stores and raw files, the report and summary of each, the warnings of what was lost, and the
// options refused where a source would ignore them.
#include "app/convert_job.h"

#include "core/error.h"
#include "store/brick_store.h"

#include "testing/scratch_dir.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

class ConvertJob : public testing::ScratchDirTest {
protected:
    app::ConvertJobOptions generated(const std::string& spec = "marschner-lobb:16:f32")
    {
        app::ConvertJobOptions o;
        o.generate = spec;
        o.output = path("out.bcs");
        o.store.brickSize = 8;
        o.store.progress = false;
        return o;
    }
    /// The message of the @p E that converting with @p o throws.
    template <class E>
    std::string messageOf(const app::ConvertJobOptions& o)
    {
        try {
            app::runConvertJob(o);
        } catch (const E& e) {
            return e.what();
        }
        return "(nothing thrown)";
    }
};

TEST_F(ConvertJob, GeneratedVolumeBecomesAStoreWithItsReportAndSummary)
{
    app::ConvertJobOptions o = generated();
    int warned = 0;
    o.onSourceWarning = [&](const SourceWarning&) { ++warned; };
    const app::ConvertJobResult r = app::runConvertJob(o);
    EXPECT_EQ(r.store, path("out.bcs"));
    const StoreInfo& s = r.report.info;
    EXPECT_EQ(s.dims.x, 16u);
    EXPECT_EQ(s.dims.y, 16u);
    EXPECT_EQ(s.dims.z, 16u);
    EXPECT_EQ(s.type, ValueType::F32);
    EXPECT_EQ(s.brickSize, 8);
    const std::vector<Dims> levels = pyramidDims({16, 16, 16}, 8);
    ASSERT_EQ(s.levels.size(), levels.size());
    std::uint64_t bricks = 0;
    for (const LevelInfo& l : s.levels) bricks += l.brickCount();
    EXPECT_EQ(s.levels[0].brickCount(), 8u) << "2 x 2 x 2 bricks of 8^3";
    EXPECT_EQ(s.bricks, bricks);
    EXPECT_EQ(r.report.sourceBytes, 16u * 16 * 16 * 4);
    ASSERT_GT(r.report.storeBytes, 0u);
    EXPECT_DOUBLE_EQ(r.ratio(), double(r.report.sourceBytes) / double(r.report.storeBytes));
    EXPECT_EQ(warned, 0);
    EXPECT_TRUE(r.sourceWarnings.empty());
    EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
    // The store is there, as reported.
    auto store = BrickStore::open(r.store);
    EXPECT_EQ(store->info().bricks, s.bricks);
    EXPECT_EQ(store->bytesOnDisk(), r.report.storeBytes);

    const nlohmann::json j = app::convertSummary(r);
    EXPECT_EQ(j["store"], path("out.bcs"));
    EXPECT_EQ(j["source"], s.source);
    EXPECT_EQ(j["dims"], nlohmann::json({16, 16, 16}));
    EXPECT_EQ(j["value_type"], "f32");
    EXPECT_EQ(j["bricks"], s.bricks);
    EXPECT_EQ(j["constant_bricks"], s.constantBricks);
    EXPECT_EQ(j["files"], s.files.size());
    EXPECT_EQ(j["ratio"].get<double>(), r.ratio());
    ASSERT_EQ(j["levels"].size(), levels.size());
    EXPECT_EQ(j["levels"][0]["bricks"], 8);
    EXPECT_EQ(j["levels"][0]["bands"], 1) << "a tiny level is cut whole";
    EXPECT_EQ(j["source_warnings"], nlohmann::json::array());
    EXPECT_EQ(j["inexact_voxels"], 0);
    EXPECT_EQ(j["source_copied"], false);
    EXPECT_GT(j["voxels_per_second"].get<double>(), 0);
}

TEST_F(ConvertJob, RawFileTakesItsLayoutAndTheGivenSpacing)
{
    // 6 x 5 x 4 big-endian u16 after a 3-byte header: value i + 10 j + 100 k.
    {
        std::ofstream f(path("v.raw"), std::ios::binary);
        f.write("hdr", 3);
        for (int k = 0; k < 4; ++k)
            for (int j = 0; j < 5; ++j)
                for (int i = 0; i < 6; ++i) {
                    const int v = i + 10 * j + 100 * k;
                    const char be[2] = {char(v >> 8), char(v & 0xff)};
                    f.write(be, 2);
                }
    }
    app::ConvertJobOptions o;
    o.source = path("v.raw");
    o.output = path("out.bcs");
    o.dims = {6, 5, 4};
    o.type = "u16";
    o.endian = "big";
    o.offset = 3;
    o.spacing = {0.5, 1, 2};
    o.store.brickSize = 4;
    o.store.progress = false;
    const app::ConvertJobResult r = app::runConvertJob(o);
    const StoreInfo& s = r.report.info;
    EXPECT_EQ(s.type, ValueType::U16);
    EXPECT_EQ(s.dims.x, 6u);
    EXPECT_EQ(s.dims.z, 4u);
    EXPECT_EQ(s.spacing, (std::array<double, 3>{0.5, 1, 2}));
    EXPECT_EQ(s.valueMin, 0);
    EXPECT_EQ(s.valueMax, 5 + 40 + 300);
    const Volume level0 = readStoreLevel(*BrickStore::open(r.store), 0);
    EXPECT_EQ(level0.value(5, 4, 3), 345);
    EXPECT_EQ(level0.value(1, 2, 0), 21);
}

TEST_F(ConvertJob, SaysWhatTheSourceCouldNotGiveAndWhatWasRounded)
{
    // A NRRD of int32 values beyond 2^24 (rounded to floats, by 1 at most) whose first axis has
    // no direction (made perpendicular, with spacing 1: a warning before the conversion).
    {
        const std::int32_t values[4] = {5, 16777217, 16777219, 2147483647};
        std::ofstream h(path("i32.nrrd"), std::ios::binary);
        h << "NRRD0004\ntype: int32\ndimension: 3\nsizes: 4 1 1\nspace: right-anterior-superior\n"
             "space directions: (0,0,0) (0,1,0) (0,0,1)\nencoding: raw\nendian: little\n\n";
        h.write(reinterpret_cast<const char*>(values), sizeof values);
    }
    app::ConvertJobOptions o;
    o.source = path("i32.nrrd");
    o.output = path("out.bcs");
    o.store.brickSize = 4;
    o.store.progress = false;
    std::vector<std::string> early;
    o.onSourceWarning = [&](const SourceWarning& w) {
        EXPECT_FALSE(fs::exists(o.output)) << "warned before the conversion";
        early.push_back(w.text);
    };
    const app::ConvertJobResult r = app::runConvertJob(o);
    ASSERT_EQ(early.size(), 1u);
    EXPECT_NE(early[0].find("the space direction of axis 0 is (0,0,0)"), std::string::npos)
        << early[0];
    EXPECT_EQ(r.sourceWarnings, early);
    EXPECT_EQ(app::convertSummary(r)["source_warnings"], nlohmann::json(early));
    ASSERT_EQ(r.warnings.size(), 1u);
    EXPECT_EQ(r.warnings[0], "3 voxels of " + r.report.info.source +
                                 " are not exactly representable as f32 (32-bit integers beyond "
                                 "2^24, or doubles) and rounded; the largest error is 1");
    EXPECT_EQ(app::convertSummary(r)["inexact_voxels"], 3);
    EXPECT_EQ(app::convertSummary(r)["max_conversion_error"], 1.0);
}

/// Options named as `brickcast convert` names them: its flags.
app::ConvertJobOptions withFlagNames(app::ConvertJobOptions o)
{
    o.optionName = [](const std::string& field) { return "--" + field; };
    return o;
}

TEST_F(ConvertJob, MessagesNameOptionsByTheirFieldsUnlessTheCallerNamesThem)
{
    app::ConvertJobOptions o = generated();
    o.dims = {4, 4, 4};
    o.planes.frame = 1;
    EXPECT_EQ(messageOf<ValueError>(o),
              "dims: applies to raw files only, not to generate (its text gives size and type)");
    o.optionName = [](const std::string& field) { return "<" + field + ">"; };
    EXPECT_EQ(messageOf<ValueError>(o),
              "<dims>: applies to raw files only, not to <generate> (its text gives size and "
              "type)");
}

TEST_F(ConvertJob, RefusesOptionsTheSourceWouldIgnoreNamingThem)
{
    app::ConvertJobOptions o = withFlagNames(generated());
    o.dims = {4, 4, 4};
    EXPECT_EQ(messageOf<ValueError>(o),
              "--dims: applies to raw files only, not to --generate (its text gives size and "
              "type)");
    o.type = "u16";
    o.endian = "big";
    EXPECT_EQ(messageOf<ValueError>(o),
              "--dims, --type, --endian: apply to raw files only, not to --generate (its text "
              "gives size and type)");
    o = withFlagNames(generated());
    o.grid = "density";
    EXPECT_EQ(messageOf<ValueError>(o), "--grid: applies to .vdb sources only");
    o = withFlagNames(generated());
    o.planes.frame = 1;
    EXPECT_EQ(messageOf<ValueError>(o), "--frame: applies to TIFF, NIfTI and NRRD files only");

    std::ofstream(path("v.raw"), std::ios::binary) << std::string(64, '\0');
    o = withFlagNames(generated());
    o.generate.clear();
    o.source = path("v.raw");
    o.planes.series = 0;
    o.planes.channel = 1;
    EXPECT_EQ(messageOf<ValueError>(o),
              "--series, --channel: apply to TIFF, NIfTI and NRRD files "
              "only; " +
                  path("v.raw") + " is a raw file");
    o.planes = {};
    EXPECT_NE(messageOf<ValueError>(o).find("a raw source needs --dims X Y Z"), std::string::npos);
    o.dims = {4, 4, 4};
    o.spacing = {1, 0, 1};
    EXPECT_EQ(messageOf<ValueError>(o), "--spacing: expected 3 positive numbers");
    EXPECT_FALSE(fs::exists(o.output)) << "no store is left behind";
}

TEST_F(ConvertJob, RefusesBadBoundsSourcesAndBudgets)
{
    app::ConvertJobOptions o = withFlagNames(generated());
    o.source = path("v.raw");
    EXPECT_EQ(messageOf<ValueError>(o), "give exactly one of a source file or --generate");
    o = withFlagNames(generated());
    o.quantize = 0;
    EXPECT_NE(messageOf<ValueError>(o).find("--quantize: expected an absolute error bound > 0"),
              std::string::npos);
    o = withFlagNames(generated());
    o.memoryMiB = -1;
    EXPECT_NE(messageOf<ValueError>(o).find("--memory: expected a positive number of MiB"),
              std::string::npos);
    o = withFlagNames(generated());
    o.generate.clear();
    o.source = path("absent.nrrd");
    EXPECT_EQ(messageOf<IoError>(o), path("absent.nrrd") + ": no such file or folder");
    EXPECT_FALSE(fs::exists(o.output));
    // A bound and a budget that are good reach the store.
    o = generated();
    o.quantize = 0.01;
    o.memoryMiB = 1;
    const app::ConvertJobResult r = app::runConvertJob(o);
    EXPECT_EQ(r.report.info.quantize, 0.01);
}

TEST_F(ConvertJob, RawOutputHoldsTheVoxelsOfLevelZero)
{
    app::ConvertJobOptions o = generated("ct-solid:12x10x8:u16");
    app::runConvertJob(o);
    o.output = path("out.raw");
    o.store.brickSize = ConvertOptions().brickSize;
    o.spacing = {1, 1, 2};
    const app::ConvertJobResult r = app::runConvertJob(o);
    ASSERT_TRUE(r.raw);
    EXPECT_EQ(r.store, path("out.raw"));
    EXPECT_EQ(r.raw->bytes, 12u * 10 * 8 * 2);
    RawSpec spec;
    spec.path = path("out.raw");
    spec.dims = {12, 10, 8};
    spec.type = RawType::U16;
    const Volume raw = readRaw(spec);
    const Volume level0 = readStoreLevel(*BrickStore::open(path("out.bcs")), 0);
    for (std::size_t i = 0; i < raw.voxelCount(); ++i)
        ASSERT_EQ(raw.value(i), level0.value(i)) << "voxel " << i;
    // The summary gives the scene volume that reads the file.
    const nlohmann::json j = app::convertSummary(r);
    EXPECT_EQ(j["raw"], path("out.raw"));
    EXPECT_EQ(j["value_type"], "u16");
    EXPECT_EQ(j["volume"], nlohmann::json({{"raw", path("out.raw")},
                                           {"dims", {12, 10, 8}},
                                           {"type", "u16"},
                                           {"spacing", {1.0, 1.0, 2.0}}}));
}

TEST_F(ConvertJob, RawOutputRefusesTheStoreOptions)
{
    app::ConvertJobOptions o = withFlagNames(generated());
    o.output = path("out.raw");
    o.store.codec = Codec::Zip;
    o.store.half = true;
    o.memoryMiB = 8;
    EXPECT_EQ(messageOf<ValueError>(o),
              "--brick_size, --codec, --half, --memory: apply to brick "
              "stores only; " +
                  path("out.raw") + " is a raw file");
    EXPECT_FALSE(fs::exists(o.output));
}

}  // namespace
}  // namespace brickcast
