// SPDX-License-Identifier: MIT
// Brick stores: round trips, aprons, the pyramid filter, constant bricks, odd sizes, codecs,
// atomic output and corrupt stores.
#include "store/brick_store.h"

#include "sources/generators.h"
#include "sources/slice_source.h"
#include "store/store_layout.h"
#include "store/vdb_grid_decoder.h"
#include "core/error.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/scratch_dir.h"

#include <openvdb/openvdb.h>

#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>
#include <tuple>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

class StoreTest : public testing::ScratchDirTest {
protected:
    std::unique_ptr<BrickStore> convert(const Volume& v, const std::string& name, ConvertOptions opt = {})
    {
        opt.progress = false;
        auto src = volumeSource(v);
        convertToStore(*src, path(name), opt);
        return BrickStore::open(path(name));
    }
    /// Every brick of @p s, in the order of its records.
    static std::vector<std::vector<float>> readAll(const BrickStore& s)
    {
        std::vector<std::vector<float>> all;
        for (const BrickRecord& r : s.records()) all.push_back(s.read(r).values);
        return all;
    }
};

/// The dense level rebuilt from a store's bricks (each voxel from the brick that owns it).
Volume denseLevel(const BrickStore& s, int level)
{
    const StoreInfo& info = s.info();
    const LevelInfo& l = info.levels[std::size_t(level)];
    Volume out(l.dims, ValueType::F32);
    const int b = info.brickSize, a = info.apron, e = info.edge();
    for (std::uint32_t bz = 0; bz < l.bricks[2]; ++bz)
        for (std::uint32_t by = 0; by < l.bricks[1]; ++by)
            for (std::uint32_t bx = 0; bx < l.bricks[0]; ++bx) {
                BrickData d = s.read(*s.record(level, {bx, by, bz}));
                for (int k = 0; k < b; ++k)
                    for (int j = 0; j < b; ++j)
                        for (int i = 0; i < b; ++i) {
                            std::size_t x = bx * b + i, y = by * b + j, z = bz * b + k;
                            if (x >= l.dims.x || y >= l.dims.y || z >= l.dims.z) continue;
                            out.set(x, y, z, d.values[(std::size_t(k + a) * e + (j + a)) * e + (i + a)]);
                        }
            }
    return out;
}

void expectBitExact(const Volume& a, const Volume& b)
{
    ASSERT_EQ(a.dims(), b.dims());
    for (std::size_t i = 0; i < a.voxelCount(); ++i) {
        float x = float(a.value(i)), y = float(b.value(i));
        ASSERT_EQ(std::memcmp(&x, &y, 4), 0) << "voxel " << i << ": " << x << " vs " << y;
    }
}

TEST_F(StoreTest, LosslessRoundTripIsBitExactForEveryCodecAndType)
{
    for (ValueType t : {ValueType::U8, ValueType::U16, ValueType::F32})
        for (Codec c : {Codec::Blosc, Codec::Zip, Codec::None}) {
            Volume v = generateVolume("ct-solid", {37, 21, 19}, t);
            ConvertOptions opt;
            opt.brickSize = 8;
            opt.codec = c;
            std::string name = std::string(valueTypeName(t)) + codecName(c);
            auto s = convert(v, name, opt);
            expectBitExact(v, denseLevel(*s, 0));
            EXPECT_EQ(s->info().type, t);
            EXPECT_EQ(s->info().codec, c);
        }
}

TEST_F(StoreTest, NonFiniteVoxelsRoundTripBitExactly)
{
    Volume v = generateVolume("marschner-lobb", {20, 20, 20}, ValueType::F32);
    v.set(3, 4, 5, std::nan(""));
    v.set(9, 9, 9, INFINITY);
    v.set(19, 0, 7, -INFINITY);
    ConvertOptions opt;
    opt.brickSize = 8;
    auto s = convert(v, "nan", opt);
    expectBitExact(v, denseLevel(*s, 0));
    EXPECT_EQ(s->info().nonFinite, 3u);
    std::size_t flagged = 0;
    for (const BrickRecord& r : s->records()) flagged += (r.flags & BrickRecord::kNonFinite) ? 1 : 0;
    EXPECT_GT(flagged, 0u);
}

/// Two stores of one volume hold the same bricks: the same records (but for where each brick
/// lies) and, brick by brick, the same values bit for bit, apron included.
void expectSameBricks(const BrickStore& a, const BrickStore& b)
{
    ASSERT_EQ(a.records().size(), b.records().size());
    ASSERT_EQ(a.info().levels.size(), b.info().levels.size());
    for (std::size_t i = 0; i < a.records().size(); ++i) {
        const BrickRecord &ra = a.records()[i], &rb = b.records()[i];
        ASSERT_EQ(std::tie(ra.level, ra.coord, ra.flags, ra.crc),
                  std::tie(rb.level, rb.coord, rb.flags, rb.crc))
            << brickName(ra);
        EXPECT_EQ(std::memcmp(&ra.min, &rb.min, sizeof ra.min), 0) << brickName(ra);
        EXPECT_EQ(std::memcmp(&ra.max, &rb.max, sizeof ra.max), 0) << brickName(ra);
        const std::vector<float> va = a.read(ra).values, vb = b.read(rb).values;
        ASSERT_EQ(va.size(), vb.size());
        ASSERT_EQ(std::memcmp(va.data(), vb.data(), va.size() * sizeof(float)), 0) << brickName(ra);
    }
}

/// A source that reads whole slices in order only (as the compressed file formats do).
class SlicesOnly final : public SliceSource {
public:
    explicit SlicesOnly(const Volume& v) : mInner(volumeSource(v)) {}
    Dims dims() const override { return mInner->dims(); }
    ValueType type() const override { return mInner->type(); }
    std::string description() const override { return "slices only"; }
    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        EXPECT_EQ(z0, mNext) << "slabs out of order";
        mNext = z0 + count;
        mInner->readSlab(z0, count, out);
    }

private:
    std::unique_ptr<SliceSource> mInner;
    std::size_t mNext = 0;
};

