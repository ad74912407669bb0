// SPDX-License-Identifier: MIT
// The sample-count benchmark harness behind `brickcast bench`: a suite file's defaults and runs,
// and a tiny suite (a 16^3 store, 32x24, fem and uniform, one target) run twice into a scratch
// folder: one row per iteration with rays that never fall and finite errors, the tables, and the
// reference rendered once, cached and reused.
#include "app/bench_job.h"
#include "app/bench_suite.h"

#include "core/error.h"
#include "scene/scene.h"

#include "testing/gl_fixture.h"
#include "testing/scratch_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

class BenchJob : public testing::ScratchDirTest {
protected:
    /// A suite of the default scene on a 16^3 store at 32x24, with @p methods and @p extra keys.
    std::string writeSuite(const nlohmann::json& methods,
                           nlohmann::json extra = nlohmann::json::object())
    {
        std::ofstream(path("scene.json")) << defaultScene().toJson().dump(2);
        nlohmann::json suite = {
            {"name", "tiny"},
            {"width", 32},
            {"height", 24},
            {"reference_step", 1.0 / 256},
            {"targets", {0.05}},
            {"scenes",
             {{{"name", "ml"},
               {"scene", "scene.json"},
               {"store", {{"generate", "marschner-lobb:16:f32"}, {"brick_size", 8}}},
               {"gpu_budget_mib", 1},
               {"host_budget_mib", 1}}}},
            {"methods", methods}};
        suite.update(extra);
        std::ofstream(path("suite.json")) << suite.dump(2);
        return path("suite.json");
    }
    app::BenchOptions options(const std::string& out)
    {
        app::BenchOptions o;
        o.suite = path("suite.json");
        o.out = path(out);
        o.cache = path("cache");
        o.plots = false;
        o.progress = false;
        return o;
    }
    static nlohmann::json readJson(const std::string& file)
    {
        nlohmann::json j;
        std::ifstream(file) >> j;
        return j;
    }
};

TEST_F(BenchJob, SuiteDefaultsAndRunsFemFirst)
{
    writeSuite({{{"method", "uniform"}}, {{"method", "fem"}, {"m", {24, 48}}}},
               {{"targets", {0.01, 0.1, 0.03}}});
    nlohmann::json doc = readJson(path("suite.json"));
    doc.erase("height");
    std::ofstream(path("suite.json")) << doc.dump();
    const app::bench::Suite s = app::bench::loadSuite(path("suite.json"));
    EXPECT_EQ(s.name, "tiny");
    EXPECT_EQ(s.height, 32) << "the width when not given";
    EXPECT_EQ(s.targets, (std::vector<double>{0.1, 0.03, 0.01})) << "largest first";
    ASSERT_EQ(s.scenes.size(), 1u);
    EXPECT_EQ(s.scenes[0].sceneFile, path("scene.json")) << "relative to the suite";
    EXPECT_EQ(s.scenes[0].width, 32);
    ASSERT_TRUE(s.scenes[0].store);
    EXPECT_EQ(s.scenes[0].store->brickSize, 8);
    EXPECT_EQ(s.scenes[0].store->codec, "blosc");
    ASSERT_EQ(s.integrators.size(), 1u);
    EXPECT_EQ(s.integrators[0].label, "scene");
    const std::vector<app::bench::RunConfig> runs = app::bench::configsOf(s, s.scenes[0]);
    ASSERT_EQ(runs.size(), 3u);
    EXPECT_EQ(runs[0].label, "fem m=24");
    EXPECT_EQ(runs[1].label, "fem m=48");
    EXPECT_EQ(runs[2].label, "uniform");
    EXPECT_EQ(runs[1].m, 48u);

    // A key the suite does not know names its path and the keys it allows.
    writeSuite({{{"method", "fem"}, {"mm", {1}}}});
    try {
        app::bench::loadSuite(path("suite.json"));
        FAIL() << "an unknown key was taken";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("/methods/0/mm"), std::string::npos) << e.what();
    }
}

