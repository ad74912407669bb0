// SPDX-License-Identifier: MIT
// `brickcast info`: what a brick store holds (levels, bricks, constant bricks, bytes, ratio), and
// on request every brick read back and checked, and the single-threaded read benchmark.
#pragma once

#include "store/brick_store.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace brickcast::app {

struct StoreReportOptions {
    std::string store;               ///< the store's folder
    bool verify = false;             ///< read every brick back (verifyStore)
    bool bench = false;              ///< time brick reads (benchmarkReads)
    std::size_t benchBricks = 2000;  ///< non-constant bricks the benchmark samples, evenly
    bool progress = true;            ///< a progress display while verifying
};

struct StoreReport {
    std::string path;  ///< as given
    StoreInfo info;
    std::uint64_t bytes = 0;        ///< of all the store's files
    std::uint64_t sourceBytes = 0;  ///< of the dense source, level 0 in the source's type
    double ratio = 0;               ///< sourceBytes / bytes (0 for no bytes)
    double openSeconds = 0;         ///< to read the manifest and the index
    std::vector<std::uint64_t> constantPerLevel;
    /// Per GPU codec: the manifest's entry with its ratio against f32 bricks, bits per value and
    /// the largest error of each level (from the payload index).
    nlohmann::json gpuCodecs = nlohmann::json::array();
    nlohmann::json verify;  ///< null, or bricks, ok, seconds, decompressed_mb_per_second, payloads
    nlohmann::json bench;   ///< null, or what benchmarkReads returns
};

/// Opens the store and describes it, verifying and benchmarking it where asked.
/// @throw IoError / FormatError from BrickStore::open; FormatError when a brick fails to verify.
StoreReport describeStore(const StoreReportOptions& options);

/// Reads every brick with readVerified (in parallel), and each GPU payload of it, decoded on the
/// CPU and compared with the grid (its largest error must be the one its index records); returns
/// bricks, ok, seconds, decompressed_mb_per_second and payloads (checked).
/// @throw FormatError counting every bad brick, describing the first and naming the next few.
nlohmann::json verifyStore(const BrickStore& store, bool progress);

/// A GPU codec's payloads as info and convert report them: the manifest's entry, ratio (f32 bricks'
/// bytes over the pack's), bits_per_value, and with @p store the largest error per level.
nlohmann::json payloadSummary(const PayloadSetInfo& set, int edge, const BrickStore* store = nullptr);

/// Up to @p count of the store's non-constant bricks, evenly over the store (in index order).
std::vector<BrickRecord> benchBricks(const BrickStore& store, std::size_t count);

/// The summary `info --json` prints: the manifest's fields with per-level constant counts, the
/// file count instead of the list, and what was measured (bytes, source_bytes, ratio,
/// open_seconds, verify, bench).
nlohmann::json storeSummary(const StoreReport& report);

}  // namespace brickcast::app