TEST_F(StoreTest, BandsOfBrickRowsGiveTheStoreWholeSlicesGive)
{
    // A memory budget smaller than one brick row cuts every level into bands of one brick row
    // (read with their apron rows, each over all z); the pyramid's 2x2x2 blocks and the aprons
    // across band edges must come out as they do from whole slices. Odd and prime sizes, both
    // aprons, u16 and f32 with non-finite voxels, a source that reads rows and one that reads
    // whole slices only (copied to a temporary file first).
    for (int apron : {1, 2})
        for (ValueType t : {ValueType::U16, ValueType::F32}) {
            Volume v = generateVolume("marschner-lobb", {45, 77, 23}, t);
            if (t == ValueType::F32) {
                v.set(3, 8, 5, std::nan(""));  // in band 1's own rows, and band 0's apron
                v.set(44, 76, 22, INFINITY);   // the last voxel
                v.set(0, 7, 0, -INFINITY);     // band 0's last own row
            }
            ConvertOptions opt;
            opt.brickSize = 8;
            opt.apron = apron;
            opt.progress = false;
            const std::string name = "w" + std::to_string(apron) + valueTypeName(t);
            auto whole = volumeSource(v);
            const ConvertReport wr = convertToStore(*whole, path(name), opt);
            for (std::size_t k = 0; k < wr.bands.size(); ++k) EXPECT_EQ(wr.bands[k], 1u);
            opt.memoryBudget = 1;
            for (bool rows : {true, false}) {
                SCOPED_TRACE(name + (rows ? " rows" : " slices only"));
                std::unique_ptr<SliceSource> src =
                    rows ? volumeSource(v) : std::make_unique<SlicesOnly>(v);
                const std::string banded = name + (rows ? "-rows" : "-slices");
                const ConvertReport br = convertToStore(*src, path(banded), opt);
                ASSERT_EQ(br.bands.size(), wr.info.levels.size());
                for (std::size_t k = 0; k < br.bands.size(); ++k)
                    EXPECT_EQ(br.bands[k], wr.info.levels[k].bricks[1]) << "level " << k;
                EXPECT_EQ(br.sourceCopied, !rows);
                EXPECT_EQ(br.info.valueMin, wr.info.valueMin);
                EXPECT_EQ(br.info.valueMax, wr.info.valueMax);
                EXPECT_EQ(br.info.nonFinite, wr.info.nonFinite);
                EXPECT_EQ(br.info.nonFinite, t == ValueType::F32 ? 3u : 0u);
                expectSameBricks(*BrickStore::open(path(name)), *BrickStore::open(path(banded)));
                // The temporary level files are gone: the store holds its bricks, index,
                // manifest and the levels' differences only.
                for (const auto& e : fs::directory_iterator(path(banded))) {
                    const std::string f = e.path().filename().string();
                    EXPECT_TRUE(f == store::kManifest || f == store::kIndex || f == store::kLodErrors ||
                                f.rfind("bricks-", 0) == 0)
                        << f;
                }
            }
        }
}

TEST_F(StoreTest, RawSourcesReadBandsOfRows)
{
    // A raw file is read band by band where it does not fit (its rows are where the band's
    // rows are), big-endian i16 here, and gives the store whole slices give.
    const Dims d{19, 40, 9};
    std::vector<std::int16_t> values(d.x * d.y * d.z);
    for (std::size_t i = 0; i < values.size(); ++i)
        values[i] = std::int16_t(int(i * 7919 % 65536) - 32768);
    std::string bytes(values.size() * 2, '\0');
    for (std::size_t i = 0; i < values.size(); ++i) {
        const auto u = std::uint16_t(values[i]);
        bytes[2 * i] = char(u >> 8);
        bytes[2 * i + 1] = char(u & 0xff);
    }
    const std::string file = path("v.raw");
    std::ofstream(file, std::ios::binary) << "HDR" << bytes;
    RawSpec spec;
    spec.path = file;
    spec.dims = d;
    spec.type = RawType::I16;
    spec.endian = Endian::Big;
    spec.offset = 3;
    ConvertOptions opt;
    opt.brickSize = 4;
    opt.progress = false;
    auto whole = openRawSource(spec);
    EXPECT_TRUE(whole->readsRows());
    convertToStore(*whole, path("whole"), opt);
    opt.memoryBudget = 1;
    auto banded = openRawSource(spec);
    const ConvertReport r = convertToStore(*banded, path("banded"), opt);
    EXPECT_EQ(r.bands[0], 10u);
    EXPECT_FALSE(r.sourceCopied);
    auto a = BrickStore::open(path("whole")), b = BrickStore::open(path("banded"));
    expectSameBricks(*a, *b);
    const Volume level0 = denseLevel(*b, 0);
    for (std::size_t i = 0; i < values.size(); ++i)
        ASSERT_EQ(float(level0.value(i)), float(values[i])) << "voxel " << i;
}

