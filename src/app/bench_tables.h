// SPDX-License-Identifier: MIT
// The bench harness's outputs (docs/bench.md): rows.csv/json (one row per sampler iteration),
// the "what accuracy costs" table (summary.csv and summary.md), sweep.csv, meta.json, and the
// plots of tools/bench_plots.py. Internal to the harness (bench_job.cpp).
#pragma once

#include "app/bench_suite.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace brickcast::app::bench {

/// What one suite's runs measured.
struct SuiteRows {
    std::vector<nlohmann::json> rows;       ///< one per sampler iteration (rows.csv columns)
    std::vector<nlohmann::json> sweepRows;  ///< one per step-doubling tolerance
    nlohmann::json scenes =
        nlohmann::json::array();  ///< per scene: reference, side by side, or skipped
    std::string glRenderer = "unknown GL";
};

/// @p v as printf's @p f gives it.
std::string fmt(double v, const char* f = "%.3g");

/// The cost table: for every run and target, the first iteration at or below the target, with
/// its rays and seconds over uniform's (same scene, integrator and target) where uniform got there.
nlohmann::json costTable(const std::vector<nlohmann::json>& rows,
                         const std::vector<double>& targets);

/// The calibration of the error estimate: for every fem and uniform run and target tau, where a
/// run stopping on eta_total stops (outcome "met": true eta_rel <= 2 tau there, "missed",
/// "error-floor": the integrator's and data's error alone exceed tau, "not-stopped").
nlohmann::json calibrationTable(const std::vector<nlohmann::json>& rows, const std::vector<double>& targets);

/// "CPU model, N cores, GL renderer".
std::string machineLine(const std::string& glRenderer);
/// The date and time now, "YYYY-MM-DD HH:MM UTC".
std::string today();

/// Writes rows.json, rows.csv, sweep.csv, summary.csv (@p table) and meta.json into @p out.
/// @throw IoError when one cannot be written.
void writeTables(const std::string& out, const SuiteRows& rows, const nlohmann::json& table,
                 const nlohmann::json& meta);

/// summary.md: the cost table, the sweep and the effectivity index of each run.
std::string summaryMarkdown(const Suite& suite, const SuiteRows& rows, const nlohmann::json& table,
                            const nlohmann::json& meta, double seconds);

/// Runs tools/bench_plots.py on @p out; false (and one line on stderr) when it fails.
bool writePlots(const std::string& out);

}  // namespace brickcast::app::bench