TEST_F(BenchJob, GpuCodecsRepeatEveryRunOfAStoreSceneAndComeInTheRows)
{
    const nlohmann::json codecs = {{{"codec", "raw"}}, {{"codec", "zfp:8"}, {"decode", "direct"}}};
    writeSuite({{{"method", "fem"}, {"m", {24}}, {"initial_cell", {8}}}, {{"method", "uniform"}, {"initial_cell", {8}}}},
               {{"gpu_codecs", codecs}});
    const app::bench::Suite s = app::bench::loadSuite(path("suite.json"));
    ASSERT_EQ(s.gpuCodecs.size(), 2u);
    ASSERT_TRUE(s.scenes[0].store);
    EXPECT_EQ(s.scenes[0].store->apron, 2) << "zfp's blocks fit bricks with an apron of 2";
    ASSERT_EQ(s.scenes[0].store->gpuCodecs.size(), 1u);
    EXPECT_EQ(s.scenes[0].store->gpuCodecs[0].name(), "zfp:8");
    std::vector<std::string> labels;
    for (const app::bench::RunConfig& c : app::bench::configsOf(s, s.scenes[0])) labels.push_back(c.label);
    EXPECT_EQ(labels, (std::vector<std::string>{"fem (raw)", "fem (zfp:8 direct)", "uniform (raw)", "uniform (zfp:8 direct)"}));

    // What cannot be run is refused with the entry's path.
    for (const nlohmann::json& bad : {nlohmann::json{{"codec", "q8"}, {"decode", "sometimes"}},
                                      nlohmann::json{{"codec", "raw"}, {"decode", "cached"}},
                                      nlohmann::json{{"codec", "zfp:99"}}}) {
        writeSuite({{{"method", "fem"}}}, {{"gpu_codecs", {bad}}});
        try {
            app::bench::loadSuite(path("suite.json"));
            ADD_FAILURE() << "taken: " << bad.dump();
        } catch (const FormatError& e) {
            EXPECT_NE(std::string(e.what()).find("/gpu_codecs/0/"), std::string::npos) << e.what();
        }
    }

    BC_REQUIRE_GL();
    writeSuite({{{"method", "fem"}, {"m", {24}}, {"initial_cell", {8}}}, {{"method", "uniform"}, {"initial_cell", {8}}}},
               {{"gpu_codecs", codecs}});
    const nlohmann::json a = app::runBenchSuite(options("a"));
    const nlohmann::json rows = readJson(path("a/rows.json"));
    std::map<std::string, std::size_t> count;
    for (const nlohmann::json& r : rows) {
        const std::string config = r["config"].get<std::string>();
        ++count[config];
        SCOPED_TRACE(config);
        if (r["gpu_codec"] == "raw") {
            EXPECT_TRUE(r["gpu_decode"].is_null());
            EXPECT_EQ(r["blocks_decoded"], 0u);
        } else {
            // The ray caster decoded what it read; the CPU decompressed nothing.
            EXPECT_EQ(r["gpu_codec"], "zfp:8");
            EXPECT_EQ(r["gpu_decode"], "direct");
            EXPECT_GT(r["blocks_decoded"].get<std::uint64_t>(), 0u);
            EXPECT_EQ(r["bricks_decompressed"], 0u);
            EXPECT_GT(r["compressed_bytes_uploaded"].get<std::uint64_t>(), 0u);
        }
    }
    EXPECT_EQ(count.size(), 4u);
    // Each method against uniform under the same codec: uniform is 1 against itself.
    for (const nlohmann::json& e : a["cost"])
        if (e["method"] == "uniform" && e["reached"].get<bool>()) {
            EXPECT_EQ(e["rays_vs_uniform"], 1.0) << e.dump();
        }
}

