// SPDX-License-Identifier: MIT
#include "store/store_layout.h"

#include "core/error.h"
#include "core/json_reader.h"

#if defined(__x86_64__)
// Debian's libxxhash builds XXH3_64bits for SSE2 and exports the AVX2/AVX-512 dispatcher beside
// it; the header makes XXH3_64bits call the dispatcher (3-4 times faster, same values).
#include <xxh_x86dispatch.h>
#else
#include <xxhash.h>
#endif
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

namespace brickcast::store {

std::string fileName(std::size_t index)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "bricks-%04zu.vdb", index);
    return buf;
}

std::string gridName(const BrickRecord& r)
{
    return "L" + std::to_string(r.level) + "_" + std::to_string(r.coord[0]) + "_" + std::to_string(r.coord[1]) +
           "_" + std::to_string(r.coord[2]);
}

std::uint32_t crcOf(const float* values, std::size_t n)
{
    uLong crc = crc32(0L, Z_NULL, 0);
    const auto* bytes = reinterpret_cast<const Bytef*>(values);
    std::size_t len = n * sizeof(float);
    while (len > 0) {
        uInt chunk = uInt(std::min<std::size_t>(len, 1u << 30));
        crc = crc32(crc, bytes, chunk);
        bytes += chunk;
        len -= chunk;
    }
    return std::uint32_t(crc);
}

std::uint32_t crcOfBytes(const std::uint8_t* bytes, std::size_t n)
{
    return std::uint32_t(crc32(crc32(0L, Z_NULL, 0), bytes, uInt(n)));
}

std::uint64_t checkedRecordCount(const std::vector<std::uint8_t>& b, std::size_t headerBytes,
                                 std::size_t countOffset, std::size_t recordBytes,
                                 const std::string& file, const std::string& what)
{
    BC_CHECK(b.size() >= headerBytes + 4);  // the callers check the magic on a whole header first
    const std::uint64_t count = get<std::uint64_t>(&b[countOffset]);
    if (count > (b.size() - headerBytes) / recordBytes || b.size() != headerBytes + count * recordBytes + 4)
        throw FormatError(file + ": truncated or oversized " + what + " (" + std::to_string(b.size()) +
                          " bytes for " + std::to_string(count) + " records)");
    if (get<std::uint32_t>(&b[b.size() - 4]) != crcOfBytes(b.data(), b.size() - 4))
        throw FormatError(file + ": " + what + " checksum mismatch (the file is corrupt)");
    return count;
}

std::uint64_t hashOf(const void* bytes, std::size_t n)
{
    return XXH3_64bits(bytes, n);
}

ValueRange rangeOf(const float* values, std::size_t n)
{
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    ValueRange r;
    for (std::size_t i = 0; i < n; ++i) {
        const float x = values[i];
        if (std::isfinite(x))
            lo = std::min(lo, double(x)), hi = std::max(hi, double(x));
        else
            r.nonFinite = true;
    }
    if (lo <= hi) r.min = lo, r.max = hi;
    return r;
}

std::vector<std::uint8_t> encodeIndex(const std::vector<BrickRecord>& records)
{
    std::vector<std::uint8_t> out(kIndexMagic, kIndexMagic + 8);
    put<std::uint32_t>(out, kStoreFormatVersion);
    put<std::uint32_t>(out, 0);
    put<std::uint64_t>(out, records.size());
    for (const BrickRecord& r : records) {
        put(out, r.level);
        put(out, r.flags);
        for (std::uint32_t c : r.coord) put(out, c);
        put(out, r.file);
        put(out, r.min);
        put(out, r.max);
        put(out, r.crc);
        put<std::uint32_t>(out, 0);
        put(out, r.offset);
        put(out, r.length);
        put(out, r.hash);
    }
    put(out, crcOfBytes(out.data(), out.size()));
    return out;
}