TEST_F(StoreTest, ZipIsReallyUsedForTheBrickGrids)
{
    // OpenVDB drops zip for fog volumes and level sets; bricks are GRID_UNKNOWN so it is kept.
    Volume v = generateVolume("marschner-lobb", {16, 16, 16}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.codec = Codec::Zip;
    auto s = convert(v, "zip", opt);
    openvdb::io::File f((fs::path(s->path()) / s->info().files[0]).string());
    f.open();
    auto meta = f.readGridMetadata(store::gridName(s->records()[0]));
    EXPECT_EQ(meta->metaValue<std::string>("file_compression"), "zip + active values");
}

TEST_F(StoreTest, LossyCodecsStayWithinTheirStatedBounds)
{
    Volume v = generateVolume("mixing-layer", {40, 13, 27}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.quantize = 1e-3;
    Volume q = denseLevel(*convert(v, "quant", opt), 0);
    opt.quantize = 0;
    opt.half = true;
    Volume h = denseLevel(*convert(v, "half", opt), 0);
    for (std::size_t i = 0; i < v.voxelCount(); ++i) {
        double x = v.value(i);
        // Quantised: |error| <= eps, plus the float rounding of the reconstruction (half an ulp).
        EXPECT_LE(std::fabs(q.value(i) - x), 1e-3 + 0.5 * std::ldexp(1.0, std::ilogb(std::fabs(x) + 1e-30) - 23));
        // Half: round to nearest with an 11-bit significand, relative error <= 2^-11 (values here
        // are in [0, 1], all above the half subnormal range or exactly 0).
        EXPECT_LE(std::fabs(h.value(i) - x), std::ldexp(1.0, -11) * std::fabs(x) + std::ldexp(1.0, -25));
    }
    // Below half's normal range (2^-14) the error is at most half the subnormal step, 2^-25; a
    // value that would round beyond 65504 is refused rather than stored as an infinity.
    Volume small({8, 8, 8}, ValueType::F32);
    for (std::size_t i = 0; i < small.voxelCount(); ++i) small.set(i, 3e-8 * double(i + 1) / 7);
    Volume hs = denseLevel(*convert(small, "half-small", opt), 0);
    for (std::size_t i = 0; i < small.voxelCount(); ++i)
        EXPECT_LE(std::fabs(hs.value(i) - small.value(i)), std::ldexp(1.0, -25)) << small.value(i);
    Volume big = small;
    big.set(3, 4, 5, 65520.0f);  // the first value that rounds to half infinity
    try {
        convert(big, "half-big", opt);
        ADD_FAILURE() << "65520 was stored as half";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("beyond the 65504"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(path("half-big")));
    big.set(3, 4, 5, 65519.0f);  // rounds down to 65504
    EXPECT_NO_THROW(convert(big, "half-edge", opt));
}

TEST_F(StoreTest, ApronMakesTrilinearInsideABrickEqualTheDenseVolume)
{
    Volume v = generateVolume("marschner-lobb", {23, 17, 12}, ValueType::F32);
    for (int apron : {1, 2}) {
        ConvertOptions opt;
        opt.brickSize = 8;
        opt.apron = apron;
        auto s = convert(v, "apron" + std::to_string(apron), opt);
        const int b = 8, e = s->info().edge();
        // Dense clamp-to-edge trilinear at continuous voxel coordinate u (voxel centres at integers).
        auto dense = [&](double ux, double uy, double uz) {
            double u[3] = {ux, uy, uz};
            std::size_t n[3] = {v.dims().x, v.dims().y, v.dims().z};
            long long i0[3], i1[3];
            double w[3];
            for (int a = 0; a < 3; ++a) {
                double f = std::floor(u[a]);
                w[a] = u[a] - f;
                i0[a] = std::clamp((long long)f, 0LL, (long long)n[a] - 1);
                i1[a] = std::clamp((long long)f + 1, 0LL, (long long)n[a] - 1);
            }
            double r = 0;
            for (int c = 0; c < 8; ++c) {
                double wt = ((c & 1) ? w[0] : 1 - w[0]) * ((c & 2) ? w[1] : 1 - w[1]) * ((c & 4) ? w[2] : 1 - w[2]);
                r += wt * v.value(std::size_t((c & 1) ? i1[0] : i0[0]), std::size_t((c & 2) ? i1[1] : i0[1]),
                                  std::size_t((c & 4) ? i1[2] : i0[2]));
            }
            return r;
        };
        // Trilinear within a brick's own values (no clamping needed: the apron covers it).
        auto inBrick = [&](const BrickData& d, double lx, double ly, double lz) {
            double u[3] = {lx, ly, lz};
            int i0[3];
            double w[3];
            for (int a = 0; a < 3; ++a) {
                i0[a] = int(std::floor(u[a]));
                w[a] = u[a] - i0[a];
                EXPECT_GE(i0[a], 0);
                EXPECT_LT(i0[a] + 1, e);
            }
            double r = 0;
            for (int c = 0; c < 8; ++c) {
                double wt = ((c & 1) ? w[0] : 1 - w[0]) * ((c & 2) ? w[1] : 1 - w[1]) * ((c & 4) ? w[2] : 1 - w[2]);
                int x = i0[0] + (c & 1), y = i0[1] + ((c >> 1) & 1), z = i0[2] + ((c >> 2) & 1);
                r += wt * d.values[(std::size_t(z) * e + y) * e + x];
            }
            return r;
        };
        // Sample every brick over its own region, widened by half a voxel beyond its edges (where a
        // renderer switches bricks) and including positions outside the volume at its borders.
        for (const BrickRecord& r : s->records()) {
            if (r.level != 0) continue;
            BrickData d = s->read(r);
            for (double lz = -0.5; lz <= b - 0.5 + 1e-9; lz += 0.75)
                for (double ly = -0.5; ly <= b - 0.5 + 1e-9; ly += 0.75)
                    for (double lx = -0.5; lx <= b - 0.5 + 1e-9; lx += 0.75) {
                        double ux = r.coord[0] * b + lx, uy = r.coord[1] * b + ly, uz = r.coord[2] * b + lz;
                        double got = inBrick(d, lx + apron, ly + apron, lz + apron);
                        ASSERT_NEAR(got, dense(ux, uy, uz), 1e-6) << brickName(r) << " at " << ux << "," << uy << "," << uz;
                    }
        }
    }
}

TEST_F(StoreTest, PyramidFollowsTheBoxFilterWithOddSizes)
{
    Volume v = generateVolume("ramp", {7, 5, 3}, ValueType::F32);
    for (std::size_t i = 0; i < v.voxelCount(); ++i) v.set(i, double((i * 7919) % 101));
    ConvertOptions opt;
    opt.brickSize = 4;
    auto s = convert(v, "pyr", opt);
    ASSERT_EQ(s->info().levels.size(), 2u);  // 7x5x3 -> 4x3x2 fits one 4^3 brick
    EXPECT_EQ(s->info().levels[1].dims, (Dims{4, 3, 2}));
    Volume l1 = denseLevel(*s, 1);
    for (std::size_t k = 0; k < 2; ++k)
        for (std::size_t j = 0; j < 3; ++j)
            for (std::size_t i = 0; i < 4; ++i) {
                double sum = 0;
                for (int c = 0; c < 8; ++c)
                    sum += v.value(std::min(2 * i + (c & 1), std::size_t(6)), std::min(2 * j + ((c >> 1) & 1), std::size_t(4)),
                                   std::min(2 * k + ((c >> 2) & 1), std::size_t(2)));
                EXPECT_FLOAT_EQ(float(l1.value(i, j, k)), float(sum / 8)) << i << "," << j << "," << k;
            }
    // Integer stores round the mean to nearest, ties to even: 0 1 2 3 4 -> 0.5 2.5 4 -> 0 2 4.
    Volume bigger(Dims{5, 1, 1}, ValueType::U8);
    for (std::size_t i = 0; i < 5; ++i) bigger.set(i, double(i));
    auto su = convert(bigger, "pyr_u8", opt);
    Volume ul1 = denseLevel(*su, 1);
    EXPECT_EQ(ul1.value(0), 0.0);
    EXPECT_EQ(ul1.value(1), 2.0);
    EXPECT_EQ(ul1.value(2), 4.0);
}

/// Level @p v's trilinear reconstruction at level voxel coordinate @p u, clamped to its outermost
/// voxel centres (as the renderers read it).
double trilinearAt(const Volume& v, const double u[3])
{
    const Dims& d = v.dims();
    const std::size_t n[3] = {d.x, d.y, d.z};
    std::size_t i0[3], i1[3];
    double w[3];
    for (int a = 0; a < 3; ++a) {
        const double c = std::clamp(u[a], 0.0, double(n[a] - 1));
        i0[a] = std::size_t(std::floor(c));
        i1[a] = std::min(i0[a] + 1, n[a] - 1);
        w[a] = c - double(i0[a]);
    }
    double sum = 0;
    for (int c = 0; c < 8; ++c) {
        double wc = 1;
        std::size_t at[3];
        for (int a = 0; a < 3; ++a) {
            const bool hi = (c >> a) & 1;
            at[a] = hi ? i1[a] : i0[a];
            wc *= hi ? w[a] : 1 - w[a];
        }
        sum += wc * v.value(at[0], at[1], at[2]);
    }
    return sum;
}

TEST_F(StoreTest, TheLevelsDifferencesFromLevelZeroAreRecordedExactlyForARamp)
{
    // A ramp f(i) = (i + 1/2) / n along x is reproduced exactly by averaging and by trilinear
    // reconstruction, but for the clamping at the faces: level L's outermost voxel centre lies
    // (2^L - 1) / 2 level-0 voxels inside the volume, so within a face's bricks the levels differ
    // from level 0 by (2^L - 1) / (2n), and elsewhere not at all.
    const std::size_t n = 64;
    ConvertOptions opt;
    opt.brickSize = 8;
    auto s = convert(generateVolume("ramp", {n, 16, 16}, ValueType::F32), "ramp", opt);
    ASSERT_TRUE(s->info().lodError.has_value());
    const std::vector<float>& eps = s->lodErrors();
    ASSERT_EQ(eps.size(), s->records().size());
    ASSERT_EQ(s->info().levels.size(), 4u);  // 64 -> 32 -> 16 -> 8 along x
    for (std::size_t r = 0; r < eps.size(); ++r) {
        const BrickRecord& rec = s->records()[r];
        const LevelInfo& l = s->info().levels[rec.level];
        const bool face = rec.coord[0] == 0 || rec.coord[0] + 1 == l.bricks[0];
        const double want = rec.level > 0 && face ? (std::ldexp(1.0, int(rec.level)) - 1) / (2.0 * n) : 0.0;
        // Float values: each level's mean is rounded to float once (2^-24 of values below 1).
        EXPECT_NEAR(eps[r], want, 1e-6) << brickName(rec);
        EXPECT_GE(double(eps[r]), want - 1e-7) << brickName(rec);
    }
    for (std::size_t l = 1; l < 4; ++l)
        EXPECT_NEAR(s->info().lodError->levelMax[l], (std::ldexp(1.0, int(l)) - 1) / (2.0 * n), 1e-6);
}

TEST_F(StoreTest, NoPointOfACoarserLevelLiesFurtherFromLevelZeroThanItsBrickRecords)
{
    // Random values, odd sizes (partial bricks, a missing partner in the averages), apron 1:
    // |level L - level 0| at every point of the half-voxel grid of the volume's box (it holds
    // every level's voxel centres, where the differences take their extremes) and at random
    // points, against the bound of the level-L brick owning the point. Level 1's bound is the
    // largest difference itself, so each level-1 brick's is reached on the grid.
    Volume v = generateVolume("ramp", {21, 13, 11}, ValueType::F32);
    std::uint64_t x = 88172645463325252ull;
    auto next = [&x] {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        return x;
    };
    for (std::size_t i = 0; i < v.voxelCount(); ++i) v.set(i, double(next() % 1000) / 1000.0);
    ConvertOptions opt;
    opt.brickSize = 4;
    auto s = convert(v, "rand", opt);
    const StoreInfo& info = s->info();
    ASSERT_GE(info.levels.size(), 3u);
    std::vector<Volume> levels;
    for (std::size_t l = 0; l < info.levels.size(); ++l) levels.push_back(denseLevel(*s, int(l)));
    const double dims[3] = {double(info.dims.x), double(info.dims.y), double(info.dims.z)};
    std::vector<double> reached(s->records().size(), 0.0);
    auto check = [&](const double p0[3]) {
        const double v0 = trilinearAt(levels[0], p0);
        for (std::size_t l = 1; l < levels.size(); ++l) {
            const LevelInfo& li = info.levels[l];
            const std::size_t n[3] = {li.dims.x, li.dims.y, li.dims.z};
            double u[3];
            std::array<std::uint32_t, 3> b{};
            for (int a = 0; a < 3; ++a) {
                u[a] = (p0[a] + 0.5) / std::ldexp(1.0, int(l)) - 0.5;
                const long owner = std::clamp(long(std::floor(u[a] + 0.5)), 0L, long(n[a]) - 1);
                b[std::size_t(a)] = std::uint32_t(owner / info.brickSize);
            }
            const std::size_t r = li.firstRecord + b[0] + li.bricks[0] * (b[1] + std::size_t(li.bricks[1]) * b[2]);
            const double d = std::abs(trilinearAt(levels[l], u) - v0);
            ASSERT_LE(d, s->lodErrors()[r] + 1e-6)
                << "level " << l << " brick " << brickName(s->records()[r]) << " at " << p0[0] << ", " << p0[1] << ", " << p0[2];
            reached[r] = std::max(reached[r], d);
        }
    };
    for (double z = -0.5; z <= dims[2] - 0.5; z += 0.5)
        for (double y = -0.5; y <= dims[1] - 0.5; y += 0.5)
            for (double xx = -0.5; xx <= dims[0] - 0.5; xx += 0.5) {
                const double p0[3] = {xx, y, z};
                check(p0);
            }
    for (int k = 0; k < 5000; ++k) {
        double p0[3];
        for (int a = 0; a < 3; ++a) p0[a] = -0.5 + dims[a] * double(next() % 1000003) / 1000002.0;
        check(p0);
    }
    const LevelInfo& l1 = info.levels[1];
    for (std::size_t r = l1.firstRecord; r < l1.firstRecord + l1.brickCount(); ++r)
        EXPECT_NEAR(reached[r], s->lodErrors()[r], 1e-6) << brickName(s->records()[r]);
}

TEST_F(StoreTest, ACorruptRecordOfTheLevelsDifferencesIsAnErrorNamingItsFile)
{
    ConvertOptions opt;
    opt.brickSize = 8;
    convert(generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32), "ml", opt);
    const std::string file = path("ml") + "/" + store::kLodErrors;
    {
        std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(std::streamoff(std::filesystem::file_size(file) - 2));
        f.put('\x7f');
    }
    try {
        BrickStore::open(path("ml"));
        FAIL() << "opened a store whose lod-error.f32 was changed";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
    }
    // A store written before the differences were recorded opens without them.
    convert(generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32), "old", opt);
    const std::string manifest = path("old") + "/" + store::kManifest;
    nlohmann::json doc = nlohmann::json::parse(std::ifstream(manifest));
    doc.erase("lod_error");
    std::ofstream(manifest) << doc.dump(2);
    std::filesystem::remove(path("old") + "/" + store::kLodErrors);
    auto old = BrickStore::open(path("old"));
    EXPECT_FALSE(old->info().lodError.has_value());
    EXPECT_TRUE(old->lodErrors().empty());
}

TEST_F(StoreTest, ConstantBricksCarryNoVoxelData)
{
    Volume v(Dims{16, 8, 8}, ValueType::U8);
    for (std::size_t k = 0; k < 8; ++k)
        for (std::size_t j = 0; j < 8; ++j)
            for (std::size_t i = 0; i < 8; ++i) v.set(i, j, k, double((i + j + k) % 7));  // left half varies
    ConvertOptions opt;
    opt.brickSize = 4;
    auto s = convert(v, "const", opt);
    std::size_t constants = 0;
    openvdb::io::File f((fs::path(s->path()) / s->info().files[0]).string());
    f.open();
    for (const BrickRecord& r : s->records()) {
        auto grid = f.readGrid(store::gridName(r));
        if (r.constant()) {
            ++constants;
            EXPECT_EQ(grid->activeVoxelCount(), 0u) << brickName(r);
            EXPECT_EQ(s->read(r).values, std::vector<float>(std::size_t(s->info().edge() * s->info().edge() * s->info().edge()), float(r.min)));
        }
    }
    EXPECT_GT(constants, 0u) << "the right half (x >= 9 with apron) is all zero";
    EXPECT_EQ(s->info().constantBricks, constants);
    expectBitExact(v, denseLevel(*s, 0));
}

TEST_F(StoreTest, OddAndPrimeDimensions)
{
    for (Dims d : {Dims{1, 1, 1}, Dims{7, 300, 5}, Dims{682, 61, 132}}) {
        Volume v = generateVolume("mixing-layer", d, ValueType::U16);
        ConvertOptions opt;
        opt.brickSize = 32;
        auto s = convert(v, "odd" + std::to_string(d.y), opt);
        expectBitExact(v, denseLevel(*s, 0));
        const LevelInfo& top = s->info().levels.back();
        EXPECT_LE(top.brickCount(), 1u) << "the pyramid ends at one brick";
    }
}

TEST_F(StoreTest, ConcurrentReadersGetTheSameBricks)
{
    Volume v = generateVolume("ct-solid", {48, 48, 48}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.bricksPerFile = 40;  // several files
    auto s = convert(v, "mt", opt);
    EXPECT_GT(s->info().files.size(), 3u);
    const auto& records = s->records();
    const std::vector<std::vector<float>> alone = readAll(*s);
    // Four threads over overlapping halves of the records, each reading into its own buffers
    // (the loader threads' way), on a store opened again so that they also race to open the files.
    auto shared = BrickStore::open(path("mt"));
    std::vector<std::vector<std::vector<float>>> got(4);
    std::vector<std::string> errors(4);
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t)
        threads.emplace_back([&, t] {
            try {
                for (std::size_t i = std::size_t(t % 2); i < records.size(); i += 2)
                    got[std::size_t(t)].push_back(shared->read(records[i]).values);
            } catch (const std::exception& e) {
                errors[std::size_t(t)] = e.what();
            }
        });
    for (auto& th : threads) th.join();
    for (int t = 0; t < 4; ++t) {
        ASSERT_EQ(errors[std::size_t(t)], "") << "thread " << t;
        std::size_t k = 0;
        for (std::size_t i = std::size_t(t % 2); i < records.size(); i += 2, ++k)
            ASSERT_EQ(got[std::size_t(t)][k], alone[i])
                << "thread " << t << ", brick " << brickName(records[i]);
    }
}

TEST_F(StoreTest, ABrickFileCutShortUnderAnOpenStoreFailsThoseBricksByName)
{
    // Another process truncates a brick file in place while a renderer has the store open: the
    // bricks beyond the cut fail by name, saying the store changed; the rest still read.
    Volume v = generateVolume("marschner-lobb", {48, 48, 48}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 8;
    opt.bricksPerFile = 1000;  // one file
    auto s = convert(v, "cut", opt);
    ASSERT_EQ(s->info().files.size(), 1u);
    const std::vector<std::vector<float>> before = readAll(*s);
    const std::string file = path("cut") + "/" + s->info().files[0];
    const std::uint64_t cut = fs::file_size(file) / 2;
    fs::resize_file(file, cut);  // in place, under the open store
    // The bricks beyond the cut first, then those before it.
    std::size_t failed = 0, intact = 0;
    for (bool beyond : {true, false})
        for (std::size_t i = 0; i < s->records().size(); ++i) {
            const BrickRecord& r = s->records()[i];
            if (r.constant() || (r.offset + r.length > cut) != beyond) continue;
            if (!beyond) {
                EXPECT_EQ(s->read(r).values, before[i]) << brickName(r) << " lies before the cut";
                ++intact;
                continue;
            }
            try {
                s->read(r);
                ADD_FAILURE() << brickName(r) << " was read past the end of its file";
            } catch (const FormatError& e) {
                EXPECT_NE(std::string(e.what()).find("brick " + brickName(r)), std::string::npos)
                    << e.what();
                EXPECT_NE(std::string(e.what()).find("changed size"), std::string::npos)
                    << e.what();
                ++failed;
            }
        }
    EXPECT_GT(intact, 10u);
    EXPECT_GT(failed, 10u);
}

TEST_F(StoreTest, StoresOfMoreFilesThanTheOpenFileLimitReadAndVerify)
{
    // Reads and the reference reader keep a descriptor per file, and stores of a few hundred
    // thousand bricks have more files than the usual soft limit (1024): opening a store raises
    // the soft limit toward the hard one. Here the soft limit is cut to 64 for a store of 129
    // files.
    struct rlimit saved {};
    ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved), 0);
    if (saved.rlim_max != RLIM_INFINITY && saved.rlim_max < 1024)
        GTEST_SKIP() << "hard limit " << saved.rlim_max;
    Volume v = generateVolume("marschner-lobb", {32, 32, 16}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 4;
    opt.bricksPerFile = 1;
    convert(v, "many", opt);
    struct rlimit low = saved;
    low.rlim_cur = 64;
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
    std::string error;
    std::size_t files = 0;
    try {
        auto s = BrickStore::open(path("many"));
        files = s->info().files.size();
        for (const BrickRecord& r : s->records()) s->readVerified(r);
    } catch (const std::exception& e) {
        error = e.what();
    }
    ::setrlimit(RLIMIT_NOFILE, &saved);
    EXPECT_GT(files, 64u);
    EXPECT_EQ(error, "");
}

TEST_F(StoreTest, AReadTouchesOnlyItsOwnBrickAndTheFileHeader)
{
    Volume v = generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 8;
    auto s = convert(v, "own", opt);
    ASSERT_EQ(s->info().files.size(), 1u);
    const std::string file = (fs::path(s->path()) / s->info().files[0]).string();
    std::vector<BrickRecord> dense;
    for (const BrickRecord& r : s->records())
        if (!r.constant() && r.level == 0) dense.push_back(r);
    ASSERT_GE(dense.size(), 3u);
    const BrickRecord r = dense[dense.size() / 2];
    const std::vector<float> expected = s->read(r).values;
    s.reset();
    // Every byte of the file but its header and this brick's grid becomes junk: the read must not
    // notice.
    {
        std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
        const std::uint64_t size = fs::file_size(file);
        auto junk = [&](std::uint64_t from, std::uint64_t to) {
            std::string bytes(std::size_t(to - from), '\x5a');
            f.seekp(std::streamoff(from));
            f.write(bytes.data(), std::streamsize(bytes.size()));
        };
        junk(vdbfile::kHeaderBytes, r.offset);
        junk(r.offset + r.length, size);
        ASSERT_TRUE(f.good());
    }
    auto again = BrickStore::open(path("own"));
    EXPECT_EQ(again->read(r).values, expected);
    EXPECT_THROW(again->read(dense.front()), FormatError) << "the junk is really there";
}

TEST_F(StoreTest, ExistingStoresAreKeptUnlessForcedAndFailuresLeaveNothing)
{
    Volume v = generateVolume("ramp", {8, 8, 8}, ValueType::F32);
    convert(v, "s");
    auto src = volumeSource(v);
    ConvertOptions opt;
    opt.progress = false;
    EXPECT_THROW(convertToStore(*src, path("s"), opt), ValueError);
    opt.force = true;
    EXPECT_NO_THROW(convertToStore(*src, path("s"), opt));
    EXPECT_EQ(BrickStore::open(path("s"))->info().dims, v.dims()) << "the replaced store opens";
    // --force replaces only a brick store: never a file or a folder of anything else (such as
    // the source itself).
    std::ofstream(path("plain.raw")) << "data";
    fs::create_directories(path("folder"));
    std::ofstream(path("folder") + "/thesis.txt") << "keep me";
    for (const char* name : {"plain.raw", "folder"}) {
        try {
            convertToStore(*src, path(name), opt);
            ADD_FAILURE() << name << " was replaced";
        } catch (const ValueError& e) {
            EXPECT_NE(std::string(e.what()).find("is not a brick store"), std::string::npos)
                << e.what();
        }
    }
    EXPECT_EQ(fs::file_size(path("plain.raw")), 4u);
    EXPECT_TRUE(fs::exists(path("folder") + "/thesis.txt"));
    // A source that fails halfway: no store, no temporary left.
    struct Failing final : SliceSource {
        Dims dims() const override { return {8, 8, 64}; }
        ValueType type() const override { return ValueType::F32; }
        std::string description() const override { return "failing"; }
        void readSlab(std::size_t z0, std::size_t n, float* out) override
        {
            if (z0 + n > 20) throw IoError("failing: read error at slice 20");
            std::fill(out, out + 64 * n, 1.0f);
        }
    } failing;
    opt.force = false;
    EXPECT_THROW(convertToStore(failing, path("f"), opt), IoError);
    EXPECT_FALSE(fs::exists(path("f")));
    for (const auto& e : fs::directory_iterator(mDir)) EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos);
    // A volume whose slices or index cannot fit in this machine's memory is refused before
    // anything is written, naming its size (the converter streams along z, so it holds whole
    // slices: 10^6 x 10^6 floats are 3.6 TiB).
    auto huge = openGeneratorSource("ramp:1000000x1000000x1");
    try {
        convertToStore(*huge, path("h"), opt);
        ADD_FAILURE() << "a 10^12-voxel slice was accepted";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("1000000x1000000x1"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("more than this machine's"), std::string::npos)
            << e.what();
    }
    EXPECT_FALSE(fs::exists(path("h")));
    for (const auto& e : fs::directory_iterator(mDir))
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos);
    opt.brickSize = 12;
    EXPECT_THROW(convertToStore(*src, path("b"), opt), ValueError);
    EXPECT_THROW(convertToStore(*src, "/nonexistent-dir/store", ConvertOptions{}), IoError);
}

