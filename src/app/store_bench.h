// SPDX-License-Identifier: MIT
// Brick reads against raw Blosc: what `info --bench` and `render --bench-loader` report.
#pragma once

#include "store/brick_store.h"

#include <nlohmann/json.hpp>

#include <vector>

namespace brickcast::app {

/// Reads @p picked (non-constant bricks) on one thread: cold (the first touch of each file opens
/// it), then warm into one reused buffer, then warm with the stages timed. Against it, in the same
/// run: (raw) every leaf value buffer of the same bricks as stored, decompressed by the codec
/// itself (Blosc, zlib, or a copy), each to its own place in a brick-sized output, and
/// (floor) the least any reader of these bricks does: the read's own pread and hash stages, the
/// same decompression into one 2 KiB scratch, and one write of every dense voxel; and
/// (blosc_dense) the bricks' dense values in consecutive 2 KiB chunks of plain Blosc with
/// OpenVDB's settings, each decompressed into the same 2 KiB. The warm reads and raw take turns,
/// five passes each, and every timing but the cold pass and the stages is its fastest of five.
/// Every rate counts decompressed brick bytes, (B+2A)^3 floats per brick. Returns bricks,
/// ms_per_brick, ms_per_brick_cold, ms_per_brick_stages, store_mb_per_second, raw_codec,
/// leaf_buffers_per_brick, ms_per_brick_raw, raw_mb_per_second, fraction_of_raw,
/// ms_per_brick_floor, ms_per_brick_floor_decompress, ms_per_brick_floor_write,
/// floor_fraction_of_raw, fraction_of_floor, ms_per_brick_blosc_dense, blosc_dense_mb_per_second
/// and fraction_of_blosc_dense.
nlohmann::json benchmarkReads(const BrickStore& store, const std::vector<BrickRecord>& picked);

}  // namespace brickcast::app
