// SPDX-License-Identifier: MIT
#include "app/bench_tables.h"

#include "core/atomic_file.h"
#include "gl/shader.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace brickcast::app::bench {

namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kColumns = {"suite",
                                           "scene",
                                           "config",
                                           "method",
                                           "m",
                                           "initial_cell",
                                           "integrator",
                                           "codec",
                                           "gpu_codec",
                                           "gpu_decode",
                                           "gpu_budget_mib",
                                           "host_budget_mib",
                                           "width",
                                           "height",
                                           "iteration",
                                           "rays",
                                           "samples",
                                           "bricks_loaded",
                                           "bricks_decompressed",
                                           "bytes_decompressed",
                                           "bricks_decoded_gpu",
                                           "blocks_decoded",
                                           "compressed_bytes_uploaded",
                                           "seconds_raycast",
                                           "seconds_estimate",
                                           "seconds_mark",
                                           "seconds",
                                           "seconds_compile",
                                           "eta_est",
                                           "eta_screen",
                                           "eta_ray",
                                           "eta_data",
                                           "stop_reason",
                                           "eta_true",
                                           "effectivity"};

std::string csvCell(const nlohmann::json& v)
{
    if (v.is_string()) {
        std::string s = v.get<std::string>();
        if (s.find_first_of(",\"") == std::string::npos) return s;
        std::string q = "\"";
        for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
        return q + "\"";
    }
    if (v.is_null()) return "";
    return v.dump();
}

std::string toCsv(const std::vector<nlohmann::json>& rows, const std::vector<std::string>& columns)
{
    std::string out;
    for (std::size_t c = 0; c < columns.size(); ++c) out += (c ? "," : "") + columns[c];
    out += "\n";
    for (const auto& r : rows) {
        for (std::size_t c = 0; c < columns.size(); ++c)
            out +=
                (c ? "," : "") + (r.contains(columns[c]) ? csvCell(r[columns[c]]) : std::string());
        out += "\n";
    }
    return out;
}

/// The cost table as Markdown: one line per run and target, dashes where it was never reached.
void costSection(std::ostringstream& md, const Suite& suite, const nlohmann::json& meta,
                 const nlohmann::json& table, double seconds)
{
    md << "# What accuracy costs: " << suite.name << "\n\n"
       << "Machine: " << meta["machine"].get<std::string>()
       << ". Date: " << meta["date"].get<std::string>() << ". Suite: `" << suite.file << "`, "
       << fmt(seconds, "%.0f") << " s.\n\n"
       << "Each method runs until its true η_rel (against the reference: every pixel, fixed step "
       << fmt(suite.referenceStep)
       << ", full level of detail) reaches each target; — where it never did"
       << " (within " << fmt(suite.maxRaysPerPixel)
       << " ray(s) per pixel, or below the integrator's own error).\n\n"
       << "Bricks decompressed: by the CPU; blocks decoded: zfp 4³ blocks decoded by the ray caster "
          "(GPU codec decoded direct).\n\n"
       << "| scene | method | target η_rel | rays | samples | bricks decompressed | blocks decoded | seconds | rays "
          "/ uniform | seconds / uniform |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& e : table) {
        md << "| " << e["scene"].get<std::string>() << " | " << e["config"].get<std::string>()
           << " | " << fmt(e["target"].get<double>()) << " | ";
        if (!e["reached"].get<bool>()) {
            md << "— | — | — | — | — | — | — |\n";
            continue;
        }
        md << e["rays"].get<std::uint64_t>() << " | " << e["samples"].get<std::uint64_t>() << " | "
           << e["bricks_decompressed"].get<std::uint64_t>() << " | "
           << e.value("blocks_decoded", std::uint64_t(0)) << " | "
           << fmt(e["seconds"].get<double>(), "%.2f") << " | "
           << (e.contains("rays_vs_uniform") ? fmt(e["rays_vs_uniform"].get<double>(), "%.2f")
                                             : "—")
           << " | "
           << (e.contains("seconds_vs_uniform") ? fmt(e["seconds_vs_uniform"].get<double>(), "%.2f")
                                                : "—")
           << " |\n";
    }
}

