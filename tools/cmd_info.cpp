// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "app/store_bench.h"

#include "store/brick_store.h"
#include "store/store_layout.h"
#include "core/error.h"
#include "core/progress.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>

namespace brickcast::tools {

int runInfo(const std::vector<std::string>& args)
{
    CLI::App app{"Describe a brick store: levels, bricks, constant bricks, bytes and compression ratio.", "brickcast info"};
    std::string path;
    bool verify = false, json = false, noProgress = false, bench = false;
    std::size_t benchBricks = 2000;
    app.add_option("store", path, "the brick store (folder)")->required();
    app.add_flag("--verify", verify, "read every brick back, check its checksums and compare it with OpenVDB's own reader");
    app.add_flag("--json", json, "print a JSON summary");
    app.add_flag("--no-progress", noProgress, "never show a progress display");
    app.add_flag("--bench", bench,
                 "time single-threaded brick reads (read + decompress) against raw decompression of the same stored bytes");
    app.add_option("--bench-bricks", benchBricks,
                   "bricks the benchmark samples (evenly over the store)")
        ->capture_default_str()
        ->transform(wholeNumber(1));
    if (int rc = parseArgs(app, args); rc >= 0) return rc;

    auto t0 = std::chrono::steady_clock::now();
    auto store = BrickStore::open(path);
    double openSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const StoreInfo& s = store->info();
    std::uint64_t bytes = store->bytesOnDisk();
    std::uint64_t sourceBytes = s.dims.x * s.dims.y * s.dims.z * valueTypeSize(s.type);
    double ratio = bytes ? double(sourceBytes) / double(bytes) : 0;

    std::vector<std::uint64_t> constantPerLevel(s.levels.size(), 0);
    for (const BrickRecord& r : store->records()) constantPerLevel[r.level] += r.constant() ? 1 : 0;

    nlohmann::json verified = nullptr;
    if (verify) {
        auto tv = std::chrono::steady_clock::now();
        const auto& recs = store->records();
        std::atomic<std::size_t> done{0};
        std::atomic<std::uint64_t> decompressed{0};
        std::mutex m;
        std::vector<std::pair<std::size_t, std::string>> bad;  // (record, error), every bad brick
        Progress progress("verify", "bricks", recs.size(), !noProgress && !json);
        tbb::parallel_for(std::size_t(0), recs.size(), [&](std::size_t i) {
            try {
                BrickData b = store->readVerified(recs[i]);
                if (!b.constant) decompressed += b.values.size() * sizeof(float);
            } catch (const Error& e) {
                std::lock_guard<std::mutex> lock(m);
                bad.emplace_back(i, e.what());
            }
            std::size_t d = ++done;
            if (d % 256 == 0) {
                std::lock_guard<std::mutex> lock(m);
                progress.update(d);
            }
        });
        progress.finish();
        if (!bad.empty()) {
            // Every bad brick is counted; the first, in index order, is described, and the next
            // few are named, on one line.
            std::sort(bad.begin(), bad.end());
            std::string text = "verify failed: " + std::to_string(bad.size()) + " of " +
                               std::to_string(recs.size()) +
                               " bricks are bad; the first: " + bad[0].second;
            const std::size_t named = std::min<std::size_t>(bad.size(), 10);
            for (std::size_t k = 1; k < named; ++k)
                text += (k == 1 ? "; also " : ", ") + brickName(recs[bad[k].first]);
            if (named < bad.size()) text += " and " + std::to_string(bad.size() - named) + " more";
            throw FormatError(text);
        }
        double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - tv).count();
        verified = {{"bricks", recs.size()}, {"ok", true}, {"seconds", secs},
                    {"decompressed_mb_per_second", secs > 0 ? decompressed / 1e6 / secs : 0.0}};
    }

    nlohmann::json benchResult = nullptr;
    if (bench) {
        std::vector<BrickRecord> picked;
        for (const BrickRecord& r : store->records())
            if (!r.constant()) picked.push_back(r);
        if (picked.size() > benchBricks) {
            std::vector<BrickRecord> sub;  // evenly over the store
            for (std::size_t i = 0; i < benchBricks; ++i) sub.push_back(picked[i * picked.size() / benchBricks]);
            picked.swap(sub);
        }
        benchResult = app::benchmarkReads(*store, picked);
    }

