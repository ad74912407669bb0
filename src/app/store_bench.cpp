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

double since(Clock::time_point t0)
{
    return std::chrono::duration<double>(Clock::now() - t0).count();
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

}  // namespace

nlohmann::json benchmarkReads(const BrickStore& store, const std::vector<BrickRecord>& picked)
{
    if (picked.empty()) return {{"bricks", 0}};
    const std::size_t n =
        std::size_t(store.info().edge()) * store.info().edge() * store.info().edge();
    const double bricks = double(picked.size());
    // Cold pass: the first read from each file opens it and reads its header. Warm passes: the
    // same bricks again with the files open, as a renderer's loader threads read them, into one
    // reused buffer (as the raw decompression below writes into one).
    std::vector<std::vector<float>> values;
    auto t0 = Clock::now();
    for (const BrickRecord& r : picked) values.push_back(store.read(r).values);
    const double coldSeconds = since(t0);
    std::vector<float> into(n);

    // The same bytes: every leaf value buffer of these bricks, decompressed by the codec itself,
    // each to its own 2 KiB of one brick-sized output (a read has to put the values somewhere).
    const Codec codec = store.info().codec;
    const std::size_t leafBytes = 512 * sizeof(float);
    std::vector<BrickStore::StoredGrid> stored;
    std::size_t mostBlocks = 0;
    for (const BrickRecord& r : picked) {
        stored.push_back(store.readStored(r));
        mostBlocks = std::max(mostBlocks, stored.back().blocks.size());
    }
    std::vector<char> output(mostBlocks * leafBytes);

    // The reads and the raw decompression, in turn and five times over: each is its fastest pass,
    // so that a neighbour slowing the machine for a moment (these are shared VMs) does not decide
    // the ratio.
    constexpr int kPasses = 5;
    auto fastest = [&](auto&& pass) {
        double best = 1e300;
        for (int i = 0; i < kPasses; ++i) {
            const auto start = Clock::now();
            pass();
            best = std::min(best, since(start));
        }
        return best;
    };
    double readSeconds = 1e300, rawSeconds = 1e300;
    for (int pass = 0; pass < kPasses; ++pass) {
        t0 = Clock::now();
        for (const BrickRecord& r : picked) store.readInto(r, into.data());
        readSeconds = std::min(readSeconds, since(t0));
        t0 = Clock::now();
        for (const BrickStore::StoredGrid& b : stored)
            for (std::size_t i = 0; i < b.blocks.size(); ++i)
                decompressBlock(b.bytes.data(), b.blocks[i], output.data() + i * leafBytes);
        rawSeconds = std::min(rawSeconds, since(t0));
    }
    // Once more with the stages timed (the clock reads cost a little, so the totals above stay
    // apart).
    BrickStore::ReadTiming stages;
    for (const BrickRecord& r : picked) store.readInto(r, into.data(), &stages);
    std::vector<char> scratch(leafBytes);

    // The least a reader of these bricks does, in this run's timings: take the bytes out of the
    // page cache and check their hash (the read's own stages, which include two clock reads
    // each), decompress every stored buffer into one 2 KiB scratch that stays in L1 (as a reader
    // can; the raw baseline above writes each to its own place), and write each voxel of the
    // dense brick once (here, a fill of the reused buffer). A reader also has to put the leaves'
    // values in the brick's order, fill tiles and inactive voxels, and walk the tree; this leaves
    // all of that out.
    const double scratchSeconds = fastest([&] {
        for (const BrickStore::StoredGrid& b : stored)
            for (const vdbfile::ValueBlock& block : b.blocks)
                decompressBlock(b.bytes.data(), block, scratch.data());
    });
    const double writeSeconds = fastest([&] {
        for (std::size_t b = 0; b < picked.size(); ++b) {
            std::fill(into.begin(), into.end(), float(b));
            asm volatile("" : : "r"(into.data()) : "memory");  // keep every fill
        }
    });
    const double floorSeconds = stages.read + stages.hash + scratchSeconds + writeSeconds;

    // The brick's dense values as raw Blosc would keep them (consecutive 2 KiB chunks, OpenVDB's
    // settings: LZ4, level 9, byte shuffle): what a brick format of plain Blosc would cost.
    const std::size_t chunk = 512 * sizeof(float);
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
    const double denseSeconds = fastest([&] {
        for (const auto& brick : packed)
            for (const auto& c : brick)
                blosc_decompress_ctx(c.data(), scratch.data(), scratch.size(), 1);
    });

    const double bytes =
        bricks * double(n * sizeof(float)) / 1e6;  // decompressed MB, for every rate
    return {{"bricks", picked.size()},
            {"ms_per_brick", 1e3 * readSeconds / bricks},
            {"ms_per_brick_cold", 1e3 * coldSeconds / bricks},
            {"ms_per_brick_stages",
             {{"read", 1e3 * stages.read / bricks},
              {"hash", 1e3 * stages.hash / bricks},
              {"decode", 1e3 * stages.decode / bricks}}},
            {"store_mb_per_second", bytes / readSeconds},
            {"raw_codec", codecName(codec)},
            {"leaf_buffers_per_brick",
             [&] {
                 std::size_t k = 0;
                 for (const BrickStore::StoredGrid& b : stored) k += b.blocks.size();
                 return double(k) / bricks;
             }()},
            {"ms_per_brick_raw", 1e3 * rawSeconds / bricks},
            {"raw_mb_per_second", bytes / rawSeconds},
            {"fraction_of_raw", rawSeconds / readSeconds},
            {"ms_per_brick_floor", 1e3 * floorSeconds / bricks},
            {"ms_per_brick_floor_decompress", 1e3 * scratchSeconds / bricks},
            {"ms_per_brick_floor_write", 1e3 * writeSeconds / bricks},
            {"floor_fraction_of_raw", rawSeconds / floorSeconds},
            {"fraction_of_floor", floorSeconds / readSeconds},
            {"ms_per_brick_blosc_dense", 1e3 * denseSeconds / bricks},
            {"blosc_dense_mb_per_second", bytes / denseSeconds},
            {"fraction_of_blosc_dense", denseSeconds / readSeconds}};
}

}  // namespace brickcast::app