void sweepSection(std::ostringstream& md, const std::vector<nlohmann::json>& sweepRows)
{
    if (sweepRows.empty()) return;
    md << "\n## Step doubling: integration tolerance against error and samples (every pixel)\n\n"
       << "| scene | tolerance | samples | samples per ray | true η_rel | seconds "
          "|\n|---|---|---|---|---|---|\n";
    for (const auto& r : sweepRows)
        md << "| " << r["scene"].get<std::string>() << " | " << fmt(r["tolerance"].get<double>())
           << " | " << r["samples"].get<std::uint64_t>() << " | "
           << fmt(r["samples"].get<double>() / std::max(1.0, r["rays"].get<double>()), "%.1f")
           << " | " << fmt(r["eta_true"].get<double>()) << " | "
           << fmt(r["seconds"].get<double>(), "%.2f") << " |\n";
}

/// Effectivity: estimated over true error, over every iteration of each run.
void effectivitySection(std::ostringstream& md, const std::vector<nlohmann::json>& rows)
{
    md << "\n## Effectivity index (estimated / true η_rel)\n\n| scene | method | min | median | "
          "max |\n|---|---|---|---|---|\n";
    std::map<std::string, std::vector<double>> eff;
    std::vector<std::string> effOrder;
    for (const auto& r : rows) {
        if (r["effectivity"].is_null()) continue;
        std::string k = r["scene"].get<std::string>() + " | " + r["config"].get<std::string>();
        if (!eff.count(k)) effOrder.push_back(k);
        eff[k].push_back(r["effectivity"].get<double>());
    }
    for (const std::string& k : effOrder) {
        auto v = eff[k];
        std::sort(v.begin(), v.end());
        md << "| " << k << " | " << fmt(v.front()) << " | " << fmt(v[v.size() / 2]) << " | "
           << fmt(v.back()) << " |\n";
    }
}

/// The rows @p keep accepts, grouped by run (scene and config) in the order runs first appear.
template <class Keep>
std::vector<std::vector<const nlohmann::json*>> runsOf(const std::vector<nlohmann::json>& rows, Keep keep)
{
    std::map<std::string, std::size_t> index;
    std::vector<std::vector<const nlohmann::json*>> runs;
    for (const auto& r : rows) {
        if (!keep(r)) continue;
        const std::string k = r["scene"].get<std::string>() + "\n" + r["config"].get<std::string>();
        auto [it, inserted] = index.emplace(k, runs.size());
        if (inserted) runs.emplace_back();
        runs[it->second].push_back(&r);
    }
    return runs;
}