TEST_F(StoreTest, AFullDiskFailsTheConversionWithItsCauseAndKeepsTheOldStore)
{
    // OpenVDB's File::write does not check its stream, so a brick file cut short by a full disk
    // once passed unnoticed until the written file was read back ("grid descriptor truncated").
    // A file size limit makes the writes fail as a full disk does (EFBIG rather than ENOSPC).
    convert(generateVolume("ramp", {8, 8, 8}, ValueType::F32), "full");
    ConvertOptions opt;
    opt.progress = false;
    opt.force = true;
    opt.codec = Codec::None;  // one brick of 34^3 floats: a 157 KB brick file
    const Volume v = generateVolume("marschner-lobb", {32, 32, 32}, ValueType::F32);
    auto src = volumeSource(v);
    struct rlimit saved {};
    ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
    if (saved.rlim_max != RLIM_INFINITY && saved.rlim_max < (1u << 16))
        GTEST_SKIP() << "hard file size limit " << saved.rlim_max;
    struct rlimit low = saved;
    low.rlim_cur = 1u << 15;
    const auto oldHandler = std::signal(SIGXFSZ, SIG_IGN);  // else the first long write kills us
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &low), 0);
    std::string error;
    try {
        convertToStore(*src, path("full"), opt);
    } catch (const IoError& e) {
        error = e.what();
    }
    ::setrlimit(RLIMIT_FSIZE, &saved);
    std::signal(SIGXFSZ, oldHandler);
    EXPECT_EQ(error, path("full") + ": bricks-0000.vdb: cannot write brick file (" +
                         std::strerror(EFBIG) + ")");
    EXPECT_EQ(BrickStore::open(path("full"))->info().dims, (Dims{8, 8, 8}))
        << "the store it was to replace is kept";
    for (const auto& e : fs::directory_iterator(mDir))
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos);
}

