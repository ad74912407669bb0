// SPDX-License-Identifier: MIT
// The GLSL zfp decoder against libzfp: fields compressed with zfp_compress in fixed-rate mode are
// decoded by ZfpGpuDecoder into an R32F texture and must equal zfp_decompress of the same stream
// bit for bit, at every rate, for whole and partial blocks, several bricks a dispatch at scattered
// word offsets and destinations; texels outside the bricks must keep their prior value.
#include "render/zfp_gpu.h"

#include "core/error.h"
#include "testing/gl_fixture.h"

#include <gtest/gtest.h>
#include <zfp.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace brickcast {
namespace {

using Field = std::vector<float>;

std::uint32_t bitsOf(float f)
{
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

std::string describe(float f)
{
    char s[64];
    std::snprintf(s, sizeof s, "%.9g (0x%08x)", double(f), unsigned(bitsOf(f)));
    return s;
}

struct ZfpStreamDeleter {
    void operator()(zfp_stream* z) const { zfp_stream_close(z); }
};
struct ZfpFieldDeleter {
    void operator()(zfp_field* f) const { zfp_field_free(f); }
};
struct BitStreamDeleter {
    void operator()(bitstream* s) const { stream_close(s); }
};

// A zfp stream over @p words set to fixed rate @p rate for 3D floats, rewound.
std::unique_ptr<zfp_stream, ZfpStreamDeleter> fixedRateStream(
    std::vector<std::uint32_t>& words, unsigned rate,
    std::unique_ptr<bitstream, BitStreamDeleter>& bits)
{
    std::unique_ptr<zfp_stream, ZfpStreamDeleter> z(zfp_stream_open(nullptr));
    zfp_stream_set_rate(z.get(), rate, zfp_type_float, 3, zfp_false);
    bits.reset(stream_open(words.data(), words.size() * sizeof(std::uint32_t)));
    zfp_stream_set_bit_stream(z.get(), bits.get());
    zfp_stream_rewind(z.get());
    return z;
}

// The fixed-rate payload of an edge^3 field, as 32-bit words (a whole number of zfp's 64-bit
// words).
std::vector<std::uint32_t> compress(Field field, int edge, unsigned rate)
{
    std::unique_ptr<zfp_field, ZfpFieldDeleter> f(zfp_field_3d(
        field.data(), zfp_type_float, std::size_t(edge), std::size_t(edge), std::size_t(edge)));
    std::unique_ptr<zfp_stream, ZfpStreamDeleter> sizing(zfp_stream_open(nullptr));
    zfp_stream_set_rate(sizing.get(), rate, zfp_type_float, 3, zfp_false);
    std::vector<std::uint32_t> words((zfp_stream_maximum_size(sizing.get(), f.get()) + 7) / 8 * 2);
    std::unique_ptr<bitstream, BitStreamDeleter> bits;
    auto z = fixedRateStream(words, rate, bits);
    std::size_t bytes = zfp_compress(z.get(), f.get());
    EXPECT_GT(bytes, 0u);
    EXPECT_EQ(bytes % 8, 0u);
    words.resize(bytes / 4);
    return words;
}

Field decompress(std::vector<std::uint32_t> words, int edge, unsigned rate)
{
    Field out(std::size_t(edge) * edge * edge);
    std::unique_ptr<zfp_field, ZfpFieldDeleter> f(zfp_field_3d(
        out.data(), zfp_type_float, std::size_t(edge), std::size_t(edge), std::size_t(edge)));
    std::unique_ptr<bitstream, BitStreamDeleter> bits;
    auto z = fixedRateStream(words, rate, bits);
    EXPECT_GT(zfp_decompress(z.get(), f.get()), 0u);
    return out;
}

Field makeField(int edge, const std::function<float(int, int, int)>& value)
{
    Field f(std::size_t(edge) * edge * edge);
    for (int z = 0; z < edge; ++z)
        for (int y = 0; y < edge; ++y)
            for (int x = 0; x < edge; ++x)
                f[std::size_t(x + edge * (y + edge * z))] = value(x, y, z);
    return f;
}

Field smoothField(int edge)
{
    return makeField(edge, [](int x, int y, int z) {
        return float(std::sin(0.31 * x) * std::cos(0.23 * y) + 0.5 * std::sin(0.17 * z + 0.1 * x) +
                     0.01 * y);
    });
}

// Uniform in [-1, 1], or with random exponents over [-30, 30] when @p wide.
Field randomField(int edge, std::uint32_t seed, bool wide)
{
    std::mt19937 rng(seed);
    return makeField(edge, [&](int, int, int) {
        double u = double(rng()) / 4294967295.0 * 2 - 1;
        if (!wide) return float(u);
        return float(std::ldexp(u, int(rng() % 61) - 30));
    });
}

// Each 4^3 block (of the block grid, x fastest) is one of these kinds, in turn. libzfp's encoder
// scales a block by 2^(30 - emax) in float, which overflows for emax < -97 (max |v| < 2^-98):
// (int)(inf * v) makes every coefficient INT_MIN, and the block decodes to -2^(emax + 1)
// throughout, or to -0.0 for emax < -119, where the decoder's scale 2^(emax - 30) underflows to
// zero.
Field specialBlocksField(int edge)
{
    const int nb = (edge + 3) / 4;
    const std::vector<std::function<float(int, std::uint32_t)>> kinds = {
        [](int, std::uint32_t) { return 0.0f; },
        [](int i, std::uint32_t) { return 1e-30f * float(1 + i % 7); },  // emax -96
        // emax -97: the decoder's scale 2^-127 is subnormal and so are the small values' results
        [](int i, std::uint32_t) {
            return i == 0 ? std::ldexp(1.5f, -98) : std::ldexp(float(i % 9) - 4, -122);
        },
        [](int i, std::uint32_t) { return (i % 2 ? -1e-35f : 1e-35f) * float(1 + i % 5); },  // -113
        [](int i, std::uint32_t) { return std::ldexp(1.0f + float(i) / 64, -120); },   // emax -119
        [](int, std::uint32_t r) { return std::ldexp(float(r % 1000) - 500, -105); },  // emax -96
        [](int i, std::uint32_t) { return std::ldexp(float(i), -140); },  // subnormal inputs
        [](int i, std::uint32_t) { return 1e30f * float(1 + i % 3); },
        [](int i, std::uint32_t) { return i % 3 ? -3e38f : 2.5e38f; },  // emax 128
        [](int i, std::uint32_t r) { return (i % 2 ? -1.0f : 1.0f) * float(r % 977) / 3; },
        [](int i, std::uint32_t) { return i == 37 ? -7.25f : 0.0f; },  // one nonzero value
        [](int i, std::uint32_t) { return i == 0 ? 1e-3f : 1e3f * float(i % 2 ? 1 : -1); },
    };
    std::mt19937 rng(7);
    return makeField(edge, [&](int x, int y, int z) {
        int block = x / 4 + nb * (y / 4 + nb * (z / 4));
        int inBlock = x % 4 + 4 * (y % 4) + 16 * (z % 4);
        return kinds[std::size_t(block) % kinds.size()](inBlock, rng());
    });
}

// A payload of random bits that is still a fixed-rate stream of an edge^3 field: every block but
// one in 16 has its nonzero bit set and an exponent byte cycling over [eLo, eHi]; the coefficient
// bits are random with ones at density 1/2, or 1/8 when @p sparse (smaller integers: with low
// exponents, subnormal values). libzfp's encoder does not make these; its decoder takes any.
std::vector<std::uint32_t> arbitraryPayload(int edge, unsigned rate, std::uint32_t seed,
                                            bool sparse, unsigned eLo, unsigned eHi)
{
    const std::size_t nb = std::size_t(edge + 3) / 4, blocks = nb * nb * nb, maxBits = 64 * rate;
    std::vector<std::uint32_t> words((blocks * maxBits + 63) / 64 * 2);
    std::mt19937 rng(seed);
    for (auto& w : words) w = sparse ? rng() & rng() & rng() : rng();
    auto setBits = [&](std::size_t pos, unsigned n, unsigned v) {
        for (unsigned i = 0; i < n; ++i, ++pos) {
            std::uint32_t bit = 1u << (pos % 32);
            words[pos / 32] = (v >> i) & 1u ? words[pos / 32] | bit : words[pos / 32] & ~bit;
        }
    };
    for (std::size_t b = 0; b < blocks; ++b) {
        setBits(b * maxBits, 1, b % 16 != 5);
        setBits(b * maxBits + 1, 8, eLo + unsigned(b % (eHi - eLo + 1)));
    }
    return words;
}

struct Brick {
    const char* name;
    std::function<std::vector<std::uint32_t>(unsigned rate)> payload;
};

Brick fieldBrick(const char* name, Field field, int edge)
{
    return {name, [field = std::move(field), edge](unsigned rate) {
                return compress(field, edge, rate);
            }};
}

// Decodes @p bricks (all of edge @p edge) at @p rate in one dispatch and compares the whole
// image with libzfp's decompression placed at the same destinations, bit for bit.
void expectGpuEqualsLibzfp(const std::vector<Brick>& bricks, int edge, unsigned rate,
                           ZfpGpuDecoder& decoder)
{
    SCOPED_TRACE("rate " + std::to_string(rate) + ", edge " + std::to_string(edge));
    // Payloads in reverse order with odd gaps of junk between them; destinations on a 2x2 grid
    // of brick slots, each off its slot's corner, in a texture pre-filled with a sentinel.
    const int w = 2 * edge + 4, h = 2 * edge + 4, d = edge + 5;
    const float sentinel = -12345.5f;
    std::vector<std::uint32_t> words(3, 0xdeadbeefu);
    std::vector<ZfpGpuDecoder::Job> jobs(bricks.size());
    std::vector<float> expected(std::size_t(w) * h * d, sentinel);
    ASSERT_LE(bricks.size(), 4u);  // the 2x2 grid of slots
    for (std::size_t b = bricks.size(); b-- > 0;) {
        std::vector<std::uint32_t> payload = bricks[b].payload(rate);
        Field cpu = decompress(payload, edge, rate);
        std::uint32_t x0 = std::uint32_t((b % 2) * (edge + 2) + b % 3);
        std::uint32_t y0 = std::uint32_t((b / 2 % 2) * (edge + 2) + (b + 1) % 2);
        std::uint32_t z0 = std::uint32_t(b % 5);
        ASSERT_LE(int(z0) + edge, d);
        jobs[b] = {std::uint32_t(words.size()), x0, y0, z0};
        words.insert(words.end(), payload.begin(), payload.end());
        words.insert(words.end(), 1 + 2 * b, 0xdeadbeefu);
        for (int z = 0; z < edge; ++z)
            for (int y = 0; y < edge; ++y)
                for (int x = 0; x < edge; ++x)
                    expected[x0 + x + std::size_t(w) * (y0 + y + std::size_t(h) * (z0 + z))] =
                        cpu[std::size_t(x + edge * (y + edge * z))];
    }

    std::vector<float> initial(expected.size(), sentinel);
    gl::Texture3D image = gl::Texture3D::create(GL_R32F, w, h, d, GL_RED, GL_FLOAT, initial.data());
    gl::Buffer wordsBuffer = gl::Buffer::create(words.size() * 4, words.data());
    decoder.decode(wordsBuffer.name(), image.name(), jobs, rate, edge);
    std::vector<float> got(expected.size());
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glGetTextureImage(image.name(), 0, GL_RED, GL_FLOAT, GLsizei(got.size() * 4), got.data());
    gl::checkErrors("zfp test read back");

    for (std::size_t i = 0; i < got.size(); ++i) {
        if (bitsOf(got[i]) == bitsOf(expected[i])) continue;
        int x = int(i % std::size_t(w)), y = int(i / std::size_t(w) % std::size_t(h));
        int z = int(i / (std::size_t(w) * h));
        std::string where = "texel (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                            std::to_string(z) + ")";
        for (std::size_t b = 0; b < bricks.size(); ++b) {
            int bx = x - int(jobs[b][1]), by = y - int(jobs[b][2]), bz = z - int(jobs[b][3]);
            if (bx >= 0 && by >= 0 && bz >= 0 && bx < edge && by < edge && bz < edge)
                where +=
                    ", brick " + std::string(bricks[b].name) + " voxel (" + std::to_string(bx) +
                    ", " + std::to_string(by) + ", " + std::to_string(bz) + ") block " +
                    std::to_string(bx / 4 + (edge + 3) / 4 * (by / 4 + (edge + 3) / 4 * (bz / 4)));
        }
        std::size_t mismatches = 0;
        for (std::size_t j = i; j < got.size(); ++j)
            mismatches += bitsOf(got[j]) != bitsOf(expected[j]);
        FAIL() << "first mismatch at " << where << ": GPU " << describe(got[i]) << ", libzfp "
               << describe(expected[i]) << " (" << mismatches << " of " << got.size()
               << " texels differ)";
    }
}

const std::vector<unsigned>& rates()
{
    static const std::vector<unsigned> r = [] {
        std::vector<unsigned> v;
        for (unsigned i = 1; i <= 24; ++i) v.push_back(i);
        v.push_back(32);
        return v;
    }();
    return r;
}

TEST(ZfpGpuDecoder, EqualsLibzfpOnSmoothAndRandomFieldsAtEveryRate)
{
    BC_REQUIRE_GL();
    ZfpGpuDecoder decoder;
    for (int edge : {36, 34}) {
        std::vector<Brick> bricks = {
            fieldBrick("smooth", smoothField(edge), edge),
            fieldBrick("random", randomField(edge, 1, false), edge),
            fieldBrick("random wide exponents", randomField(edge, 2, true), edge)};
        for (unsigned rate : rates()) {
            expectGpuEqualsLibzfp(bricks, edge, rate, decoder);
            if (HasFatalFailure()) return;
        }
    }
}

TEST(ZfpGpuDecoder, EqualsLibzfpOnZeroTinyHugeAndSparseBlocksAtEveryRate)
{
    BC_REQUIRE_GL();
    ZfpGpuDecoder decoder;
    for (int edge : {36, 34}) {
        std::vector<Brick> bricks = {
            fieldBrick("special blocks", specialBlocksField(edge), edge),
            fieldBrick("all zero", Field(std::size_t(edge) * edge * edge, 0.0f), edge)};
        for (unsigned rate : rates()) {
            expectGpuEqualsLibzfp(bricks, edge, rate, decoder);
            if (HasFatalFailure()) return;
        }
    }
}

// Streams no encoder makes reach every path of the final scaling: subnormal and zero scale
// factors (emax < -96), subnormal results, overflow to infinity (emax up to 128).
TEST(ZfpGpuDecoder, EqualsLibzfpOnArbitraryStreamsAtEveryRate)
{
    BC_REQUIRE_GL();
    ZfpGpuDecoder decoder;
    for (int edge : {36, 34}) {
        auto stream = [edge](const char* name, std::uint32_t seed, bool sparse, unsigned eLo,
                             unsigned eHi) {
            return Brick{name, [=](unsigned rate) {
                             return arbitraryPayload(edge, rate, seed, sparse, eLo, eHi);
                         }};
        };
        std::vector<Brick> bricks = {stream("every exponent", 11, false, 0, 255),
                                     stream("tiny exponents", 12, false, 0, 40),
                                     stream("tiny exponents, sparse bits", 13, true, 0, 40),
                                     stream("huge exponents, sparse bits", 14, true, 200, 255)};
        for (unsigned rate : rates()) {
            expectGpuEqualsLibzfp(bricks, edge, rate, decoder);
            if (HasFatalFailure()) return;
        }
    }
}

// libzfp's own behaviour the decoder reproduces: a block of zeros, even -0.0, decodes to +0.0.
TEST(ZfpLibzfp, NegativeZeroBlocksDecodeToPositiveZero)
{
    Field cpu = decompress(compress(Field(64, -0.0f), 4, 8), 4, 8);
    for (float v : cpu) EXPECT_EQ(bitsOf(v), 0u);
}

TEST(ZfpGpuDecoder, RejectsBadRateAndEdge)
{
    BC_REQUIRE_GL();
    ZfpGpuDecoder decoder;
    EXPECT_THROW(decoder.decode(0, 0, {{0, 0, 0, 0}}, 0, 32), ValueError);
    EXPECT_THROW(decoder.decode(0, 0, {{0, 0, 0, 0}}, 65, 32), ValueError);
    EXPECT_THROW(decoder.decode(0, 0, {{0, 0, 0, 0}}, 8, 0), ValueError);
}

}  // namespace
}  // namespace brickcast
