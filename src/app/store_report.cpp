// SPDX-License-Identifier: MIT
#include "app/store_report.h"
#include "core/parallel.h"

#include "app/store_bench.h"
#include "store/store_layout.h"
#include "core/error.h"
#include "core/progress.h"
#include "core/stopwatch.h"


#include <algorithm>
#include <cmath>
#include <atomic>
#include <mutex>
#include <utility>

namespace brickcast::app {

namespace {

/// One line for every bad brick: how many, the first in index order, and the next few by name.
std::string verifyFailure(const BrickStore& store,
                          std::vector<std::pair<std::size_t, std::string>> bad)
{
    const auto& recs = store.records();
    std::sort(bad.begin(), bad.end());
    std::string text = "verify failed: " + std::to_string(bad.size()) + " of " +
                       std::to_string(recs.size()) + " bricks are bad; the first: " + bad[0].second;
    const std::size_t named = std::min<std::size_t>(bad.size(), 10);
    for (std::size_t k = 1; k < named; ++k)
        text += (k == 1 ? "; also " : ", ") + brickName(recs[bad[k].first]);
    if (named < bad.size()) text += " and " + std::to_string(bad.size() - named) + " more";
    return text;
}

}  // namespace

nlohmann::json verifyStore(const BrickStore& store, bool progressShown)
{
    const auto tv = Clock::now();
    const auto& recs = store.records();
    std::atomic<std::size_t> done{0};
    std::atomic<std::uint64_t> decompressed{0}, payloads{0};
    const std::size_t n = std::size_t(store.info().edge()) * store.info().edge() * store.info().edge();
    std::mutex m;
    std::vector<std::pair<std::size_t, std::string>> bad;  // (record, error), every bad brick
    Progress progress("verify", "bricks", recs.size(), progressShown);
    parallelFor(0, recs.size(), [&](std::size_t i) {
        try {
            BrickData b = store.readVerified(recs[i]);
            if (!b.constant) decompressed += b.values.size() * sizeof(float);
            std::vector<float> decoded(n);
            for (const PayloadSetInfo& set : store.info().gpuCodecs) {
                const PayloadRecord& p = store.payloads(set.codec).records[i];
                if (p.kind != PayloadKind::Coded) continue;
                store.readDecoded(set.codec, i, decoded.data());
                double worst = 0;
                for (std::size_t k = 0; k < n; ++k) worst = std::max(worst, std::abs(double(decoded[k]) - b.values[k]));
                if (worst != p.maxError)
                    throw FormatError("brick " + brickName(recs[i]) + "'s " + set.codec.name() + " payload decodes with error " +
                                      std::to_string(worst) + ", its index records " + std::to_string(p.maxError));
                ++payloads;
            }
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
    if (!bad.empty()) throw FormatError(verifyFailure(store, std::move(bad)));
    const double secs = secondsSince(tv);
    return {{"bricks", recs.size()},
            {"ok", true},
            {"seconds", secs},
            {"decompressed_mb_per_second", secs > 0 ? decompressed / 1e6 / secs : 0.0},
            {"payloads", payloads.load()}};
}

nlohmann::json payloadSummary(const PayloadSetInfo& set, int edge, const BrickStore* store)
{
    nlohmann::json j = {{"codec", set.codec.name()},
                        {"pack_bytes", set.packBytes},
                        {"coded_bricks", set.coded},
                        {"constant_bricks", set.constant},
                        {"grid_bricks", set.grid},
                        {"max_error", set.maxError}};
    const double values = double(set.coded) * edge * edge * edge;
    j["ratio"] = set.packBytes ? values * 4 / double(set.packBytes) : 0.0;
    j["bits_per_value"] = values > 0 ? double(set.packBytes) * 8 / values : 0.0;
    if (store) {
        const StoreInfo& s = store->info();
        const auto& recs = store->payloads(set.codec).records;
        nlohmann::json levels = nlohmann::json::array();
        for (const LevelInfo& l : s.levels) {
            double worst = 0;
            for (std::size_t i = 0; i < l.brickCount(); ++i) worst = std::max(worst, recs[l.firstRecord + i].maxError);
            levels.push_back(worst);
        }
        j["max_error_per_level"] = levels;
    }
    return j;
}

std::vector<BrickRecord> benchBricks(const BrickStore& store, std::size_t count)
{
    std::vector<BrickRecord> picked;
    for (const BrickRecord& r : store.records())
        if (!r.constant()) picked.push_back(r);
    if (picked.size() > count) {
        std::vector<BrickRecord> sub;  // evenly over the store
        for (std::size_t i = 0; i < count; ++i) sub.push_back(picked[i * picked.size() / count]);
        picked.swap(sub);
    }
    return picked;
}

StoreReport describeStore(const StoreReportOptions& options)
{
    StoreReport r;
    r.path = options.store;
    const auto t0 = Clock::now();
    auto store = BrickStore::open(options.store);
    r.openSeconds = secondsSince(t0);
    r.info = store->info();
    const StoreInfo& s = r.info;
    r.bytes = store->bytesOnDisk();
    r.sourceBytes = s.dims.x * s.dims.y * s.dims.z * valueTypeSize(s.type);
    r.ratio = r.bytes ? double(r.sourceBytes) / double(r.bytes) : 0;
    r.constantPerLevel.assign(s.levels.size(), 0);
    for (const BrickRecord& b : store->records())
        r.constantPerLevel[b.level] += b.constant() ? 1 : 0;
    for (const PayloadSetInfo& set : s.gpuCodecs) r.gpuCodecs.push_back(payloadSummary(set, s.edge(), store.get()));
    if (options.verify) r.verify = verifyStore(*store, options.progress);
    if (options.bench) r.bench = benchmarkReads(*store, benchBricks(*store, options.benchBricks));
    return r;
}

nlohmann::json storeSummary(const StoreReport& r)
{
    const StoreInfo& s = r.info;
    nlohmann::json levels = nlohmann::json::array();
    for (std::size_t l = 0; l < s.levels.size(); ++l)
        levels.push_back({{"dims", {s.levels[l].dims.x, s.levels[l].dims.y, s.levels[l].dims.z}},
                          {"bricks", s.levels[l].bricks},
                          {"brick_count", s.levels[l].brickCount()},
                          {"constant_bricks", r.constantPerLevel[l]},
                          // The largest bound of its bricks' difference from level 0 (null: not recorded).
                          {"lod_error", s.lodError ? nlohmann::json(s.lodError->levelMax[l]) : nlohmann::json()}});
    nlohmann::json j = store::manifestJson(s);
    j["store"] = r.path;
    j["levels"] = levels;
    j["files"] = s.files.size();
    j.erase("index");
    j.erase("format");
    j["bytes"] = r.bytes;
    j["source_bytes"] = r.sourceBytes;
    j["ratio"] = r.ratio;
    j["open_seconds"] = r.openSeconds;
    j["gpu_codecs"] = r.gpuCodecs;
    j["verify"] = r.verify;
    j["bench"] = r.bench;
    return j;
}

}  // namespace brickcast::app