TEST_F(StoreTest, LossyStoresRecordTheRangeOfTheValuesAsReadBack)
{
    // readVerified checks each record's range and flags against the values read. Half floats
    // and quantisation move the values, and a tiny negative value rounds to a half -0, which the
    // grid keeps as +0: both once failed their own verify.
    Volume tiny(Dims{2, 1, 1}, ValueType::F32);
    tiny.set(0, -1e-9);
    tiny.set(1, 1.0);
    ConvertOptions half;
    half.half = true;
    auto t = convert(tiny, "tiny", half);
    for (const BrickRecord& r : t->records()) EXPECT_NO_THROW(t->readVerified(r));
    Volume v = generateVolume("marschner-lobb", {20, 20, 20}, ValueType::F32);
    ConvertOptions quant;
    quant.brickSize = 8;
    quant.quantize = 0.01;
    half.brickSize = 8;
    for (auto& [name, opt] : {std::pair{"h", half}, std::pair{"q", quant}}) {
        auto s = convert(v, name, opt);
        for (const BrickRecord& r : s->records()) {
            EXPECT_NO_THROW(s->readVerified(r)) << name << " " << brickName(r);
            const std::vector<float> values = s->read(r).values;
            EXPECT_EQ(r.min, *std::min_element(values.begin(), values.end()));
            EXPECT_EQ(r.max, *std::max_element(values.begin(), values.end()));
        }
    }
}

