// SPDX-License-Identifier: MIT
// GPU codecs (docs/brick-store.md, GPU payloads): the form a brick takes in GPU memory, which the
// ray caster's GLSL code decodes. A store carries, per codec asked at conversion, one payload per
// brick next to its OpenVDB grid: a pack file of the payloads and an index of where each lies, its
// hash and the largest error of its decoded values against the grid. The grids stay the lossless
// source; the payloads are what the renderer uploads as they are, with no transcoding.
//
//   zfp:RATE  zfp fixed-rate blocks of 4^3 values, RATE bits a value (1..32): random access per
//             block, the same size for every brick. libzfp encodes; the GLSL decoder equals
//             zfp_decompress bit for bit (shaders/zfp_decode.glsl).
//   q8, q16   per-brick linear quantisation: value = min + q * step, q in [0, 255] or [0, 65535].
//
// A brick whose values are all one (constant) needs no payload; one holding NaN or Inf (zfp
// cannot code them) keeps the raw codec: the renderer reads its grid as today.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace brickcast {

struct GpuCodec {
    enum class Kind { Raw, Zfp, Q8, Q16 };
    Kind kind = Kind::Raw;
    int rate = 0;  ///< zfp: bits per value

    static constexpr int kMinRate = 1, kMaxRate = 32;

    /// "raw", "zfp:RATE", "q8", "q16". @throw ValueError naming @p name and what is allowed.
    static GpuCodec parse(const std::string& name);
    std::string name() const;
    /// The payload's file-name stem: "zfp8", "q16".
    std::string stem() const;
    bool raw() const { return kind == Kind::Raw; }
    bool operator==(const GpuCodec& o) const { return kind == o.kind && rate == o.rate; }
    bool operator!=(const GpuCodec& o) const { return !(*this == o); }

    /// Bytes of the payload of one brick of edge^3 values (every coded brick has this size): zfp
    /// codes ceil(edge/4)^3 blocks of 8 * rate bytes; q8/q16 one byte or two a value, padded to
    /// whole 32-bit words.
    std::size_t payloadBytes(int edge) const;
};

/// How the GPU decodes a codec's bricks (docs/out-of-core.md, GPU codecs).
enum class GpuDecode {
    Cached,  ///< a decode pass writes a brick into a float slot of the decoded tier when rays need it
    Direct,  ///< no decoded tier: each lookup decodes what it reads (zfp blocks from the payload,
             ///< q8/q16 codes held as integer texels)
};
/// The share of the GPU budget cached decoding gives decoded (float) slots unless a scene says.
constexpr double kDefaultDecodedShare = 0.125;

/// "cached" or "direct". @throw ValueError listing the choices.
GpuDecode parseGpuDecode(const std::string& name);
const char* gpuDecodeName(GpuDecode d);

/// What a brick's payload is.
enum class PayloadKind : std::uint32_t {
    Coded = 0,     ///< a payload of the codec
    Constant = 1,  ///< no payload: every value is the record's min (the grid's too)
    Grid = 2,      ///< no payload: NaN or Inf values; the brick keeps the raw codec (its grid)
};

/// One brick's entry in a payload index (48 bytes on disk).
struct PayloadRecord {
    std::uint64_t offset = 0;  ///< in the pack file
    std::uint32_t length = 0;  ///< bytes (0 unless coded)
    PayloadKind kind = PayloadKind::Coded;
    double maxError = 0;       ///< largest |decoded - grid value| over the brick, apron included
    std::uint64_t hash = 0;    ///< XXH3-64 of the payload's bytes
    float qMin = 0, qStep = 0; ///< q8/q16: value = qMin + q * qStep (in float arithmetic)
};

/// A codec's payloads in a store, as its manifest lists them.
struct PayloadSetInfo {
    GpuCodec codec;
    std::string pack, index;       ///< file names inside the store
    std::uint64_t packBytes = 0;
    std::uint64_t coded = 0, constant = 0, grid = 0;  ///< bricks of each kind
    double maxError = 0;           ///< over every coded brick
};

namespace gpucodec {

/// Encodes @p values (edge^3 floats, x fastest, all finite) into @p out (payloadBytes(edge)
/// bytes) and returns the brick's record (kind Coded, maxError measured by decoding it again).
PayloadRecord encode(const GpuCodec& codec, const float* values, int edge, std::vector<std::uint8_t>& out);

/// Decodes a coded payload into @p values (edge^3 floats) with libzfp or the q formula: the CPU
/// reference of the GLSL decoders. @throw FormatError when @p bytes has the wrong size.
void decode(const GpuCodec& codec, const PayloadRecord& rec, const std::uint8_t* bytes, std::size_t n, int edge,
            float* values, const std::string& what);

/// The payload index: header (magic, version, codec, rate, record count), records, CRC-32 of
/// everything before it.
std::vector<std::uint8_t> encodeIndex(const GpuCodec& codec, const std::vector<PayloadRecord>& records);
/// @throw FormatError naming @p file for a bad magic, version, codec, size or checksum.
std::vector<PayloadRecord> decodeIndex(const std::vector<std::uint8_t>& bytes, const GpuCodec& codec,
                                       const std::string& file);

}  // namespace gpucodec

}  // namespace brickcast
