// SPDX-License-Identifier: MIT
#include "store/gpu_codec.h"
#include "store/store_layout.h"

#include "core/error.h"

#include <zfp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

namespace brickcast {

namespace {

const char kPayloadMagic[8] = {'B', 'C', 'G', 'P', 'U', 'I', 'X', '1'};
constexpr std::uint32_t kPayloadVersion = 1;
constexpr std::size_t kPayloadHeaderBytes = 32, kPayloadRecordBytes = 48;

/// libzfp's stream and field over a brick, fixed-rate, closed on scope exit.
struct ZfpBrick {
    zfp_field* field = nullptr;
    bitstream* bits = nullptr;
    zfp_stream* zfp = nullptr;
    ZfpBrick(const GpuCodec& codec, float* values, int edge, void* bytes, std::size_t n)
    {
        field = zfp_field_3d(values, zfp_type_float, std::size_t(edge), std::size_t(edge), std::size_t(edge));
        zfp = zfp_stream_open(nullptr);
        zfp_stream_set_rate(zfp, double(codec.rate), zfp_type_float, 3, zfp_false);
        bits = stream_open(bytes, n);
        zfp_stream_set_bit_stream(zfp, bits);
        zfp_stream_rewind(zfp);
    }
    ~ZfpBrick()
    {
        zfp_stream_close(zfp);
        stream_close(bits);
        zfp_field_free(field);
    }
    ZfpBrick(const ZfpBrick&) = delete;
    ZfpBrick& operator=(const ZfpBrick&) = delete;
};

std::size_t valueCount(int edge) { return std::size_t(edge) * std::size_t(edge) * std::size_t(edge); }

int quantLevels(const GpuCodec& c) { return c.kind == GpuCodec::Kind::Q8 ? 255 : 65535; }

}  // namespace

GpuCodec GpuCodec::parse(const std::string& name)
{
    GpuCodec c;
    if (name == "raw") return c;
    if (name == "q8" || name == "q16") {
        c.kind = name == "q8" ? Kind::Q8 : Kind::Q16;
        return c;
    }
    if (name.rfind("zfp:", 0) == 0) {
        const std::string r = name.substr(4);
        char* end = nullptr;
        const long rate = r.empty() ? 0 : std::strtol(r.c_str(), &end, 10);
        if (r.empty() || *end != '\0' || rate < kMinRate || rate > kMaxRate)
            throw ValueError("GPU codec '" + name + "': the zfp rate is bits per value, an integer in [" +
                             std::to_string(kMinRate) + ", " + std::to_string(kMaxRate) + "], e.g. zfp:8");
        c.kind = Kind::Zfp;
        c.rate = int(rate);
        return c;
    }
    throw ValueError("unknown GPU codec '" + name + "' (expected raw, zfp:RATE with RATE in [1, 32], q8 or q16)");
}

GpuDecode parseGpuDecode(const std::string& name)
{
    if (name == "cached") return GpuDecode::Cached;
    if (name == "direct") return GpuDecode::Direct;
    throw ValueError("unknown GPU decode mode '" + name + "' (expected cached or direct)");
}

const char* gpuDecodeName(GpuDecode d) { return d == GpuDecode::Direct ? "direct" : "cached"; }

std::string GpuCodec::name() const
{
    switch (kind) {
    case Kind::Raw: return "raw";
    case Kind::Zfp: return "zfp:" + std::to_string(rate);
    case Kind::Q8: return "q8";
    case Kind::Q16: return "q16";
    }
    return "?";
}

std::string GpuCodec::stem() const
{
    std::string n = name();
    n.erase(std::remove(n.begin(), n.end(), ':'), n.end());
    return n;
}

std::size_t GpuCodec::payloadBytes(int edge) const
{
    switch (kind) {
    case Kind::Raw: return valueCount(edge) * 4;
    case Kind::Zfp: {
        const std::size_t blocks = std::size_t((edge + 3) / 4);
        return blocks * blocks * blocks * 8 * std::size_t(rate);
    }
    case Kind::Q8: return (valueCount(edge) + 3) / 4 * 4;
    case Kind::Q16: return (valueCount(edge) * 2 + 3) / 4 * 4;
    }
    return 0;
}

namespace gpucodec {

PayloadRecord encode(const GpuCodec& codec, const float* values, int edge, std::vector<std::uint8_t>& out)
{
    BC_CHECK(!codec.raw());
    const std::size_t n = valueCount(edge);
    out.assign(codec.payloadBytes(edge), 0);
    PayloadRecord rec;
    rec.length = std::uint32_t(out.size());
    if (codec.kind == GpuCodec::Kind::Zfp) {
        std::vector<float> copy(values, values + n);  // zfp_field takes a non-const pointer
        ZfpBrick z(codec, copy.data(), edge, out.data(), out.size());
        const std::size_t written = zfp_compress(z.zfp, z.field);
        BC_CHECK_EQ(written, out.size());
    } else {
        const auto [lo, hi] = std::minmax_element(values, values + n);
        const int levels = quantLevels(codec);
        rec.qMin = *lo;
        rec.qStep = *hi > *lo ? float((double(*hi) - double(*lo)) / levels) : 1.0f;
        for (std::size_t i = 0; i < n; ++i) {
            const double q = std::clamp(std::nearbyint((double(values[i]) - rec.qMin) / rec.qStep), 0.0, double(levels));
            if (codec.kind == GpuCodec::Kind::Q8)
                out[i] = std::uint8_t(q);
            else {
                const std::uint16_t q16 = std::uint16_t(q);
                std::memcpy(&out[2 * i], &q16, 2);
            }
        }
    }
    std::vector<float> back(n);
    decode(codec, rec, out.data(), out.size(), edge, back.data(), "encoded brick");
    for (std::size_t i = 0; i < n; ++i) rec.maxError = std::max(rec.maxError, std::abs(double(back[i]) - values[i]));
    rec.hash = store::hashOf(out.data(), out.size());
    return rec;
}

void decode(const GpuCodec& codec, const PayloadRecord& rec, const std::uint8_t* bytes, std::size_t size, int edge,
            float* values, const std::string& what)
{
    const std::size_t n = valueCount(edge);
    if (size != codec.payloadBytes(edge))
        throw FormatError(what + ": " + codec.name() + " payload of " + std::to_string(size) + " bytes, expected " +
                          std::to_string(codec.payloadBytes(edge)));
    switch (codec.kind) {
    case GpuCodec::Kind::Raw: std::memcpy(values, bytes, n * 4); return;
    case GpuCodec::Kind::Zfp: {
        // libzfp reads the stream through a non-const pointer but does not write it.
        ZfpBrick z(codec, values, edge, const_cast<std::uint8_t*>(bytes), size);
        if (zfp_decompress(z.zfp, z.field) != size) throw FormatError(what + ": zfp payload does not decode");
        return;
    }
    case GpuCodec::Kind::Q8:
        for (std::size_t i = 0; i < n; ++i) values[i] = rec.qMin + float(bytes[i]) * rec.qStep;
        return;
    case GpuCodec::Kind::Q16:
        for (std::size_t i = 0; i < n; ++i) {
            std::uint16_t q;
            std::memcpy(&q, bytes + 2 * i, 2);
            values[i] = rec.qMin + float(q) * rec.qStep;
        }
        return;
    }
}

std::vector<std::uint8_t> encodeIndex(const GpuCodec& codec, const std::vector<PayloadRecord>& records)
{
    using store::put;
    std::vector<std::uint8_t> out(kPayloadMagic, kPayloadMagic + 8);
    put<std::uint32_t>(out, kPayloadVersion);
    put<std::uint32_t>(out, std::uint32_t(codec.kind));
    put<std::uint32_t>(out, std::uint32_t(codec.rate));
    put<std::uint32_t>(out, 0);
    put<std::uint64_t>(out, records.size());
    for (const PayloadRecord& r : records) {
        put(out, r.offset);
        put(out, r.length);
        put(out, std::uint32_t(r.kind));
        put(out, r.maxError);
        put(out, r.hash);
        put(out, r.qMin);
        put(out, r.qStep);
        put<std::uint64_t>(out, 0);
    }
    put(out, store::crcOfBytes(out.data(), out.size()));
    return out;
}

std::vector<PayloadRecord> decodeIndex(const std::vector<std::uint8_t>& b, const GpuCodec& codec, const std::string& file)
{
    using store::get;
    if (b.size() < kPayloadHeaderBytes + 4 || std::memcmp(b.data(), kPayloadMagic, 8) != 0)
        throw FormatError(file + ": not a GPU payload index (bad magic or shorter than its header)");
    if (get<std::uint32_t>(&b[8]) != kPayloadVersion)
        throw FormatError(file + ": payload index version " + std::to_string(get<std::uint32_t>(&b[8])) + ", expected " +
                          std::to_string(kPayloadVersion));
    if (get<std::uint32_t>(&b[12]) != std::uint32_t(codec.kind) || get<std::uint32_t>(&b[16]) != std::uint32_t(codec.rate))
        throw FormatError(file + ": holds another codec's payloads than the manifest's " + codec.name());
    const std::uint64_t count =
        store::checkedRecordCount(b, kPayloadHeaderBytes, 24, kPayloadRecordBytes, file, "payload index");
    std::vector<PayloadRecord> out(count);
    for (std::size_t i = 0; i < count; ++i) {
        const std::uint8_t* p = &b[kPayloadHeaderBytes + i * kPayloadRecordBytes];
        PayloadRecord& r = out[i];
        r.offset = get<std::uint64_t>(p);
        r.length = get<std::uint32_t>(p + 8);
        const std::uint32_t kind = get<std::uint32_t>(p + 12);
        if (kind > std::uint32_t(PayloadKind::Grid))
            throw FormatError(file + ": record " + std::to_string(i) + " has an unknown kind " + std::to_string(kind));
        r.kind = PayloadKind(kind);
        r.maxError = get<double>(p + 16);
        r.hash = get<std::uint64_t>(p + 24);
        r.qMin = get<float>(p + 32);
        r.qStep = get<float>(p + 36);
    }
    return out;
}

}  // namespace gpucodec

}  // namespace brickcast