/// The calibration of the error estimate (docs/error.md) as Markdown: per target, the share of
/// runs whose true error is within twice the target where they stop on it, then the effectivity
/// of eta_total, then every stop.
void calibrationSection(std::ostringstream& md, const nlohmann::json& cal, const std::vector<nlohmann::json>& rows)
{
    if (cal.empty()) return;
    md << "\n## Calibration: stopping on the estimate (η_total = screen + integrator + data)\n\n"
       << "A run stops at target τ at its first iteration with η_total ≤ τ (tolerance), or where the "
          "integrator's and the data's estimated error alone exceed τ while the screen error is within "
          "it (error-floor: the run says so). Met: true η_rel ≤ 2τ at a tolerance stop. fem and uniform "
          "(both the FEM estimator); Levoy's variance is not an error estimate.\n\n"
       << "| target τ | tolerance stops | met (true ≤ 2τ) | share met | error-floor stops | never stopped |\n"
       << "|---|---|---|---|---|---|\n";
    std::map<double, std::array<int, 4>> by;  // tolerance, met, floor, none
    for (const auto& e : cal) {
        auto& c = by[e["target"].get<double>()];
        const std::string o = e["outcome"].get<std::string>();
        if (o == "met" || o == "missed") ++c[0];
        if (o == "met") ++c[1];
        if (o == "error-floor") ++c[2];
        if (o == "not-stopped") ++c[3];
    }
    for (auto it = by.rbegin(); it != by.rend(); ++it) {
        const auto& c = it->second;
        md << "| " << fmt(it->first) << " | " << c[0] << " | " << c[1] << " | "
           << (c[0] ? fmt(100.0 * c[1] / c[0], "%.0f %%") : std::string("—")) << " | " << c[2] << " | " << c[3]
           << " |\n";
    }
    // Effectivity of eta_total past the initial grid.
    std::size_t n = 0, inside = 0;
    for (const auto& r : rows) {
        if (r["method"] == "levoy" || r["effectivity"].is_null() || r["iteration"].get<int>() < 1) continue;
        ++n;
        const double e = r["effectivity"].get<double>();
        inside += (e >= 0.5 && e <= 2.0) ? 1 : 0;
    }
    if (n)
        md << "\nEffectivity of η_total in [0.5, 2] in " << inside << " of " << n << " iterations past the initial grid ("
           << fmt(100.0 * double(inside) / double(n), "%.0f %%") << ").\n";
    md << "\n| scene | run | integrator | GPU codec | τ | stop | iteration | η_total | screen | integrator | data | true η_rel "
          "|\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& e : cal) {
        md << "| " << e["scene"].get<std::string>() << " | " << e["config"].get<std::string>() << " | "
           << e["integrator"].get<std::string>() << " | " << e["gpu_codec"].get<std::string>() << " | "
           << fmt(e["target"].get<double>()) << " | " << e["outcome"].get<std::string>() << " | ";
        if (e["outcome"] == "not-stopped") {
            md << "— | — | — | — | — | — |\n";
            continue;
        }
        md << e["iteration"].get<int>() << " | " << fmt(e["eta_est"].get<double>()) << " | "
           << fmt(e["eta_screen"].get<double>()) << " | " << fmt(e["eta_ray"].get<double>()) << " | "
           << fmt(e["eta_data"].get<double>()) << " | " << fmt(e["eta_true"].get<double>()) << " |\n";
    }
}

}  // namespace

nlohmann::json calibrationTable(const std::vector<nlohmann::json>& rows, const std::vector<double>& targets)
{
    nlohmann::json table = nlohmann::json::array();
    const auto calibrated = [](const nlohmann::json& r) { return r["method"] != "levoy" && r.contains("eta_screen"); };
    for (const auto& run : runsOf(rows, calibrated)) {
        for (double t : targets) {
            nlohmann::json e = {{"scene", (*run[0])["scene"]},
                                {"config", (*run[0])["config"]},
                                {"integrator", (*run[0])["integrator"]},
                                {"gpu_codec", (*run[0]).value("gpu_codec", "raw")},
                                {"target", t},
                                {"outcome", "not-stopped"}};
            for (const nlohmann::json* r : run) {
                const double est = (*r)["eta_est"].get<double>(), screen = (*r)["eta_screen"].get<double>();
                const double floor = (*r)["eta_ray"].get<double>() + (*r)["eta_data"].get<double>();
                std::string outcome;
                if (est <= t) outcome = (*r)["eta_true"].get<double>() <= 2 * t ? "met" : "missed";
                else if (floor >= t && screen <= t) outcome = "error-floor";
                if (outcome.empty()) continue;
                e["outcome"] = outcome;
                for (const char* f : {"iteration", "rays", "eta_est", "eta_screen", "eta_ray", "eta_data", "eta_true"})
                    e[f] = (*r)[f];
                break;
            }
            table.push_back(e);
        }
    }
    return table;
}

