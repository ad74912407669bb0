// SPDX-License-Identifier: MIT
// Brick reads against raw Blosc: what `info --bench` and `render --bench-loader` report.
#pragma once

#include "bricking/brick_store.h"

#include <nlohmann/json.hpp>

#include <vector>

namespace brickcast::tools {

/// Reads @p picked (non-constant bricks) on one thread twice (cold: the first touch of each file
/// opens an OpenVDB handle; warm: handles open, as loader threads read), then compresses the same
/// values with Blosc as OpenVDB does (LZ4, level 9, byte shuffle, one call per 8^3 leaf buffer of
/// 4-byte values) and times decompressing them. Both rates count decompressed bytes.
/// Returns bricks, ms_per_brick, ms_per_brick_cold, store_mb_per_second, blosc_mb_per_second and
/// fraction_of_blosc.
nlohmann::json benchmarkReads(const BrickStore& store, const std::vector<BrickRecord>& picked);

}  // namespace brickcast::tools