std::vector<BrickRecord> decodeIndex(const std::vector<std::uint8_t>& b, const std::string& file)
{
    if (b.size() < kIndexHeaderBytes + 4 || std::memcmp(b.data(), kIndexMagic, 8) != 0)
        throw FormatError(file + ": not a brick index (bad magic or shorter than its header)");
    std::uint32_t version = get<std::uint32_t>(&b[8]);
    if (version != std::uint32_t(kStoreFormatVersion))
        throw FormatError(file + ": index format version " + std::to_string(version) + ", expected " +
                          std::to_string(kStoreFormatVersion));
    const std::uint64_t count = checkedRecordCount(b, kIndexHeaderBytes, 16, kRecordBytes, file, "index");
    std::vector<BrickRecord> out(count);
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint8_t* p = &b[kIndexHeaderBytes + i * kRecordBytes];
        BrickRecord& r = out[i];
        r.level = get<std::uint32_t>(p);
        r.flags = get<std::uint32_t>(p + 4);
        for (int a = 0; a < 3; ++a) r.coord[std::size_t(a)] = get<std::uint32_t>(p + 8 + 4 * a);
        r.file = get<std::uint32_t>(p + 20);
        r.min = get<double>(p + 24);
        r.max = get<double>(p + 32);
        r.crc = get<std::uint32_t>(p + 40);
        r.offset = get<std::uint64_t>(p + 48);
        r.length = get<std::uint64_t>(p + 56);
        r.hash = get<std::uint64_t>(p + 64);
    }
    return out;
}

nlohmann::json manifestJson(const StoreInfo& s)
{
    nlohmann::json gpu = nlohmann::json::array();
    for (const PayloadSetInfo& p : s.gpuCodecs)
        gpu.push_back({{"codec", p.codec.name()},
                       {"pack", p.pack},
                       {"index", p.index},
                       {"pack_bytes", p.packBytes},
                       {"coded_bricks", p.coded},
                       {"constant_bricks", p.constant},
                       {"grid_bricks", p.grid},
                       {"max_error", p.maxError}});
    nlohmann::json levels = nlohmann::json::array();
    for (const LevelInfo& l : s.levels)
        levels.push_back({{"dims", {l.dims.x, l.dims.y, l.dims.z}}, {"bricks", l.bricks}, {"first_record", l.firstRecord}});
    nlohmann::json out = {{"format", "brickcast-store"},
            {"format_version", s.formatVersion},
            {"source", s.source},
            {"dims", {s.dims.x, s.dims.y, s.dims.z}},
            {"spacing", s.spacing},
            {"orientation", {{"axes", s.orientation.axes}, {"origin", s.orientation.origin}}},
            {"value_type", valueTypeName(s.type)},
            {"value_range", {s.valueMin, s.valueMax}},
            {"non_finite_voxels", s.nonFinite},
            {"brick_size", s.brickSize},
            {"apron", s.apron},
            {"codec", codecName(s.codec)},
            {"half", s.half},
            {"quantize", s.quantize},
            {"levels", levels},
            {"files", s.files},
            {"bricks", s.bricks},
            {"constant_bricks", s.constantBricks},
            {"index", kIndex},
            {"gpu_codecs", gpu}};
    if (s.lodError) {
        char hex[17];
        std::snprintf(hex, sizeof hex, "%016llx", (unsigned long long)s.lodError->hash);
        out["lod_error"] = {{"file", s.lodError->file}, {"xxh3", hex}, {"level_max", s.lodError->levelMax}};
    }
    return out;
}

