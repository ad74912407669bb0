// SPDX-License-Identifier: MIT
// Rendering through GPU codecs: bricks decoded on the GPU give the image the CPU reference gives
// with the same codec's values, whatever the pool, and a lossy codec stays within what its
// recorded error allows of the lossless image.
#include "render/bricked_raycaster.h"

#include "sources/generators.h"
#include "render/cpu_raycaster.h"
#include "render/gpu_raycaster.h"
#include "scene/scene.h"
#include "testing/gl_fixture.h"
#include "testing/scenes.h"
#include "testing/scratch_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace brickcast {
namespace {

class GpuCodecs : public testing::ScratchDirTest {
protected:
    /// The 40^3 Marschner-Lobb (f32) as a store of 8^3 bricks with an apron of 2 (edge 12: whole
    /// zfp blocks) and payloads of every codec the tests use.
    std::unique_ptr<BrickStore> makeStore(const Volume& v, const std::string& name = "ml.bcs")
    {
        ConvertOptions opt;
        opt.brickSize = 8;
        opt.apron = 2;
        opt.progress = false;
        for (const char* c : {"zfp:8", "zfp:3", "q8", "q16"}) opt.gpuCodecs.push_back(GpuCodec::parse(c));
        auto src = volumeSource(v);
        convertToStore(*src, path(name), opt);
        return BrickStore::open(path(name));
    }

    /// The 40^3 Marschner-Lobb store most tests render, and the view they render it from.
    std::unique_ptr<BrickStore> mlStore() { return makeStore(generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32)); }
    const CameraFrame mFrame = CameraFrame::make(defaultCamera(), 40, 32);
    const std::vector<glm::vec2> mPoints = pixelCentres(40, 32);

