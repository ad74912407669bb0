// SPDX-License-Identifier: MIT
#include "app/bench_job.h"
#include "tools/cli_common.h"
#include "tools/commands.h"

#include "core/error.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace brickcast::tools {

int runBench(const std::vector<std::string>& args)
{
    CLI::App app{"Run a benchmark suite (docs/bench.md): every method of the suite on every scene, one row per sampler "
                 "iteration with rays, samples, bricks, bytes, seconds and estimated and true error against a cached "
                 "reference; writes rows.csv/json, summary.md/csv (what accuracy costs), sweep.csv and plots.",
                 "brickcast bench"};
    app::BenchOptions o;
    bool json = false, noPlots = false, noProgress = false;
    app.add_option("suite", o.suite, "suite file (JSON), e.g. bench/suites/default.json")->required();
    app.add_option("-o,--out", o.out, "folder for the results (default: bench/results/<suite name> beside the suite)");
    app.add_option("--cache", o.cache, "folder for converted stores and reference images (default: ~/.cache/brickcast)");
    app.add_flag("--refresh", o.refresh, "rebuild the cached stores and reference images");
    app.add_flag("--no-plots", noPlots, "write the tables only (the plots need python3-matplotlib)");
    app.add_flag("--json", json, "print the summary as JSON");
    app.add_flag("--no-progress", noProgress, "no progress lines on stderr");
    if (int rc = parseArgs(app, args); rc >= 0) return rc;
    if (!std::filesystem::is_regular_file(o.suite)) throw IoError(o.suite + ": no such suite file");
    if (o.out.empty())
        o.out = (std::filesystem::path(o.suite).parent_path().parent_path() / "results" /
                 std::filesystem::path(o.suite).stem())
                    .string();
    if (o.cache.empty()) {
        const char* home = std::getenv("HOME");
        o.cache = (std::filesystem::path(home && *home ? home : "/tmp") / ".cache" / "brickcast").string();
    }
    o.plots = !noPlots;
    o.progress = !noProgress;
    nlohmann::json s = app::runBenchSuite(o);
    if (json) {
        std::printf("%s\n", s.dump(2).c_str());
    } else {
        std::printf("%zu rows in %.1f s; wrote %s/summary.md, rows.csv, rows.json, summary.csv, sweep.csv%s\n",
                    s["rows"].get<std::size_t>(), s["meta"]["seconds"].get<double>(), o.out.c_str(),
                    s.value("plots", false) ? " and plots" : "");
    }
    return 0;
}

}  // namespace brickcast::tools
