// SPDX-License-Identifier: MIT
#include "app/store_bench.h"

#include "store/vdb_grid_decoder.h"
#include "core/error.h"

#include <blosc.h>
#include <zlib.h>

#include <algorithm>
#include <chrono>
#include <cstring>

namespace brickcast::app {

namespace {

using Clock = std::chrono::steady_clock;

/// The values of one leaf buffer: 8^3 floats.
constexpr std::size_t kLeafBytes = 512 * sizeof(float);
/// Every timing but the cold pass and the stages is its fastest of this many passes, so that a
/// neighbour slowing the machine for a moment (these are shared VMs) does not decide the ratios.
constexpr int kPasses = 5;

double since(Clock::time_point t0)
{
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The fastest of kPasses runs of @p pass, in seconds.
template <class Pass>
double fastest(Pass&& pass)
{
    double best = 1e300;
    for (int i = 0; i < kPasses; ++i) {
        const auto start = Clock::now();
        pass();
        best = std::min(best, since(start));
    }
    return best;
}

/// Decodes one leaf buffer's stored bytes as the codec wrote them: a copy when stored raw.
void decompressBlock(const std::uint8_t* bytes, const vdbfile::ValueBlock& b, char* out)
{
    using Kind = vdbfile::ValueBlock::Kind;
    bool ok = true;
    if (b.kind == Kind::Raw) {
        std::memcpy(out, bytes + b.offset, b.stored);
    } else if (b.kind == Kind::Blosc) {
        ok = blosc_decompress_ctx(bytes + b.offset, out, b.decoded, 1) == int(b.decoded);
    } else {
        uLongf len = uLongf(b.decoded);
        ok = uncompress(reinterpret_cast<Bytef*>(out), &len, bytes + b.offset, uLong(b.stored)) ==
                 Z_OK &&
             len == b.decoded;
    }
    if (!ok) throw FormatError("benchmark: a stored value buffer does not decompress");
}

/// The same bricks as stored, and a brick-sized output for their leaf buffers.
struct StoredBricks {
    std::vector<BrickStore::StoredGrid> grids;
    std::vector<char> output;  ///< each leaf buffer of a brick decompresses to its own 2 KiB here
    double leafBuffersPerBrick() const
    {
        std::size_t k = 0;
        for (const BrickStore::StoredGrid& b : grids) k += b.blocks.size();
        return double(k) / double(grids.size());
    }
};

StoredBricks readStoredBricks(const BrickStore& store, const std::vector<BrickRecord>& picked)
{
    StoredBricks s;
    std::size_t mostBlocks = 0;
    for (const BrickRecord& r : picked) {
        s.grids.push_back(store.readStored(r));
        mostBlocks = std::max(mostBlocks, s.grids.back().blocks.size());
    }
    s.output.resize(mostBlocks * kLeafBytes);
    return s;
}

/// Seconds of each measurement, over all the picked bricks.
struct ReadSeconds {
    double cold = 0, read = 0, raw = 0;
    BrickStore::ReadTiming stages;
    double scratch = 0, write = 0, dense = 0;
    double floor() const { return stages.read + stages.hash + scratch + write; }
};

/// The warm reads into @p into and the raw decompression of the same bytes, in turn and
/// kPasses times over, each its fastest pass; then the reads once more with the stages timed
/// (the clock reads cost a little, so the totals stay apart).
void timeReadsAndRaw(const BrickStore& store, const std::vector<BrickRecord>& picked,
                     StoredBricks& stored, std::vector<float>& into, ReadSeconds& t)
{
    t.read = t.raw = 1e300;
    for (int pass = 0; pass < kPasses; ++pass) {
        auto t0 = Clock::now();
        for (const BrickRecord& r : picked) store.readInto(r, into.data());
        t.read = std::min(t.read, since(t0));
        t0 = Clock::now();
        for (const BrickStore::StoredGrid& b : stored.grids)
            for (std::size_t i = 0; i < b.blocks.size(); ++i)
                decompressBlock(b.bytes.data(), b.blocks[i], stored.output.data() + i * kLeafBytes);
        t.raw = std::min(t.raw, since(t0));
    }
    for (const BrickRecord& r : picked) store.readInto(r, into.data(), &t.stages);
}

/// The least a reader of these bricks does, in this run's timings: take the bytes out of the page
/// cache and check their hash (the read's own stages, which include two clock reads each),
/// decompress every stored buffer into one 2 KiB scratch that stays in L1 (as a reader can; the
/// raw baseline writes each to its own place), and write each voxel of the dense brick once
/// (here, a fill of the reused buffer). A reader also has to put the leaves' values in the
/// brick's order, fill tiles and inactive voxels, and walk the tree; this leaves all of that out.
void timeFloor(const StoredBricks& stored, std::size_t bricks, std::vector<float>& into,
               std::vector<char>& scratch, ReadSeconds& t)
{
    t.scratch = fastest([&] {
        for (const BrickStore::StoredGrid& b : stored.grids)
            for (const vdbfile::ValueBlock& block : b.blocks)
                decompressBlock(b.bytes.data(), block, scratch.data());
    });
    t.write = fastest([&] {
        for (std::size_t b = 0; b < bricks; ++b) {
            std::fill(into.begin(), into.end(), float(b));
            asm volatile("" : : "r"(into.data()) : "memory");  // keep every fill
        }
    });
}

/// The bricks' dense values as raw Blosc would keep them (consecutive 2 KiB chunks, OpenVDB's
/// settings: LZ4, level 9, byte shuffle), each decompressed into @p scratch: what a brick format
/// of plain Blosc would cost.
double timeBloscDense(const std::vector<std::vector<float>>& values, std::size_t n,
                      std::vector<char>& scratch)
{
    const std::size_t chunk = kLeafBytes;
    std::vector<std::vector<std::vector<char>>> packed(values.size());
    for (std::size_t b = 0; b < values.size(); ++b) {
        const char* src = reinterpret_cast<const char*>(values[b].data());
        for (std::size_t off = 0; off < n * sizeof(float); off += chunk) {
            std::size_t len = std::min(chunk, n * sizeof(float) - off);
            std::vector<char> out(len + BLOSC_MAX_OVERHEAD);
            int c = blosc_compress_ctx(9, BLOSC_SHUFFLE, sizeof(float), len, src + off, out.data(),
                                       out.size(), "lz4", 0, 1);
            out.resize(std::size_t(std::max(c, 0)));
            packed[b].push_back(std::move(out));
        }
    }
    return fastest([&] {
        for (const auto& brick : packed)
            for (const auto& c : brick)
                blosc_decompress_ctx(c.data(), scratch.data(), scratch.size(), 1);
    });
}

/// The report: every time per brick and every rate in decompressed MB of (B+2A)^3 floats.
nlohmann::json readReport(const ReadSeconds& t, std::size_t count, std::size_t n, Codec codec,
                          double leafBuffersPerBrick)
{
    const double bricks = double(count);
    const double bytes = bricks * double(n * sizeof(float)) / 1e6;  // decompressed MB
    const double floor = t.floor();
    return {{"bricks", count},
            {"ms_per_brick", 1e3 * t.read / bricks},
            {"ms_per_brick_cold", 1e3 * t.cold / bricks},
            {"ms_per_brick_stages",
             {{"read", 1e3 * t.stages.read / bricks},
              {"hash", 1e3 * t.stages.hash / bricks},
              {"decode", 1e3 * t.stages.decode / bricks}}},
            {"store_mb_per_second", bytes / t.read},
            {"raw_codec", codecName(codec)},
            {"leaf_buffers_per_brick", leafBuffersPerBrick},
            {"ms_per_brick_raw", 1e3 * t.raw / bricks},
            {"raw_mb_per_second", bytes / t.raw},
            {"fraction_of_raw", t.raw / t.read},
            {"ms_per_brick_floor", 1e3 * floor / bricks},
            {"ms_per_brick_floor_decompress", 1e3 * t.scratch / bricks},
            {"ms_per_brick_floor_write", 1e3 * t.write / bricks},
            {"floor_fraction_of_raw", t.raw / floor},
            {"fraction_of_floor", floor / t.read},
            {"ms_per_brick_blosc_dense", 1e3 * t.dense / bricks},
            {"blosc_dense_mb_per_second", bytes / t.dense},
            {"fraction_of_blosc_dense", t.dense / t.read}};
}

}  // namespace

nlohmann::json benchmarkReads(const BrickStore& store, const std::vector<BrickRecord>& picked)
{
    if (picked.empty()) return {{"bricks", 0}};
    const std::size_t n =
        std::size_t(store.info().edge()) * store.info().edge() * store.info().edge();
    ReadSeconds t;
    // Cold pass: the first read from each file opens it and reads its header. Warm passes: the
    // same bricks again with the files open, as a renderer's loader threads read them, into one
    // reused buffer (as the raw decompression writes into one).
    std::vector<std::vector<float>> values;
    const auto t0 = Clock::now();
    for (const BrickRecord& r : picked) values.push_back(store.read(r).values);
    t.cold = since(t0);
    std::vector<float> into(n);
    StoredBricks stored = readStoredBricks(store, picked);
    timeReadsAndRaw(store, picked, stored, into, t);
    std::vector<char> scratch(kLeafBytes);
    timeFloor(stored, picked.size(), into, scratch, t);
    t.dense = timeBloscDense(values, n, scratch);
    return readReport(t, picked.size(), n, store.info().codec, stored.leafBuffersPerBrick());
}

}  // namespace brickcast::app