TEST_F(BenchJob, TinySuiteRowsTablesAndACachedReference)
{
    BC_REQUIRE_GL();
    writeSuite({{{"method", "fem"}, {"m", {24}}, {"initial_cell", {8}}},
                {{"method", "uniform"}, {"initial_cell", {8}}}});
    const nlohmann::json a = app::runBenchSuite(options("a"));
    for (const char* f :
         {"rows.csv", "rows.json", "summary.md", "summary.csv", "sweep.csv", "meta.json"})
        EXPECT_TRUE(fs::is_regular_file(path("a") / fs::path(f))) << f;
    EXPECT_FALSE(a.contains("plots")) << "plots off";
    const nlohmann::json rows = readJson(path("a/rows.json"));
    ASSERT_TRUE(rows.is_array());
    EXPECT_EQ(a["rows"], rows.size());

    // One row per iteration of each run, rays never falling, every error finite; a run goes on
    // to the target unless it reached pixel accuracy, the ray budget or the noise floor.
    std::map<std::string, std::vector<nlohmann::json>> runs;
    for (const nlohmann::json& r : rows) runs[r["config"].get<std::string>()].push_back(r);
    ASSERT_EQ(runs.size(), 2u);
    ASSERT_TRUE(runs.count("fem") && runs.count("uniform"));
    for (const auto& [config, run] : runs) {
        SCOPED_TRACE(config);
        ASSERT_FALSE(run.empty());
        for (std::size_t i = 0; i < run.size(); ++i) {
            const nlohmann::json& r = run[i];
            EXPECT_EQ(r["iteration"], i);
            if (i > 0) {
                EXPECT_GE(r["rays"].get<std::uint64_t>(), run[i - 1]["rays"].get<std::uint64_t>());
            }
            for (const char* f : {"eta_est", "eta_true", "seconds"}) {
                ASSERT_TRUE(r[f].is_number()) << f;
                EXPECT_TRUE(std::isfinite(r[f].get<double>())) << f;
            }
            EXPECT_EQ(r["width"], 32);
            EXPECT_EQ(r["height"], 24);
            EXPECT_EQ(r["codec"], "blosc");
        }
        const nlohmann::json& last = run.back();
        EXPECT_TRUE(last["eta_true"].get<double>() <= 0.05 ||
                    last["rays"].get<std::uint64_t>() >= 32 * 24 ||
                    last["eta_est"].get<double>() <= 0.01 * 0.05)
            << last.dump();
        EXPECT_GT(last["bricks_decompressed"].get<std::uint64_t>(), 0u);
    }
    // The cost table: one line per run and target; uniform against itself is 1.
    ASSERT_EQ(a["cost"].size(), 2u);
    for (const nlohmann::json& e : a["cost"])
        if (e["method"] == "uniform" && e["reached"].get<bool>()) {
            EXPECT_EQ(e["rays_vs_uniform"], 1.0);
        }

    // The reference: rendered now, then cached and reused by a second run with the same numbers.
    const nlohmann::json refA = a["meta"]["scenes"][0]["reference"];
    EXPECT_EQ(refA["cached"], false);
    const std::string refFile = refA["path"].get<std::string>();
    ASSERT_TRUE(fs::is_regular_file(refFile));
    const auto refTime = fs::last_write_time(refFile);
    const std::string storeDir = a["meta"]["scenes"][0]["volume"]["store"].get<std::string>();
    const auto storeTime = fs::last_write_time(fs::path(storeDir) / "manifest.json");
    const nlohmann::json b = app::runBenchSuite(options("b"));
    const nlohmann::json refB = b["meta"]["scenes"][0]["reference"];
    EXPECT_EQ(refB["cached"], true);
    EXPECT_EQ(refB["path"], refFile);
    EXPECT_EQ(fs::last_write_time(refFile), refTime) << "not rendered again";
    EXPECT_EQ(b["meta"]["scenes"][0]["volume"]["store"], storeDir);
    EXPECT_EQ(fs::last_write_time(fs::path(storeDir) / "manifest.json"), storeTime)
        << "not converted again";
    const nlohmann::json rowsB = readJson(path("b/rows.json"));
    ASSERT_EQ(rowsB.size(), rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_EQ(rowsB[i]["rays"], rows[i]["rays"]) << i;
        EXPECT_EQ(rowsB[i]["eta_true"], rows[i]["eta_true"]) << i;
    }
}

}  // namespace
}  // namespace brickcast