TEST_F(StoreTest, VerifyChecksTheRecordFieldsReadersTrust)
{
    // Zero where x < 12, so that brick (0, 0, 0) (x from -1 to 8 with its apron) is constant.
    Volume v(Dims{24, 8, 8}, ValueType::F32);
    for (std::size_t k = 0; k < 8; ++k)
        for (std::size_t j = 0; j < 8; ++j)
            for (std::size_t i = 12; i < 24; ++i) v.set(i, j, k, 1.0 + double(i) + 0.5 * double(j));
    ConvertOptions opt;
    opt.brickSize = 8;
    auto s = convert(v, "good", opt);
    std::vector<BrickRecord> records = s->records();
    ASSERT_TRUE(records[0].constant());
    ASSERT_FALSE(records[2].constant());
    for (const BrickRecord& r : records) EXPECT_NO_THROW(s->readVerified(r));
    s.reset();
    // Each edit keeps the index well formed (encodeIndex sets its checksum); only the record's
    // meaning changes, which a reader that skips empty bricks by their range would trust.
    const auto edited = [&](const std::string& name, std::size_t i, auto edit) {
        fs::remove_all(path(name));
        fs::copy(path("good"), path(name), fs::copy_options::recursive);
        std::vector<BrickRecord> e = records;
        edit(e[i]);
        const std::vector<std::uint8_t> bytes = store::encodeIndex(e);
        std::ofstream(path(name) + "/" + store::kIndex, std::ios::binary)
            .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
        auto m = BrickStore::open(path(name));
        try {
            m->readVerified(m->records()[i]);
            return std::string("verified");
        } catch (const FormatError& err) {
            return std::string(err.what());
        }
    };
    std::string e = edited("range", 2, [](BrickRecord& r) { r.min -= 1; });
    EXPECT_NE(e.find("brick L0 (2, 0, 0)"), std::string::npos) << e;
    EXPECT_NE(e.find("its record's range"), std::string::npos) << e;
    e = edited("value", 0, [](BrickRecord& r) { r.min = r.max = 77; });
    EXPECT_NE(e.find("its record's constant value 77"), std::string::npos) << e;
    e = edited("flag", 2, [](BrickRecord& r) {
        r.flags |= BrickRecord::kConstant;
        r.max = r.min;
    });
    EXPECT_NE(e.find("does not match its checksum"), std::string::npos) << e;
    e = edited("nonfinite", 2, [](BrickRecord& r) { r.flags |= BrickRecord::kNonFinite; });
    EXPECT_NE(e.find("flags NaN or infinite values it does not hold"), std::string::npos) << e;
}