StoreInfo parseManifest(const nlohmann::json& doc, const std::string& file)
{
    JsonObject o(doc, file, "");
    StoreInfo s;
    if (o.string("format") != "brickcast-store") o.fail("format", "expected \"brickcast-store\"");
    s.formatVersion = int(o.integer("format_version", 1, 1000));
    if (s.formatVersion != kStoreFormatVersion)
        o.fail("format_version", "version " + std::to_string(s.formatVersion) + "; this build reads version " +
                                     std::to_string(kStoreFormatVersion) + " (convert the source again)");
    s.source = o.string("source");
    auto dims = [&](const JsonObject& obj, const std::string& key) {
        auto v = obj.vector<3>(key);
        for (double d : v)
            if (!(d >= 1 && d == std::floor(d))) obj.fail(key, "expected 3 positive integers");
        return Dims{std::size_t(v[0]), std::size_t(v[1]), std::size_t(v[2])};
    };
    s.dims = dims(o, "dims");
    s.spacing = o.vector<3>("spacing");
    for (double v : s.spacing)
        if (!(v > 0 && std::isfinite(v))) o.fail("spacing", "expected 3 finite numbers > 0");
    JsonObject orient = o.object("orientation");
    s.orientation.axes = orient.vector<9>("axes");
    s.orientation.origin = orient.vector<3>("origin");
    orient.finish({"axes", "origin"});
    s.type = parseValueType(o.choice("value_type", {"u8", "u16", "f32"}));
    auto range = o.vector<2>("value_range");
    s.valueMin = range[0];
    s.valueMax = range[1];
    s.nonFinite = std::uint64_t(o.integer("non_finite_voxels", 0, std::numeric_limits<long long>::max()));
    s.brickSize = int(o.integer("brick_size", 4, 256));
    s.apron = int(o.integer("apron", 1, 2));
    s.codec = parseCodec(o.choice("codec", {"blosc", "zip", "none"}));
    s.half = o.boolean("half", false);
    s.quantize = o.number("quantize");
    if (!(s.quantize >= 0 && std::isfinite(s.quantize)))
        o.fail("quantize", "expected a finite error bound >= 0 (0: lossless)");
    if ((s.brickSize & (s.brickSize - 1)) != 0)
        o.fail("brick_size", "expected a power of two, got " + std::to_string(s.brickSize));
    // The levels follow from the dimensions and the brick size (docs/brick-store.md, Pyramid).
    const std::vector<Dims> pyramid = pyramidDims(s.dims, s.brickSize);
    auto text = [](const Dims& d) {
        return "[" + std::to_string(d.x) + ", " + std::to_string(d.y) + ", " + std::to_string(d.z) +
               "]";
    };
    std::size_t expectedRecord = 0;
    for (const JsonObject& l : o.objectArray("levels")) {
        const std::size_t k = s.levels.size();
        if (k >= pyramid.size())
            o.fail("levels", "holds more than the " + std::to_string(pyramid.size()) +
                                 " levels of a " + text(s.dims) + " volume at brick size " +
                                 std::to_string(s.brickSize));
        LevelInfo li;
        li.dims = dims(l, "dims");
        if (li.dims.x != pyramid[k].x || li.dims.y != pyramid[k].y || li.dims.z != pyramid[k].z)
            l.fail("dims", "expected " + text(pyramid[k]) + " (level " + std::to_string(k) +
                               " of " + text(s.dims) + ")");
        auto b = l.vector<3>("bricks");
        const std::size_t along[3] = {pyramid[k].x, pyramid[k].y, pyramid[k].z};
        for (int a = 0; a < 3; ++a) {
            const std::uint32_t want = bricksAlong(along[a], s.brickSize);
            if (b[std::size_t(a)] != double(want))
                l.fail("bricks", "expected " + std::to_string(want) + " bricks along axis " +
                                     std::to_string(a) + " for " + std::to_string(along[a]) +
                                     " voxels");
            li.bricks[std::size_t(a)] = want;
        }
        li.firstRecord = std::size_t(l.integer("first_record", 0, std::numeric_limits<long long>::max()));
        if (li.firstRecord != expectedRecord) l.fail("first_record", "expected " + std::to_string(expectedRecord));
        expectedRecord += li.brickCount();
        l.finish({"dims", "bricks", "first_record"});
        s.levels.push_back(li);
    }
    if (s.levels.size() != pyramid.size())
        o.fail("levels", "expected " + std::to_string(pyramid.size()) + " levels for a " +
                             text(s.dims) + " volume at brick size " + std::to_string(s.brickSize) +
                             ", got " + std::to_string(s.levels.size()));
    s.files = o.stringArray("files");
    // The writer names file k bricks-000k.vdb, inside the store: any other name (a path out of
    // the folder, /etc/passwd) is not this store's.
    for (std::size_t k = 0; k < s.files.size(); ++k)
        if (s.files[k] != fileName(k))
            o.fail("files", "entry " + std::to_string(k) + " is \"" + s.files[k] +
                                "\", expected \"" + fileName(k) + "\"");
    s.bricks = std::uint64_t(o.integer("bricks", 0, std::numeric_limits<long long>::max()));
    s.constantBricks = std::uint64_t(o.integer("constant_bricks", 0, std::numeric_limits<long long>::max()));
    if (s.bricks != expectedRecord) o.fail("bricks", "expected " + std::to_string(expectedRecord) + " from the levels");
    if (o.string("index") != kIndex) o.fail("index", std::string("expected \"") + kIndex + "\"");
    if (o.has("gpu_codecs"))
        for (const JsonObject& g : o.objectArray("gpu_codecs")) {
            PayloadSetInfo p;
            try {
                p.codec = GpuCodec::parse(g.string("codec"));
            } catch (const ValueError& e) {
                g.fail("codec", e.what());
            }
            if (p.codec.raw()) g.fail("codec", "raw has no payloads");
            // The writer's names only: nothing out of the store's folder.
            p.pack = g.string("pack");
            p.index = g.string("index");
            if (p.pack != "gpu-" + p.codec.stem() + ".pack") g.fail("pack", "expected \"gpu-" + p.codec.stem() + ".pack\"");
            if (p.index != "gpu-" + p.codec.stem() + ".index") g.fail("index", "expected \"gpu-" + p.codec.stem() + ".index\"");
            const long long big = std::numeric_limits<long long>::max();
            p.packBytes = std::uint64_t(g.integer("pack_bytes", 0, big));
            p.coded = std::uint64_t(g.integer("coded_bricks", 0, big));
            p.constant = std::uint64_t(g.integer("constant_bricks", 0, big));
            p.grid = std::uint64_t(g.integer("grid_bricks", 0, big));
            p.maxError = g.number("max_error");
            g.finish({"codec", "pack", "index", "pack_bytes", "coded_bricks", "constant_bricks", "grid_bricks", "max_error"});
            for (const PayloadSetInfo& q : s.gpuCodecs)
                if (q.codec == p.codec) g.fail("codec", p.codec.name() + " is listed twice");
            s.gpuCodecs.push_back(p);
        }
    if (o.has("lod_error")) {
        JsonObject l = o.object("lod_error");
        LodErrorInfo e;
        e.file = l.string("file");
        if (e.file != kLodErrors) l.fail("file", std::string("expected \"") + kLodErrors + "\"");
        const std::string hex = l.string("xxh3");
        char* end = nullptr;
        e.hash = std::strtoull(hex.c_str(), &end, 16);
        if (hex.size() != 16 || *end != '\0') l.fail("xxh3", "expected 16 hexadecimal digits, got \"" + hex + "\"");
        const nlohmann::json& m = l.raw("level_max");
        if (!m.is_array() || m.size() != s.levels.size())
            l.fail("level_max", "expected an array of " + std::to_string(s.levels.size()) + " numbers (one a level)");
        for (const nlohmann::json& v : m) {
            if (!v.is_number() || !(v.get<double>() >= 0) || !std::isfinite(v.get<double>()))
                l.fail("level_max", "expected finite numbers >= 0, got " + m.dump());
            e.levelMax.push_back(v.get<double>());
        }
        l.finish({"file", "xxh3", "level_max"});
        s.lodError = e;
    }
    o.finish({"format", "format_version", "source", "dims", "spacing", "orientation", "value_type", "value_range",
              "non_finite_voxels", "brick_size", "apron", "codec", "half", "quantize", "levels", "files", "bricks",
              "constant_bricks", "index", "gpu_codecs", "lod_error"});
    return s;
}

}  // namespace brickcast::store