    TransferFunction tf() const
    {
        return TransferFunction({{0.0, {0, 0, 0}, 0}, {0.3, {0.1, 0.1, 0.2}, 0.5}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
    }

    RenderSettings settings(bool shading = false) const
    {
        RenderSettings s;
        s.filter = Filter::Exact;  // float weights: the kernel's trilinear is the reference's to float rounding
        s.integrator.step = 1.0 / 100;
        s.effects.shading = shading;
        return s;
    }

    /// The CPU reference of @p store's level 0 through @p codec, brick by brick.
    std::vector<RayOutput> reference(const BrickStore& store, const GpuCodec& codec, const RenderSettings& s,
                                     const CameraFrame& frame, const std::vector<glm::vec2>& pts)
    {
        RenderVolume vol(readStoreLevel(store, 0));
        vol.setDecodedBricks(std::make_shared<DecodedLevel>(store, 0, codec));
        std::vector<glm::dvec2> p(pts.begin(), pts.end());
        return CpuRaycaster(vol, tf(), s).castPoints(frame, p);
    }
};

using testing::maxColorDiff;

constexpr std::size_t kBig = std::size_t(1) << 28;

TEST_F(GpuCodecs, DecodedOnTheGpuEqualsTheCpuReferenceWithTheSameCodec)
{
    BC_REQUIRE_GL();
    auto store = mlStore();
    const CameraFrame& frame = mFrame;
    const std::vector<glm::vec2>& pts = mPoints;
    for (bool shading : {false, true}) {
        const RenderSettings s = settings(shading);
        // Lossless first: how close the kernel (float) and the reference (double) come at all.
        BrickedRaycaster raw(*store, tf(), s, Lod::Full, kBig, kBig);
        const auto rawImage = raw.castPoints(frame, pts);
        const double floor = maxColorDiff(rawImage, reference(*store, GpuCodec{}, s, frame, pts));
        for (const char* name : {"zfp:8", "zfp:3", "q8", "q16"}) {
            const GpuCodec codec = GpuCodec::parse(name);
            BrickedRaycaster br(*store, tf(), s, Lod::Full, kBig, kBig, nullptr, codec);
            // Compiling the kernel and the decoding pass first (as the harness does) decodes
            // nothing and changes no image.
            br.compileKernel(frame);
            EXPECT_EQ(br.stats().bricksDecoded, 0u);
            EXPECT_EQ(br.stats().bricksLoaded, 0u);
            const auto image = br.castPoints(frame, pts);
            const double d = maxColorDiff(image, reference(*store, codec, s, frame, pts));
            // The decoded values are libzfp's (the q formula's) exactly, so the only difference
            // left is float against double, as for the lossless store (1e-5). Shaded, the
            // gradients of quantised data are differences of nearly equal values, whose float
            // rounding the normal amplifies: the kernel's general bound against the reference
            // (2e-3, gpu_raycaster_test) holds there, and still a tenth of the codec's own effect.
            EXPECT_LE(d, shading ? 2e-3 : std::max(2 * floor, 1e-5)) << name << (shading ? " shaded" : "");
            EXPECT_GT(br.stats().bricksDecoded, 0u);
            EXPECT_EQ(br.stats().bricksDecoded, br.stats().bricksLoaded);
            if (std::string(name) == "zfp:3" || std::string(name) == "q8") {
                EXPECT_GT(maxColorDiff(image, rawImage), 10 * std::max(d, 1e-6)) << name;
            }
        }
    }
}

TEST_F(GpuCodecs, TheSmallestPoolGivesTheImageOfTheLargestAndReDecodesFromTheCompressedTier)
{
    BC_REQUIRE_GL();
    auto store = mlStore();
    const CameraFrame& frame = mFrame;
    const std::vector<glm::vec2>& pts = mPoints;
    const RenderSettings s = settings(true);
    const int e = store->info().edge();
    const std::size_t slot = std::size_t(e) * e * e * 4;
    // A lossy brick's apron differs from its neighbour's values: every lookup must read the brick
    // that owns it, whichever bricks are resident, or the image would depend on the pool. q8's
    // plateaus make shading amplify the rounding difference between the kernel's general and fast
    // steps (which a smaller pool mixes differently) up to ~2e-4; the others stay within the 1e-5 of the lossless pool tests.
    for (const char* name : {"zfp:3", "q16", "q8"}) {
        const GpuCodec c = GpuCodec::parse(name);
        BrickedRaycaster all(*store, tf(), s, Lod::Full, kBig, kBig, nullptr, c);
        BrickedRaycaster least(*store, tf(), s, Lod::Full, BrickPool::kMinSlots * (slot + c.payloadBytes(e)), kBig, nullptr, c);
        EXPECT_LE(maxColorDiff(all.castPoints(frame, pts), least.castPoints(frame, pts)), c.kind == GpuCodec::Kind::Q8 ? 2e-3 : 1e-5)
            << name;
        EXPECT_GT(least.stats().passes, all.stats().passes) << name;
    }
    const GpuCodec codec = GpuCodec::parse("zfp:8");
    const std::size_t payload = codec.payloadBytes(e);
    BrickedRaycaster big(*store, tf(), s, Lod::Full, kBig, kBig, nullptr, codec);
    const auto reference = big.castPoints(frame, pts);
    // The least budget a codec accepts: kMinSlots decoded and kMinSlots compressed bricks.
    const std::size_t least = BrickPool::kMinSlots * (slot + payload);
    EXPECT_THROW(BrickedRaycaster(*store, tf(), s, Lod::Full, least - 1, kBig, nullptr, codec), ValueError);
    BrickedRaycaster small(*store, tf(), s, Lod::Full, least, kBig, nullptr, codec);
    EXPECT_GE(small.stats().gpuSlots, BrickPool::kMinSlots);
    EXPECT_GE(small.stats().compressedSlots, BrickPool::kMinSlots);
    const auto image = small.castPoints(frame, pts);
    EXPECT_LE(maxColorDiff(image, reference), 1e-6);
    const OutOfCoreStats& st = small.stats();
    EXPECT_GT(st.passes, big.stats().passes);
    // Bricks were decoded again as the decoded tier evicted them; what the compressed tier still
    // held was not uploaded again.
    EXPECT_GT(st.bricksDecoded, st.slotBricksUsed());
    EXPECT_EQ(st.compressedBytesUploaded, (st.bricksDecoded - st.compressedHits) * payload);

    // A decoded tier of its minimum with a compressed tier that holds every brick: each payload
    // is uploaded exactly once, however often the brick is decoded again.
    const std::size_t roomy = BrickPool::kMinSlots * slot + store->records().size() * payload * 9;
    BrickedRaycaster tiered(*store, tf(), s, Lod::Full, roomy, kBig, nullptr, codec);
    EXPECT_LE(maxColorDiff(tiered.castPoints(frame, pts), reference), 1e-6);
    const OutOfCoreStats& t = tiered.stats();
    EXPECT_GT(t.compressedHits, 0u);
    EXPECT_EQ(t.compressedBytesUploaded, (t.bricksDecoded - t.compressedHits) * payload);
    EXPECT_LE(t.bricksDecoded - t.compressedHits, store->payloads(codec).info.coded);
}

TEST_F(GpuCodecs, ALargerDecodedShareTradesCompressedSlotsForFewerPassesNotTheImage)
{
    BC_REQUIRE_GL();
    auto store = mlStore();
    const RenderSettings s = settings(true);
    const int e = store->info().edge();
    const GpuCodec codec = GpuCodec::parse("zfp:8");
    const std::size_t budget = 4 * BrickPool::kMinSlots * (std::size_t(e) * e * e * 4 + codec.payloadBytes(e));
    BrickedRaycaster eighth(*store, tf(), s, Lod::Full, budget, kBig, nullptr, codec);
    BrickedRaycaster half(*store, tf(), s, Lod::Full, budget, kBig, nullptr, codec, GpuDecode::Cached, 0.5);
    const auto a = eighth.castPoints(mFrame, mPoints);
    const auto b = half.castPoints(mFrame, mPoints);
    EXPECT_GT(half.stats().gpuSlots, eighth.stats().gpuSlots);
    EXPECT_LT(half.stats().compressedSlots, eighth.stats().compressedSlots);
    EXPECT_LT(half.stats().passes, eighth.stats().passes);
    // Which bricks are decoded when changes nothing a lookup reads (the pool-independence bound).
    EXPECT_LE(maxColorDiff(a, b), 1e-5);
}

TEST_F(GpuCodecs, DecodingInTheRayCasterGivesTheImageOfCachedDecoding)
{
    BC_REQUIRE_GL();
    auto store = mlStore();
    const CameraFrame& frame = mFrame;
    const std::vector<glm::vec2>& pts = mPoints;
    const int e = store->info().edge();
    RenderSettings stepDoubling = settings(true);
    stepDoubling.integrator.kind = IntegratorKind::StepDoubling;
    RenderSettings iso = settings();
    iso.effects.isoSurface = true;
    iso.iso.value = 0.5;
    struct Case {
        const char* name;
        RenderSettings s;
        Lod lod = Lod::Full;
    };
    for (const Case& c : {Case{"unshaded", settings()}, Case{"shaded", settings(true)}, Case{"step doubling", stepDoubling},
                          Case{"iso-surface", iso}, Case{"shaded, footprint level of detail", settings(true), Lod::Footprint}})
    for (const char* name : {"zfp:3", "q8", "q16"}) {
        const GpuCodec codec = GpuCodec::parse(name);
        SCOPED_TRACE(name);
        // Both decode alike (zfp: the same GLSL, libzfp's values bit for bit, checked above; q:
        // min + code * step without fused multiply-add, in the decode pass or per corner) and
        // interpolate alike, so the images differ by float rounding of the coordinates (as the
        // pool-independence tests: 1e-5). Under step doubling such rounding may flip a step's
        // acceptance, which changes the ray by about that step's error estimate, at most the
        // tolerance.
        const double bound = c.s.integrator.kind == IntegratorKind::StepDoubling ? c.s.integrator.tolerance : 1e-5;
        BrickedRaycaster cached(*store, tf(), c.s, c.lod, kBig, kBig, nullptr, codec);
        const auto expected = cached.castPoints(frame, pts);
        BrickedRaycaster direct(*store, tf(), c.s, c.lod, kBig, kBig, nullptr, codec, GpuDecode::Direct);
        EXPECT_LE(maxColorDiff(direct.castPoints(frame, pts), expected), bound) << c.name;
        const OutOfCoreStats& st = direct.stats();
        EXPECT_EQ(st.bricksDecoded, 0u) << c.name;  // no decoded tier: the pool's slots hold payloads or codes
        EXPECT_EQ(st.compressedSlots, 0) << c.name;
        EXPECT_EQ(st.blocksDecoded > 0, codec.kind == GpuCodec::Kind::Zfp) << c.name;
        EXPECT_EQ(st.compressedBytesUploaded, st.bricksLoaded * codec.payloadBytes(e)) << c.name;
        if (codec.kind != GpuCodec::Kind::Zfp) {
            // Codes as 8- or 16-bit texels: the budget holds 4x or 2x the slots of float bricks
            // (less what a grid of slots in whole rows leaves over).
            const double floats = double(kBig) / (double(e) * e * e * 4);
            EXPECT_GE(double(st.gpuSlots), 0.99 * floats * (codec.kind == GpuCodec::Kind::Q8 ? 4 : 2)) << c.name;
        }
        // A pool of the fewest payload slots: rays wait for bricks and come back to them, and
        // the image stays the same (q8 shaded: within the 2e-3 the cached pool test explains,
        // its plateaus amplifying the rounding of general against fast steps, which a small pool
        // mixes differently).
        BrickedRaycaster least(*store, tf(), c.s, c.lod, BrickPool::kMinSlots * codec.payloadBytes(e), kBig, nullptr,
                               codec, GpuDecode::Direct);
        const bool plateaus = codec.kind == GpuCodec::Kind::Q8 && c.s.effects.shading;
        EXPECT_LE(maxColorDiff(least.castPoints(frame, pts), expected), plateaus ? std::max(bound, 2e-3) : bound) << c.name;
        EXPECT_GT(least.stats().bricksLoaded, st.bricksLoaded) << c.name;
    }
    // Raw bricks have nothing to decode.
    EXPECT_THROW(BrickedRaycaster(*store, tf(), settings(), Lod::Full, kBig, kBig, nullptr, GpuCodec{}, GpuDecode::Direct),
                 ValueError);
}

TEST_F(GpuCodecs, QuantisedBricksDecodeOnTheGpuAsOnTheCpuBitForBit)
{
    BC_REQUIRE_GL();
    auto store = makeStore(generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32));
    const int e = store->info().edge();
    const std::size_t n = std::size_t(e) * e * e;
    for (const char* name : {"q8", "q16"}) {
        const GpuCodec codec = GpuCodec::parse(name);
        const auto& set = store->payloads(codec);
        // Every coded brick's payload, one after another, decoded side by side along x.
        std::vector<std::uint8_t> words, bytes;
        std::vector<BrickDecoder::Job> jobs;
        std::vector<std::size_t> records;
        for (std::size_t r = 0; r < set.records.size(); ++r) {
            if (set.records[r].kind != PayloadKind::Coded) continue;
            store->readPayload(codec, r, bytes);
            jobs.push_back({std::uint32_t(words.size() / 4), {int(jobs.size()) * e, 0, 0}, set.records[r].qMin, set.records[r].qStep});
            words.insert(words.end(), bytes.begin(), bytes.end());
            records.push_back(r);
        }
        ASSERT_GE(jobs.size(), 8u);
        gl::Buffer buffer = gl::Buffer::create(words.size(), words.data());
        const int w = int(jobs.size()) * e;
        gl::Texture3D atlas = gl::Texture3D::create(GL_R32F, w, e, e, GL_RED, GL_FLOAT, nullptr);
        BrickDecoder(codec, e).decode(buffer.name(), atlas.name(), jobs);
        std::vector<float> got(std::size_t(w) * e * e), want(n);
        glGetTextureImage(atlas.name(), 0, GL_RED, GL_FLOAT, GLsizei(got.size() * 4), got.data());
        for (std::size_t j = 0; j < jobs.size(); ++j) {
            store->readDecoded(codec, records[j], want.data());
            for (std::size_t i = 0; i < n; ++i) {
                const std::size_t x = i % std::size_t(e), y = (i / std::size_t(e)) % std::size_t(e), z = i / (std::size_t(e) * e);
                const float g = got[(z * std::size_t(e) + y) * std::size_t(w) + j * std::size_t(e) + x];
                ASSERT_EQ(0, std::memcmp(&g, &want[i], 4)) << name << " brick " << records[j] << " voxel " << i << ": gpu " << g
                                                            << " cpu " << want[i];
            }
        }
    }
}

/// The largest slope |dy/dv| of a piecewise-linear transfer function channel.
double lipschitz(const TransferFunction& tf, const std::function<double(const TfPoint&)>& f)
{
    double l = 0;
    const auto& p = tf.points();
    for (std::size_t i = 1; i < p.size(); ++i) l = std::max(l, std::abs(f(p[i]) - f(p[i - 1])) / (p[i].value - p[i - 1].value));
    return l;
}

TEST_F(GpuCodecs, LossyImagesStayWithinWhatTheRecordedErrorAllows)
{
    BC_REQUIRE_GL();
    auto store = mlStore();
    const CameraFrame& frame = mFrame;
    const std::vector<glm::vec2>& pts = mPoints;
    const RenderSettings s = settings(false);
    const TransferFunction t = tf();
    BrickedRaycaster raw(*store, t, s, Lod::Full, kBig, kBig);
    const auto lossless = raw.castPoints(frame, pts);
    // With values off by at most e, emission E and absorption A off by at most L_E e and L_A e:
    // I = int E T ds changes by at most l L_E e + E_max L_A e l^2 / 2 over a ray of length l
    // (|dT| <= the change of the optical depth), opacity 1 - T by at most l L_A e. l <= sqrt(3)
    // in the unit box; float rounding adds the lossless floor (1e-5 here).
    const double lE = lipschitz(t, [](const TfPoint& p) { return std::max({p.emission[0], p.emission[1], p.emission[2]}); });
    const double lA = lipschitz(t, [](const TfPoint& p) { return p.absorption; });
    double eMax = 0;
    for (const TfPoint& p : t.points()) eMax = std::max({eMax, p.emission[0], p.emission[1], p.emission[2]});
    const double l = std::sqrt(3.0);
    for (const char* name : {"zfp:8", "q16", "q8"}) {
        const GpuCodec codec = GpuCodec::parse(name);
        const double e = store->payloads(codec).info.maxError;
        const double bound = std::max(l * lE * e + eMax * lA * e * l * l / 2, l * lA * e) + 1e-5;
        BrickedRaycaster br(*store, t, s, Lod::Full, kBig, kBig, nullptr, codec);
        const double d = maxColorDiff(br.castPoints(frame, pts), lossless);
        EXPECT_LE(d, bound) << name << " error " << e;
        EXPECT_GT(d, 0.0) << name;
    }
}

TEST_F(GpuCodecs, BricksWithNanKeepTheirGridAndRenderAsTheReferenceSays)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32);
    v.set(5, 6, 7, std::numeric_limits<float>::quiet_NaN());
    v.set(17, 12, 3, std::numeric_limits<float>::infinity());
    auto store = makeStore(v, "nan.bcs");
    const GpuCodec codec = GpuCodec::parse("zfp:8");
    EXPECT_GE(store->payloads(codec).info.grid, 2u);
    const CameraFrame frame = CameraFrame::make(defaultCamera(), 24, 24);
    const std::vector<glm::vec2> pts = pixelCentres(24, 24);
    const RenderSettings s = settings(false);
    BrickedRaycaster raw(*store, tf(), s, Lod::Full, kBig, kBig);
    const double floor = maxColorDiff(raw.castPoints(frame, pts), reference(*store, GpuCodec{}, s, frame, pts));
    BrickedRaycaster br(*store, tf(), s, Lod::Full, kBig, kBig, nullptr, codec);
    const auto image = br.castPoints(frame, pts);
    for (const RayOutput& o : image)
        for (int k = 0; k < 4; ++k) ASSERT_TRUE(std::isfinite(o.color[k]));
    EXPECT_LE(maxColorDiff(image, reference(*store, codec, s, frame, pts)), std::max(2 * floor, 1e-5));
    // The grid bricks went through the host cache; the others were decoded.
    EXPECT_LT(br.stats().bricksDecoded, br.stats().bricksLoaded);
}

}  // namespace
}  // namespace brickcast
