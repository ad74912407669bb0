// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "app/store_report.h"

#include <cstdio>

namespace brickcast::tools {

namespace {

/// The human summary: source, size and values, bricks, levels, bytes, then the benchmark and the
/// verification where they ran.
void printStoreReport(const app::StoreReport& r)
{
    const StoreInfo& s = r.info;
    std::printf("%s: %s\n", r.path.c_str(), s.source.c_str());
    const bool noneFinite =
        double(s.nonFinite) >= double(s.dims.x) * double(s.dims.y) * double(s.dims.z);
    char range[64];
    std::snprintf(range, sizeof range, "values [%g, %g]", s.valueMin, s.valueMax);
    std::printf(
        "%zux%zux%zu %s, spacing %g %g %g, %s%s\n", s.dims.x, s.dims.y, s.dims.z,
        valueTypeName(s.type), s.spacing[0], s.spacing[1], s.spacing[2],
        noneFinite ? "no finite values" : range,
        s.nonFinite ? (", " + std::to_string(s.nonFinite) + " non-finite voxels").c_str() : "");
    std::printf("bricks %d^3 + apron %d, codec %s%s%s\n", s.brickSize, s.apron, codecName(s.codec),
                s.half ? ", half" : "",
                s.quantize > 0 ? (", quantised to +-" + std::to_string(s.quantize)).c_str() : "");
    for (std::size_t l = 0; l < s.levels.size(); ++l) {
        char lod[64] = "";
        if (s.lodError && l > 0) std::snprintf(lod, sizeof lod, ", within %g of level 0", s.lodError->levelMax[l]);
        std::printf("  level %zu: %zux%zux%zu voxels, %zu bricks (%llu constant)%s\n", l,
                    s.levels[l].dims.x, s.levels[l].dims.y, s.levels[l].dims.z,
                    s.levels[l].brickCount(), (unsigned long long)r.constantPerLevel[l], lod);
    }
    std::printf(
        "%llu bricks (%llu constant) in %zu files, %.2f MB on disk, ratio %.2f vs the dense "
        "source\n",
        (unsigned long long)s.bricks, (unsigned long long)s.constantBricks, s.files.size(),
        r.bytes / 1e6, r.ratio);
    for (const nlohmann::json& g : r.gpuCodecs)
        std::printf("GPU codec %s: %.2f MB, %.2f bits a value, ratio %.2f vs f32 bricks, max error %g; "
                    "%llu coded, %llu constant, %llu keep their grid (NaN/Inf)\n",
                    g["codec"].get<std::string>().c_str(), g["pack_bytes"].get<double>() / 1e6,
                    g["bits_per_value"].get<double>(), g["ratio"].get<double>(), g["max_error"].get<double>(),
                    g["coded_bricks"].get<unsigned long long>(), g["constant_bricks"].get<unsigned long long>(),
                    g["grid_bricks"].get<unsigned long long>());
    const nlohmann::json& b = r.bench;
    if (!b.is_null() && b["bricks"].get<std::size_t>() == 0)
        std::printf("bench: no brick holds voxel data (%s constant): there is no read to time\n",
                    s.bricks == 1 ? "its one brick is"
                                  : ("all " + std::to_string(s.bricks) + " are").c_str());
    else if (!b.is_null())
        std::printf(
            "bench: %llu bricks, %.3f ms per brick read (%.3f ms on first touch of their files), "
            "%.0f MB/s "
            "decompressed; raw %s on the same stored bytes %.0f MB/s: store reads at %.0f %% of it "
            "(%.0f %% of plain Blosc on the dense values)\n",
            b["bricks"].get<unsigned long long>(), b["ms_per_brick"].get<double>(),
            b["ms_per_brick_cold"].get<double>(), b["store_mb_per_second"].get<double>(),
            b["raw_codec"].get<std::string>().c_str(), b["raw_mb_per_second"].get<double>(),
            100 * b["fraction_of_raw"].get<double>(),
            100 * b["fraction_of_blosc_dense"].get<double>());
    if (!r.verify.is_null())
        std::printf(
            "verified: all %llu bricks read back with matching checksums and the same values "
            "through OpenVDB%s\n",
            (unsigned long long)s.bricks,
            s.gpuCodecs.empty() ? ""
                                : (", and " + std::to_string(r.verify["payloads"].get<unsigned long long>()) +
                                   " GPU payloads decode with the errors their indexes record")
                                      .c_str());
}

}  // namespace

int runInfo(const std::vector<std::string>& args)
{
    CLI::App app{
        "Describe a brick store: levels, bricks, constant bricks, bytes and compression ratio.",
        "brickcast info"};
    app::StoreReportOptions o;
    bool json = false, noProgress = false;
    app.add_option("store", o.store, "the brick store (folder)")->required();
    app.add_flag(
        "--verify", o.verify,
        "read every brick back, check its checksums and compare it with OpenVDB's own reader");
    app.add_flag("--json", json, "print a JSON summary");
    app.add_flag("--no-progress", noProgress, "never show a progress display");
    app.add_flag("--bench", o.bench,
                 "time single-threaded brick reads (read + decompress) against raw decompression "
                 "of the same stored bytes");
    app.add_option("--bench-bricks", o.benchBricks,
                   "bricks the benchmark samples (evenly over the store)")
        ->capture_default_str()
        ->transform(wholeNumber(1));
    if (int rc = parseArgs(app, args); rc >= 0) return rc;
    o.progress = !noProgress && !json;
    const app::StoreReport report = app::describeStore(o);
    if (json)
        std::printf("%s\n", app::storeSummary(report).dump(2).c_str());
    else
        printStoreReport(report);
    return 0;
}

}  // namespace brickcast::tools