    if (json) {
        nlohmann::json levels = nlohmann::json::array();
        for (std::size_t l = 0; l < s.levels.size(); ++l)
            levels.push_back({{"dims", {s.levels[l].dims.x, s.levels[l].dims.y, s.levels[l].dims.z}},
                              {"bricks", s.levels[l].bricks},
                              {"brick_count", s.levels[l].brickCount()},
                              {"constant_bricks", constantPerLevel[l]}});
        // The manifest's fields, with per-level constant counts, the file count instead of the list,
        // and what info measured.
        nlohmann::json j = store::manifestJson(s);
        j["store"] = path;
        j["levels"] = levels;
        j["files"] = s.files.size();
        j.erase("index");
        j.erase("format");
        j["bytes"] = bytes;
        j["source_bytes"] = sourceBytes;
        j["ratio"] = ratio;
        j["open_seconds"] = openSeconds;
        j["verify"] = verified;
        j["bench"] = benchResult;
        std::printf("%s\n", j.dump(2).c_str());
        return 0;
    }
    std::printf("%s: %s\n", path.c_str(), s.source.c_str());
    const bool noneFinite =
        double(s.nonFinite) >= double(s.dims.x) * double(s.dims.y) * double(s.dims.z);
    char range[64];
    std::snprintf(range, sizeof range, "values [%g, %g]", s.valueMin, s.valueMax);
    std::printf(
        "%zux%zux%zu %s, spacing %g %g %g, %s%s\n", s.dims.x, s.dims.y, s.dims.z,
        valueTypeName(s.type), s.spacing[0], s.spacing[1], s.spacing[2],
        noneFinite ? "no finite values" : range,
        s.nonFinite ? (", " + std::to_string(s.nonFinite) + " non-finite voxels").c_str() : "");
    std::printf("bricks %d^3 + apron %d, codec %s%s%s\n", s.brickSize, s.apron, codecName(s.codec), s.half ? ", half" : "",
                s.quantize > 0 ? (", quantised to +-" + std::to_string(s.quantize)).c_str() : "");
    for (std::size_t l = 0; l < s.levels.size(); ++l)
        std::printf("  level %zu: %zux%zux%zu voxels, %zu bricks (%llu constant)\n", l, s.levels[l].dims.x,
                    s.levels[l].dims.y, s.levels[l].dims.z, s.levels[l].brickCount(),
                    (unsigned long long)constantPerLevel[l]);
    std::printf("%llu bricks (%llu constant) in %zu files, %.2f MB on disk, ratio %.2f vs the dense source\n",
                (unsigned long long)s.bricks, (unsigned long long)s.constantBricks, s.files.size(), bytes / 1e6, ratio);
    if (!benchResult.is_null() && benchResult["bricks"].get<std::size_t>() == 0)
        std::printf("bench: no brick holds voxel data (%s constant): there is no read to time\n",
                    s.bricks == 1 ? "its one brick is"
                                  : ("all " + std::to_string(s.bricks) + " are").c_str());
    else if (!benchResult.is_null())
        std::printf("bench: %llu bricks, %.3f ms per brick read (%.3f ms on first touch of their files), %.0f MB/s "
                    "decompressed; raw %s on the same stored bytes %.0f MB/s: store reads at %.0f %% of it "
                    "(%.0f %% of plain Blosc on the dense values)\n",
                    benchResult["bricks"].get<unsigned long long>(), benchResult["ms_per_brick"].get<double>(),
                    benchResult["ms_per_brick_cold"].get<double>(), benchResult["store_mb_per_second"].get<double>(),
                    benchResult["raw_codec"].get<std::string>().c_str(), benchResult["raw_mb_per_second"].get<double>(),
                    100 * benchResult["fraction_of_raw"].get<double>(), 100 * benchResult["fraction_of_blosc_dense"].get<double>());
    if (verify) std::printf("verified: all %llu bricks read back with matching checksums and the same values through OpenVDB\n", (unsigned long long)s.bricks);
    return 0;
}

}  // namespace brickcast::tools