TEST_F(StoreTest, ManifestsNameOnlyTheStoresOwnFilesAndSaneFields)
{
    convert(generateVolume("ramp", {8, 8, 8}, ValueType::F32), "good");
    const std::string manifest = path("good") + "/" + store::kManifest;
    const nlohmann::json original = nlohmann::json::parse(std::ifstream(manifest));
    for (const auto& [key, value, want] :
         {std::tuple{"files", nlohmann::json::array({"../outside.vdb"}),
                     "files: entry 0 is \"../outside.vdb\", expected \"bricks-0000.vdb\""},
          std::tuple{"files", nlohmann::json::array({"/etc/passwd"}), "files: entry 0"},
          std::tuple{"spacing", nlohmann::json::array({0, 1, 1}),
                     "spacing: expected 3 finite numbers > 0"},
          std::tuple{"quantize", nlohmann::json(-1), "quantize: expected a finite error bound"}}) {
        SCOPED_TRACE(key);
        nlohmann::json j = original;
        j[key] = value;
        std::ofstream(manifest) << j.dump(2);
        try {
            BrickStore::open(path("good"));
            ADD_FAILURE() << "opened";
        } catch (const FormatError& e) {
            EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
        }
    }
    std::ofstream(manifest) << original.dump(2);
    // A store given to convert as its source.
    try {
        openSourceFile(path("good"));
        ADD_FAILURE() << "a store was taken for a source";
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("is a brick store, not a volume"), std::string::npos);
    }
}

TEST_F(StoreTest, SpacingOpenVdbCannotPlaceIsRefusedBeforeAnythingIsWritten)
{
    // Spacing in metres (1e-5) makes a brick's voxel volume 1e-15, which OpenVDB's transforms
    // refuse as nearly singular; 1e308 doubles beyond a double at level 1.
    for (const std::array<double, 3>& spacing :
         {std::array<double, 3>{1e-5, 1e-5, 1e-5}, std::array<double, 3>{1e308, 1, 1}}) {
        Volume v(Dims{40, 4, 4}, ValueType::F32, spacing);
        try {
            convert(v, "sp");
            ADD_FAILURE() << "converted";
        } catch (const ValueError& e) {
            EXPECT_NE(std::string(e.what()).find("voxel spacing"), std::string::npos) << e.what();
        }
        EXPECT_FALSE(fs::exists(path("sp")));
    }
    // Millimetres for the same volume are fine.
    Volume mm(Dims{4, 4, 4}, ValueType::F32, {0.01, 0.01, 0.01});
    EXPECT_EQ(convert(mm, "mm")->info().spacing[0], 0.01);
}