std::string fmt(double v, const char* f)
{
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

nlohmann::json costTable(const std::vector<nlohmann::json>& rows,
                         const std::vector<double>& targets)
{
    nlohmann::json table = nlohmann::json::array();
    for (const auto& run : runsOf(rows, [](const nlohmann::json&) { return true; })) {
        for (double t : targets) {
            nlohmann::json e = {{"scene", (*run[0])["scene"]},
                                {"config", (*run[0])["config"]},
                                {"method", (*run[0])["method"]},
                                {"integrator", (*run[0])["integrator"]},
                                {"gpu_codec", (*run[0]).value("gpu_codec", "raw")},
                                {"gpu_decode", (*run[0]).value("gpu_decode", nlohmann::json())},
                                {"target", t},
                                {"reached", false}};
            for (const nlohmann::json* r : run)
                if ((*r)["eta_true"].get<double>() <= t) {
                    for (const char* f : {"rays", "samples", "bricks_decompressed", "seconds",
                                          "eta_true", "iteration"})
                        e[f] = (*r)[f];
                    if (r->contains("blocks_decoded")) e["blocks_decoded"] = (*r)["blocks_decoded"];
                    e["reached"] = true;
                    break;
                }
            table.push_back(e);
        }
    }
    // Ratios to uniform (same scene, integrator, GPU codec and decoding, and target).
    for (auto& e : table) {
        if (!e["reached"].get<bool>()) continue;
        for (const auto& u : table)
            if (u["method"] == "uniform" && u["scene"] == e["scene"] &&
                u["integrator"] == e["integrator"] && u["gpu_codec"] == e["gpu_codec"] &&
                u["gpu_decode"] == e["gpu_decode"] && u["target"] == e["target"] &&
                u["reached"].get<bool>()) {
                e["rays_vs_uniform"] =
                    e["rays"].get<double>() / std::max(1.0, u["rays"].get<double>());
                e["seconds_vs_uniform"] =
                    e["seconds"].get<double>() / std::max(1e-9, u["seconds"].get<double>());
                break;
            }
    }
    return table;
}

std::string machineLine(const std::string& glRenderer)
{
    std::string cpu = "unknown CPU";
    int cores = 0;
    std::ifstream in("/proc/cpuinfo");
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("processor", 0) == 0) ++cores;
        if (cores == 1 && line.rfind("model name", 0) == 0) cpu = line.substr(line.find(':') + 2);
    }
    return cpu + ", " + std::to_string(cores) + " cores, " + glRenderer;
}

std::string today()
{
    std::time_t t = std::time(nullptr);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%d %H:%M UTC", std::gmtime(&t));
    return b;
}

void writeTables(const std::string& out, const SuiteRows& rows, const nlohmann::json& table,
                 const nlohmann::json& meta)
{
    writeTextAtomically((fs::path(out) / "rows.json").string(),
                        nlohmann::json(rows.rows).dump(1) + "\n");
    writeTextAtomically((fs::path(out) / "rows.csv").string(), toCsv(rows.rows, kColumns));
    writeTextAtomically((fs::path(out) / "sweep.csv").string(),
                        toCsv(rows.sweepRows, {"suite", "scene", "tolerance", "rays", "samples",
                                               "seconds", "eta_true"}));
    writeTextAtomically((fs::path(out) / "summary.csv").string(),
                        toCsv(std::vector<nlohmann::json>(table.begin(), table.end()),
                              {"scene", "config", "method", "integrator", "target", "reached",
                               "iteration", "rays", "samples", "bricks_decompressed", "seconds",
                               "eta_true", "rays_vs_uniform", "seconds_vs_uniform"}));
    writeTextAtomically((fs::path(out) / "meta.json").string(), meta.dump(2) + "\n");
    const nlohmann::json cal = calibrationTable(rows.rows, meta["targets"].get<std::vector<double>>());
    writeTextAtomically((fs::path(out) / "calibration.csv").string(),
                        toCsv(std::vector<nlohmann::json>(cal.begin(), cal.end()),
                              {"scene", "config", "integrator", "gpu_codec", "target", "outcome", "iteration", "rays",
                               "eta_est", "eta_screen", "eta_ray", "eta_data", "eta_true"}));
}

std::string summaryMarkdown(const Suite& suite, const SuiteRows& rows, const nlohmann::json& table,
                            const nlohmann::json& meta, double seconds)
{
    std::ostringstream md;
    costSection(md, suite, meta, table, seconds);
    sweepSection(md, rows.sweepRows);
    effectivitySection(md, rows.rows);
    calibrationSection(md, calibrationTable(rows.rows, suite.targets), rows.rows);
    return md.str();
}

bool writePlots(const std::string& out)
{
    const std::string script = std::string(BRICKCAST_TOOLS_DIR) + "/bench_plots.py";
    const std::string cmd = "/usr/bin/python3 '" + script + "' '" + out + "'";
    const int rc = std::system(cmd.c_str());
    if (rc != 0)
        std::fprintf(stderr,
                     "bench: the plots failed (%s exited with %d); the tables are written\n",
                     script.c_str(), rc);
    return rc == 0;
}

}  // namespace brickcast::app::bench
