// SPDX-License-Identifier: MIT
// GPU payloads in stores: what convert --gpu-codec writes, what reading them checks, and the
// errors a user meets for codecs and payloads that are not there or not right.
#include "store/brick_store.h"
#include "store/gpu_codec.h"

#include "core/error.h"
#include "sources/generators.h"
#include "testing/scratch_dir.h"
#include "testing/source_checks.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

namespace brickcast {
namespace {

class GpuPayloads : public testing::ScratchDirTest {
protected:
    std::unique_ptr<BrickStore> convert(const Volume& v, const std::vector<std::string>& codecs, int apron = 2)
    {
        ConvertOptions opt;
        opt.brickSize = 8;
        opt.apron = apron;
        opt.progress = false;
        for (const std::string& c : codecs) opt.gpuCodecs.push_back(GpuCodec::parse(c));
        auto src = volumeSource(v);
        convertToStore(*src, path("s.bcs"), opt);
        return BrickStore::open(path("s.bcs"));
    }
};

using testing::errorOf;

TEST(GpuCodec, ParsesNamesAndRefusesRatesOutsideZfpsRange)
{
    EXPECT_EQ(GpuCodec::parse("zfp:8").rate, 8);
    EXPECT_EQ(GpuCodec::parse("zfp:8").name(), "zfp:8");
    EXPECT_EQ(GpuCodec::parse("q16").stem(), "q16");
    EXPECT_TRUE(GpuCodec::parse("raw").raw());
    for (const char* bad : {"zfp:0", "zfp:33", "zfp:", "zfp:8.5", "zfp:x"}) {
        const std::string m = errorOf([&] { GpuCodec::parse(bad); });
        EXPECT_NE(m.find(bad), std::string::npos) << m;
        EXPECT_NE(m.find("[1, 32]"), std::string::npos) << m;
    }
    EXPECT_NE(errorOf([] { GpuCodec::parse("lz4"); }).find("expected raw, zfp:RATE"), std::string::npos);
    // zfp codes ceil(edge / 4)^3 blocks of 8 * rate bytes: edge 12 = 27 blocks.
    EXPECT_EQ(GpuCodec::parse("zfp:4").payloadBytes(12), 27u * 32u);
    EXPECT_EQ(GpuCodec::parse("q8").payloadBytes(10), 1000u);
    EXPECT_EQ(GpuCodec::parse("q16").payloadBytes(3), 56u);  // 54 bytes, padded to words
}

TEST_F(GpuPayloads, EveryCodedBrickDecodesWithinTheErrorItsIndexRecords)
{
    auto store = convert(generateVolume("marschner-lobb", {20, 20, 20}, ValueType::F32), {"zfp:8", "zfp:2", "q8", "q16"});
    const StoreInfo& info = store->info();
    ASSERT_EQ(info.gpuCodecs.size(), 4u);
    const std::size_t n = std::size_t(info.edge()) * info.edge() * info.edge();
    std::vector<float> decoded(n);
    for (const PayloadSetInfo& set : info.gpuCodecs) {
        const auto& p = store->payloads(set.codec);
        EXPECT_EQ(set.coded + set.constant + set.grid, info.bricks);
        EXPECT_EQ(set.packBytes, set.coded * set.codec.payloadBytes(info.edge()));
        double worst = 0;
        for (std::size_t r = 0; r < store->records().size(); ++r) {
            if (p.records[r].kind != PayloadKind::Coded) continue;
            const BrickData grid = store->read(store->records()[r]);
            store->readDecoded(set.codec, r, decoded.data());
            double err = 0;
            for (std::size_t i = 0; i < n; ++i) err = std::max(err, std::abs(double(decoded[i]) - grid.values[i]));
            EXPECT_EQ(err, p.records[r].maxError) << set.codec.name() << " brick " << r;
            // q codes round to the nearest of 255 or 65535 steps over the brick's range: half a
            // step, plus the float rounding of min + q * step (a few ulps of values <= 1).
            if (set.codec.kind == GpuCodec::Kind::Q8 || set.codec.kind == GpuCodec::Kind::Q16) {
                const double range = store->records()[r].max - store->records()[r].min;
                const double levels = set.codec.kind == GpuCodec::Kind::Q8 ? 255 : 65535;
                EXPECT_LE(err, range / levels / 2 + 4e-7) << set.codec.name() << " brick " << r;
            }
            worst = std::max(worst, err);
        }
        EXPECT_EQ(worst, set.maxError) << set.codec.name();
    }
    // More bits, less error.
    EXPECT_LT(store->payloads(GpuCodec::parse("zfp:8")).info.maxError, store->payloads(GpuCodec::parse("zfp:2")).info.maxError);
    EXPECT_LT(store->payloads(GpuCodec::parse("q16")).info.maxError, store->payloads(GpuCodec::parse("q8")).info.maxError);
}

TEST_F(GpuPayloads, ConstantAndNonFiniteBricksCarryNoPayload)
{
    Volume v = generateVolume("ramp", {16, 8, 8}, ValueType::F32);
    for (std::size_t z = 0; z < 8; ++z)
        for (std::size_t y = 0; y < 8; ++y)
            for (std::size_t x = 6; x < 16; ++x) v.set(x, y, z, 0.25);  // brick (1, 0, 0), apron included: constant
    v.set(2, 3, 4, std::numeric_limits<float>::quiet_NaN());
    auto store = convert(v, {"zfp:8"});
    const auto& p = store->payloads(GpuCodec::parse("zfp:8"));
    std::size_t grids = 0, constants = 0;
    for (std::size_t r = 0; r < store->records().size(); ++r) {
        const BrickRecord& rec = store->records()[r];
        if (rec.flags & BrickRecord::kNonFinite) {
            EXPECT_EQ(p.records[r].kind, PayloadKind::Grid);
            ++grids;
        }
        if (rec.constant()) {
            EXPECT_EQ(p.records[r].kind, PayloadKind::Constant);
            ++constants;
        }
        // A brick without a payload decodes as its grid reads.
        if (p.records[r].kind != PayloadKind::Coded) {
            std::vector<float> d(std::size_t(store->info().edge()) * store->info().edge() * store->info().edge());
            store->readDecoded(GpuCodec::parse("zfp:8"), r, d.data());
            const BrickData g = store->read(rec);
            EXPECT_EQ(0, std::memcmp(d.data(), g.values.data(), d.size() * 4)) << r;
        }
    }
    EXPECT_GE(grids, 1u);
    EXPECT_GE(constants, 1u);
    EXPECT_EQ(p.info.constant, constants);
    EXPECT_EQ(p.info.grid, grids);
}

TEST_F(GpuPayloads, ACorruptPayloadNamesItsBrickAndARewrittenPackIsSeen)
{
    convert(generateVolume("marschner-lobb", {16, 16, 16}, ValueType::F32), {"q8"});
    const std::string pack = path("s.bcs") + "/gpu-q8.pack";
    {
        std::fstream f(pack, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(3);
        char c = 0x5a;
        f.write(&c, 1);
    }
    auto store = BrickStore::open(path("s.bcs"));
    std::vector<std::uint8_t> bytes;
    const std::string m = errorOf([&] { store->readPayload(GpuCodec::parse("q8"), 0, bytes); });
    EXPECT_NE(m.find("brick L0 (0, 0, 0)"), std::string::npos) << m;
    EXPECT_NE(m.find("checksum mismatch"), std::string::npos) << m;
    EXPECT_NE(m.find("gpu-q8.pack"), std::string::npos) << m;
    std::filesystem::resize_file(pack, 16);
    const std::string changed = errorOf([&] { store->checkUnchanged(); });
    EXPECT_NE(changed.find("changed on disk"), std::string::npos) << changed;
    EXPECT_NE(changed.find("gpu-q8.pack"), std::string::npos) << changed;
    // Opened again, the truncated pack no longer holds the index's payloads.
    const std::string reopened = errorOf([&] { BrickStore::open(path("s.bcs")); });
    EXPECT_NE(reopened.find("gpu-q8.index"), std::string::npos) << reopened;
}

TEST_F(GpuPayloads, AStoreWithoutTheCodecListsThoseItHas)
{
    auto store = convert(generateVolume("ramp", {16, 16, 16}, ValueType::F32), {"zfp:4", "q16"});
    EXPECT_TRUE(store->hasPayloads(GpuCodec::parse("raw")));
    EXPECT_FALSE(store->hasPayloads(GpuCodec::parse("zfp:8")));
    const std::string m = errorOf([&] { store->payloads(GpuCodec::parse("zfp:8")); });
    EXPECT_NE(m.find("holds no zfp:8 GPU payloads (it has: raw, zfp:4, q16)"), std::string::npos) << m;
    EXPECT_NE(m.find("--gpu-codec zfp:8"), std::string::npos) << m;
}

TEST_F(GpuPayloads, ConversionRefusesRawAndRepeatedCodecs)
{
    const Volume v = generateVolume("ramp", {8, 8, 8}, ValueType::F32);
    EXPECT_NE(errorOf([&] { convert(v, {"raw"}); }).find("raw needs no payloads"), std::string::npos);
    EXPECT_NE(errorOf([&] { convert(v, {"q8", "q8"}); }).find("q8 is named twice"), std::string::npos);
    EXPECT_FALSE(std::filesystem::exists(path("s.bcs")));
}

}  // namespace
}  // namespace brickcast