namespace brickcast {

Dims nextLevelDims(const Dims& d)
{
    return {(d.x + 1) / 2, (d.y + 1) / 2, (d.z + 1) / 2};
}

std::vector<Dims> pyramidDims(const Dims& d, int brickSize)
{
    std::vector<Dims> out{d};
    const std::size_t b = std::size_t(brickSize);
    while (out.back().x > b || out.back().y > b || out.back().z > b)
        out.push_back(nextLevelDims(out.back()));
    return out;
}

std::uint32_t bricksAlong(std::size_t n, int brickSize)
{
    return std::uint32_t((n + std::size_t(brickSize) - 1) / std::size_t(brickSize));
}

Codec parseCodec(const std::string& name)
{
    if (name == "blosc") return Codec::Blosc;
    if (name == "zip") return Codec::Zip;
    if (name == "none") return Codec::None;
    throw ValueError("unknown codec '" + name + "' (expected blosc, zip or none)");
}

const char* codecName(Codec c)
{
    switch (c) {
    case Codec::Blosc: return "blosc";
    case Codec::Zip: return "zip";
    case Codec::None: return "none";
    }
    return "?";
}

std::string brickName(const BrickRecord& r)
{
    return "L" + std::to_string(r.level) + " (" + std::to_string(r.coord[0]) + ", " + std::to_string(r.coord[1]) +
           ", " + std::to_string(r.coord[2]) + ")";
}

}  // namespace brickcast