TEST_F(StoreTest, TheLargestBrickSizeConvertsASmallVolume)
{
    // The memory estimate counts the bricks that can wait to be written, no more than there are
    // (it once counted two files of 256 bricks of 258^3 floats, 65 GiB, for one brick).
    Volume v = generateVolume("ramp", {9, 9, 9}, ValueType::U8);
    ConvertOptions opt;
    opt.brickSize = 256;
    auto s = convert(v, "b256", opt);
    ASSERT_EQ(s->records().size(), 1u);
    EXPECT_NO_THROW(s->readVerified(s->records()[0]));
}

TEST_F(StoreTest, CorruptOrTruncatedStoresNameTheFileOrBrick)
{
    Volume v = generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32);
    ConvertOptions opt;
    opt.brickSize = 8;
    auto s = convert(v, "c", opt);
    std::string vdb = (fs::path(s->path()) / s->info().files[0]).string();
    s.reset();
    fs::copy(path("c"), path("c0"), fs::copy_options::recursive);  // an intact copy
    // Flip bytes in the middle of the brick file: some brick fails its read or checksum.
    {
        std::fstream f(vdb, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(std::streamoff(fs::file_size(vdb) / 2));
        std::string junk(64, '\x5a');
        f.write(junk.data(), 64);
    }
    auto c = BrickStore::open(path("c"));
    std::string message;
    for (const BrickRecord& r : c->records()) {
        try {
            c->read(r);
        } catch (const FormatError& e) {
            message = e.what();
            break;
        }
    }
    EXPECT_NE(message.find("brick L"), std::string::npos) << message;
    EXPECT_NE(message.find("bricks-0000.vdb"), std::string::npos) << message;
    // Truncated index, missing manifest.
    std::string index = path("c") + "/bricks.index";
    fs::resize_file(index, fs::file_size(index) - 10);
    try {
        BrickStore::open(path("c"));
        FAIL();
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("bricks.index: truncated"), std::string::npos) << e.what();
    }
    // A manifest whose levels do not follow from its dimensions and brick size is refused, naming
    // the field (a store edited or mixed up by hand would otherwise read bricks as other bricks).
    auto editManifest = [&](const std::string& from, const std::string& to) {
        std::ifstream in(path("m") + "/manifest.json");
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        ASSERT_NE(text.find(from), std::string::npos) << from;
        text.replace(text.find(from), from.size(), to);
        std::ofstream(path("m") + "/manifest.json") << text;
    };
    for (const auto& [from, to, field] :
         std::vector<std::tuple<std::string, std::string, std::string>>{
             {"\"brick_size\": 8", "\"brick_size\": 12", "brick_size: expected a power of two"},
             {"\"dims\": [\n    24,", "\"dims\": [\n    25,", "dims: expected [25, 24, 24]"},
             {"\"dims\": [\n    24,", "\"dims\": [\n    48,",
              "/levels/0/dims: expected [48, 24, 24]"},
             {"\"bricks\": [\n        3,", "\"bricks\": [\n        4,",
              "bricks: expected 3 bricks along axis 0 for 24 voxels"}}) {
        fs::remove_all(path("m"));
        fs::copy(path("c0"), path("m"), fs::copy_options::recursive);
        editManifest(from, to);
        try {
            BrickStore::open(path("m"));
            ADD_FAILURE() << to;
        } catch (const FormatError& e) {
            EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
        }
    }
    // A level too few or too many (the levels end where one brick holds the level).
    for (bool drop : {true, false}) {
        fs::remove_all(path("m"));
        fs::copy(path("c0"), path("m"), fs::copy_options::recursive);
        nlohmann::json doc;
        std::ifstream(path("m") + "/manifest.json") >> doc;
        if (drop)
            doc["levels"].erase(doc["levels"].size() - 1);
        else
            doc["levels"].push_back(doc["levels"].back());
        std::ofstream(path("m") + "/manifest.json") << doc.dump(2);
        try {
            BrickStore::open(path("m"));
            ADD_FAILURE() << (drop ? "a level short" : "a level more");
        } catch (const FormatError& e) {
            const std::string want =
                drop ? "levels: expected 3 levels for a [24, 24, 24] volume at brick size 8, got 2"
                     : "levels: holds more than the 3 levels";
            EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
        }
    }
    // A brick file gone before or after the store was opened: the read names the brick and the
    // file.
    for (bool before : {true, false}) {
        fs::remove_all(path("m"));
        fs::copy(path("c0"), path("m"), fs::copy_options::recursive);
        const std::string file = path("m") + "/" + BrickStore::open(path("m"))->info().files[0];
        if (before) fs::remove(file);
        auto m = BrickStore::open(path("m"));
        if (!before) fs::remove(file);
        const BrickRecord* first = nullptr;
        for (const BrickRecord& r : m->records())
            if (!r.constant()) {
                first = &r;
                break;
            }
        ASSERT_NE(first, nullptr);
        try {
            m->read(*first);
            ADD_FAILURE();
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("brick " + brickName(*first)), std::string::npos)
                << e.what();
            EXPECT_NE(std::string(e.what()).find(m->info().files[0]), std::string::npos)
                << e.what();
        }
    }
    // A store of another format version names both versions.
    {
        std::ifstream in(path("c") + "/manifest.json");
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const std::string key = "\"format_version\": " + std::to_string(kStoreFormatVersion);
        ASSERT_NE(text.find(key), std::string::npos);
        text.replace(text.find(key), key.size(), "\"format_version\": 1");
        std::ofstream(path("c") + "/manifest.json") << text;
        try {
            BrickStore::open(path("c"));
            ADD_FAILURE();
        } catch (const FormatError& e) {
            EXPECT_NE(std::string(e.what()).find("version 1; this build reads version 2"), std::string::npos) << e.what();
        }
    }
    fs::remove(path("c") + "/manifest.json");
    EXPECT_THROW(BrickStore::open(path("c")), FormatError);
    EXPECT_THROW(BrickStore::open(path("none")), IoError);
}

TEST(Pyramid, LevelsHalveRoundingUpDownToOneBrick)
{
    auto d = pyramidDims({682, 61, 132}, 32);
    ASSERT_EQ(d.size(), 6u);
    EXPECT_EQ(d[1], (Dims{341, 31, 66}));
    EXPECT_EQ(d[5], (Dims{22, 2, 5}));
    EXPECT_EQ(pyramidDims({1, 1, 1}, 32).size(), 1u);
}

}  // namespace
}  // namespace brickcast
