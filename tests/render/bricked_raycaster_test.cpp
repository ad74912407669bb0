// SPDX-License-Identifier: MIT
// Out-of-core rendering equals in-core rendering of the same volume, whatever the pool size.
#include "render/bricked_raycaster.h"

#include "sources/generators.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "render/gpu_raycaster.h"
#include "app/progressive_render.h"
#include "scene/scene.h"
#include "shaders/raycast_layout.h"
#include "testing/gl_fixture.h"
#include "testing/scenes.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

class OutOfCore : public testing::ScratchDirTest {
protected:
    std::unique_ptr<BrickStore> makeStore(const Volume& v, int brick, const std::string& name, int bricksPerFile = 256)
    {
        ConvertOptions opt;
        opt.brickSize = brick;
        opt.bricksPerFile = bricksPerFile;
        opt.progress = false;
        auto src = volumeSource(v);
        std::string path = (mDir / name).string();
        convertToStore(*src, path, opt);
        return BrickStore::open(path);
    }

    /// A 48^3 u8 CT-like solid as an 8^3-brick store and as a dense volume, with the settings, view
    /// and points the empty-space and constant-brick tests render it with.
    struct CtScene {
        std::unique_ptr<BrickStore> store;
        std::unique_ptr<RenderVolume> dense;
        RenderSettings settings;
        CameraFrame frame;
        std::vector<glm::vec2> points;
        /// The in-core image under @p tf: what every out-of-core render must equal.
        std::vector<RayOutput> reference(const TransferFunction& tf) const
        {
            return GpuRaycaster(*dense, tf, settings).castPoints(frame, points);
        }
    };
    /// The 40^3 Marschner-Lobb as an 8^3-brick store and as a dense volume, with the transfer
    /// function, view and points of the exactness tests.
    struct MlScene {
        std::unique_ptr<BrickStore> store;
        std::unique_ptr<RenderVolume> dense;
        TransferFunction tf;
        CameraFrame frame;
        std::vector<glm::vec2> points;
    };
    MlScene mlScene()
    {
        MlScene m;
        m.store = makeStore(generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32), 8, "ml.bcs");
        m.dense = std::make_unique<RenderVolume>(readStoreLevel(*m.store, 0));
        m.tf = TransferFunction({{0.0, {0, 0, 0}, 0}, {0.3, {0.1, 0.1, 0.2}, 0.5}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
        m.frame = CameraFrame::make(defaultCamera(), 40, 32);
        m.points = pixelCentres(40, 32);
        return m;
    }

    CtScene ctScene()
    {
        CtScene c{makeStore(generateVolume("ct-solid", {48, 48, 48}, ValueType::U8), 8, "ct.bcs"), nullptr,
                  RenderSettings{}, CameraFrame::make(defaultCamera(), 36, 36), pixelCentres(36, 36)};
        c.dense = std::make_unique<RenderVolume>(readStoreLevel(*c.store, 0));
        c.settings.integrator.step = 1.0 / 120;
        c.settings.filter = Filter::Exact;  // a u8 store: float weights in core and out of core alike
        return c;
    }
};

using testing::maxColorDiff;

/// Settings for the integrator and shading loops of the exactness tests: exact filtering, so in
/// core and out of core agree to float rounding (the texture unit's weights are only as exact as
/// its texture coordinate, which differs between a volume and an atlas).
RenderSettings loopSettings(IntegratorKind kind, bool shading, double step, double hMax)
{
    RenderSettings s;
    s.filter = Filter::Exact;
    s.integrator.kind = kind;
    s.integrator.step = step;
    s.integrator.hMin = 1.0 / 1024;
    s.integrator.hMax = hMax;
    s.effects.shading = shading;
    return s;
}

/// Every @p stride-th point of @p pts cast in a dispatch of its own: each ray alone in its SIMD
/// group, so none takes fast steps through empty space for its neighbours (raycast_points.comp,
/// BC_FAST_GROUP) and in core skips exactly the space the bricked kernel does.
std::vector<RayOutput> castAlone(GpuRaycaster& g, const CameraFrame& frame, const std::vector<glm::vec2>& pts,
                                 std::size_t stride)
{
    std::vector<RayOutput> out;
    for (std::size_t i = 0; i < pts.size(); i += stride) out.push_back(g.castPoints(frame, {pts[i]}).front());
    return out;
}

std::size_t slotBytes(const BrickStore& s)
{
    std::size_t e = std::size_t(s.info().edge());
    return e * e * e * (s.info().type == ValueType::U8 ? 1 : s.info().type == ValueType::U16 ? 2 : 4);
}

TEST_F(OutOfCore, EqualsInCoreForAnyPoolSizeBothIntegratorsWithAndWithoutShading)
{
    BC_REQUIRE_GL();
    const MlScene m = mlScene();
    const BrickStore* store = m.store.get();
    const RenderVolume& dense = *m.dense;
    const TransferFunction& tf = m.tf;
    const CameraFrame& frame = m.frame;
    const std::vector<glm::vec2>& pts = m.points;
    for (IntegratorKind kind : {IntegratorKind::Fixed, IntegratorKind::StepDoubling})
        for (bool shading : {false, true}) {
            RenderSettings s = loopSettings(kind, shading, 1.0 / 100, 1.0 / 32);
            GpuRaycaster inCore(dense, tf, s);
            auto reference = inCore.castPoints(frame, pts);

            // All of the working set, then 10 % of it, then the minimum pool.
            BrickedRaycaster all(*store, tf, s, Lod::Full, std::size_t(1) << 28, std::size_t(1) << 28);
            auto full = all.castPoints(frame, pts);
            const std::uint64_t workingSet = all.stats().bricksRequested;
            ASSERT_GT(workingSet, 50u);
            EXPECT_EQ(all.stats().bricksEvicted, 0u);
            EXPECT_LE(maxColorDiff(full, reference), 1e-5) << "all resident, shading " << shading;
            for (std::size_t slots : {std::size_t(workingSet / 10), std::size_t(BrickPool::kMinSlots)}) {
                slots = std::max<std::size_t>(slots, BrickPool::kMinSlots);
                BrickedRaycaster small(*store, tf, s, Lod::Full, slots * slotBytes(*store), std::size_t(1) << 28);
                EXPECT_LE(std::size_t(small.stats().gpuSlots), slots + slots / 2) << "the pool stays near its budget";
                auto out = small.castPoints(frame, pts);
                EXPECT_LE(maxColorDiff(out, reference), 1e-5) << slots << " slots, shading " << shading;
                EXPECT_GT(small.stats().bricksEvicted, 0u) << "a pool below the working set evicts";
                EXPECT_GT(small.stats().passes, all.stats().passes) << "and needs more passes";
                // Against the pool that holds the working set (an in-core batch may also sample
                // empty space while its SIMD group runs; this transfer function leaves none).
                for (std::size_t i = 0; i < out.size(); ++i) {
                    ASSERT_EQ(out[i].samples, full[i].samples) << "no sample is taken twice (ray " << i << ")";
                    ASSERT_EQ(out[i].lookups, full[i].lookups);
                    ASSERT_LE(out[i].samples, reference[i].samples) << "ray " << i;
                }
            }
        }
}

TEST_F(OutOfCore, EmptySpaceSkippingChangesCountersNotTheImage)
{
    BC_REQUIRE_GL();
    const CtScene c = ctScene();
    // Air (0) and the block (140) are transparent; only the steel liners (255) show.
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {150.0, {0, 0, 0}, 0}, {255.0, {2, 1.5, 1}, 12}});
    auto reference = c.reference(tf);
    BrickedRaycaster skip(*c.store, tf, c.settings, Lod::Full, std::size_t(1) << 26, std::size_t(1) << 26);
    auto a = skip.castPoints(c.frame, c.points);
    BrickedRaycaster noSkip(*c.store, tf, c.settings, Lod::Full, std::size_t(1) << 26, std::size_t(1) << 26);
    noSkip.setEmptySkipping(false);
    auto b = noSkip.castPoints(c.frame, c.points);
    EXPECT_LE(maxColorDiff(a, reference), 1e-5);
    EXPECT_LE(maxColorDiff(b, reference), 1e-5);
    EXPECT_GT(skip.stats().bricksSkipped, 0u);
    EXPECT_EQ(noSkip.stats().bricksSkipped, 0u);
    EXPECT_LT(skip.stats().bricksLoaded, noSkip.stats().bricksLoaded);
    // A transfer function change re-evaluates emptiness: everything visible, nothing empty.
    skip.setTransferFunction(TransferFunction({{0.0, {0.1, 0.1, 0.1}, 0.2}, {255.0, {1, 1, 1}, 4}}));
    EXPECT_EQ(skip.stats().bricksEmpty, 0u);
}

TEST_F(OutOfCore, ATransferFunctionOfAnotherSizeTakesItsKernelAndStillEqualsInCore)
{
    // The kernel compiles the number of points a sample is compared with (4, 8, a loop beyond);
    // a new function of another size switches the kernels (and the stand-ins' one), and the image
    // still equals in core's under it, through a pool of a quarter of the bricks.
    BC_REQUIRE_GL();
    const CtScene c = ctScene();
    auto ramp = [](int count) {
        std::vector<TfPoint> pts;
        for (int k = 0; k < count; ++k)
            pts.push_back({255.0 * k / (count - 1), {0.1 * (k % 3), 0.02 * k * k, 0.2 * (k % 2)}, 0.1 * k * k});
        return TransferFunction(pts);
    };
    BrickedRaycaster small(*c.store, ramp(3), c.settings, Lod::Full, 64 * slotBytes(*c.store), std::size_t(1) << 26);
    BrickedRaycaster full(*c.store, ramp(3), c.settings, Lod::Full, std::size_t(1) << 26, std::size_t(1) << 26);
    for (int count : {10, 7, 3}) {
        const TransferFunction tf = ramp(count);
        const auto reference = c.reference(tf);
        small.setTransferFunction(tf);
        EXPECT_LE(maxColorDiff(small.castPoints(c.frame, c.points), reference), 1e-5) << count << " points";
        // A preview, every brick resident: the stand-in kernel, which stands in for nothing.
        full.setTransferFunction(tf);
        full.castPoints(c.frame, c.points);
        std::vector<std::size_t> requested;
        EXPECT_LE(maxColorDiff(full.castPointsPreview(c.frame, c.points, requested), reference), 1e-5) << count << " points";
        EXPECT_TRUE(requested.empty());
    }
}

TEST_F(OutOfCore, ConstantBricksTakeNoSlotAndAreNeverLoaded)
{
    BC_REQUIRE_GL();
    // CT-like: air and the block's inside make whole bricks of one value, here all visible.
    const CtScene c = ctScene();
    TransferFunction tf({{0.0, {0.2, 0.3, 0.4}, 0.5}, {140.0, {0.8, 0.5, 0.2}, 2}, {255.0, {2, 1.5, 1}, 12}});
    auto reference = c.reference(tf);
    BrickedRaycaster all(*c.store, tf, c.settings, Lod::Full, std::size_t(1) << 26, std::size_t(1) << 26);
    EXPECT_LE(maxColorDiff(all.castPoints(c.frame, c.points), reference), 1e-5);
    const OutOfCoreStats& st = all.stats();
    EXPECT_GT(st.constantBricks, 0u);
    EXPECT_EQ(st.bricksEmpty, 0u);
    // Every brick with voxels is loaded once; the constant ones never.
    EXPECT_EQ(st.bricksLoaded, st.bricksUsed - st.constantBricks);
    EXPECT_EQ(all.pool().residentRecords().size(), st.bricksLoaded);
    // The smallest pool still gives the same image.
    BrickedRaycaster small(*c.store, tf, c.settings, Lod::Full, BrickPool::kMinSlots * slotBytes(*c.store), std::size_t(1) << 26);
    EXPECT_LE(maxColorDiff(small.castPoints(c.frame, c.points), reference), 1e-5);
    EXPECT_GT(small.stats().bricksEvicted, 0u);
}

TEST_F(OutOfCore, HostCacheStaysWithinItsBudget)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {32, 32, 32}, ValueType::F32);
    auto store = makeStore(v, 8, "h.bcs");
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {1.0, {1, 1, 1}, 5}});
    RenderSettings s;
    const std::size_t e = std::size_t(store->info().edge());
    const std::size_t hostBudget = 30 * e * e * e * 4;  // 30 decompressed bricks
    BrickedRaycaster br(*store, tf, s, Lod::Full, 40 * slotBytes(*store), hostBudget);
    br.castPoints(CameraFrame::make(defaultCamera(), 32, 32), pixelCentres(32, 32));
    const OutOfCoreStats& st = br.stats();
    EXPECT_GT(st.hostMisses, 30u) << "more bricks than the host cache holds";
    EXPECT_EQ(st.bytesDecompressed, st.hostMisses * e * e * e * 4);
    EXPECT_LE(std::uint64_t(st.gpuSlots) * slotBytes(*store), 40 * slotBytes(*store));
    // The budgets hold by the counters, with a working set larger than both.
    EXPECT_GT(st.bricksUsed, 40u);
    EXPECT_GT(st.hostPeakBytes, 0u);
    EXPECT_LE(st.hostPeakBytes, hostBudget);
}

TEST_F(OutOfCore, BadBudgetsEffectsAndCorruptBricksAreClearErrors)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32);
    auto store = makeStore(v, 8, "b.bcs");
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {1.0, {1, 1, 1}, 5}});
    RenderSettings s;
    try {
        BrickedRaycaster br(*store, tf, s, Lod::Full, 1000, 1 << 20);
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("needs at least 24 slots"), std::string::npos) << e.what();
    }
    RenderSettings iso = s;
    iso.effects.isoSurface = true;
    iso.integrator.step = 0.5;  // longer than a brick: the crossing's bricks would not fit the limit
    try {
        BrickedRaycaster br(*store, tf, iso, Lod::Full, 1 << 24, 1 << 24);
        FAIL();
    } catch (const ValueError& e) {
        EXPECT_NE(std::string(e.what()).find("spans more than B - 2 = 6 voxels"), std::string::npos) << e.what();
    }
    // Corrupt the brick file: the render stops with an error naming a brick.
    std::string vdb = (fs::path(store->path()) / store->info().files[0]).string();
    std::string storePath = store->path();
    store.reset();
    {
        std::fstream f(vdb, std::ios::in | std::ios::out | std::ios::binary);
        f.seekp(std::streamoff(fs::file_size(vdb) / 3));
        std::string junk(256, '\x33');
        f.write(junk.data(), std::streamsize(junk.size()));
    }
    auto corrupt = BrickStore::open(storePath);
    BrickedRaycaster br(*corrupt, tf, s, Lod::Full, 1 << 24, 1 << 24);
    try {
        br.castPoints(CameraFrame::make(defaultCamera(), 24, 24), pixelCentres(24, 24));
        FAIL() << "a corrupt brick must stop the render";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("brick L"), std::string::npos) << e.what();
    }
}

TEST_F(OutOfCore, U8StoresAndNonFiniteVoxelsMatchInCore)
{
    BC_REQUIRE_GL();
    for (ValueType t : {ValueType::U8, ValueType::F32}) {
        Volume v = generateVolume("marschner-lobb", {30, 30, 30}, t);
        if (t == ValueType::F32) {
            v.set(10, 10, 10, std::nan(""));
            v.set(20, 5, 7, INFINITY);
        }
        auto store = makeStore(v, 8, std::string("t") + valueTypeName(t) + ".bcs");
        RenderVolume dense(v);
        const double top = t == ValueType::U8 ? 255.0 : 1.0;
        TransferFunction tf({{0.0, {0, 0, 0}, 0}, {top, {1, 0.5, 0.2}, 8}});
        RenderSettings s;
        s.filter = Filter::Exact;  // the texture unit filters R8 with 8-bit weights
        s.effects.shading = true;
        CameraFrame frame = CameraFrame::make(defaultCamera(), 32, 32);
        auto pts = pixelCentres(32, 32);
        auto reference = GpuRaycaster(dense, tf, s).castPoints(frame, pts);
        auto out = BrickedRaycaster(*store, tf, s, Lod::Full, 1 << 24, 1 << 24).castPoints(frame, pts);
        EXPECT_LE(maxColorDiff(out, reference), 1e-5) << valueTypeName(t);
        for (const auto& r : out)
            for (int k = 0; k < 4; ++k) ASSERT_TRUE(std::isfinite(r.color[k]));
    }
}

std::vector<RayOutput> renderInCore(const Volume& v, const TransferFunction& tf, const RenderSettings& s,
                                    const CameraFrame& frame, const std::vector<glm::vec2>& pts)
{
    RenderVolume dense(v);
    return GpuRaycaster(dense, tf, s).castPoints(frame, pts);
}

TEST_F(OutOfCore, PreviewStandsInWithCoarserLevelsThenConvergesToTheExactImage)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {64, 64, 64}, ValueType::F32);
    auto store = makeStore(v, 8, "p.bcs");
    const int top = int(store->info().levels.size()) - 1;
    ASSERT_EQ(top, 3);
    // Nowhere transparent, so no brick is empty and every missing one needs a stand-in.
    TransferFunction tf({{0.0, {0.05, 0.05, 0.1}, 0.1}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
    RenderSettings s;
    s.integrator.step = 1.0 / 128;
    CameraFrame frame = CameraFrame::make(defaultCamera(), 32, 28);
    auto pts = pixelCentres(32, 28);
    auto exact = renderInCore(v, tf, s, frame, pts);

    BrickedRaycaster br(*store, tf, s, Lod::Full, std::size_t(1) << 28, std::size_t(1) << 28);
    std::vector<std::size_t> requested;
    auto cold = br.castPointsPreview(frame, pts, requested);
    // Cold, only the coarsest level is resident: the preview is the in-core image of that level.
    EXPECT_LE(maxColorDiff(cold, renderInCore(readStoreLevel(*store, top), tf, s, frame, pts)), 1e-5);
    std::size_t standIn = 0;
    for (const RayOutput& r : cold) {
        if (r.samples == 0) continue;
        ++standIn;
        EXPECT_TRUE(r.flags & BC_FLAG_STAND_IN);
        EXPECT_EQ(rayLevels(r.flags), std::make_pair(top, top));
    }
    ASSERT_GT(standIn, 100u);
    for (std::size_t r : requested) EXPECT_EQ(store->records()[r].level, 0u) << "rays ask for the level they want";

    // Load what the rays asked for and look again, as the viewer does, until nothing is missing.
    int rounds = 0;
    std::vector<RayOutput> now = cold;
    while (!requested.empty() && rounds < 10) {
        EXPECT_GT(br.loadBricks(requested), 0u);
        now = br.castPointsPreview(frame, pts, requested);
        ++rounds;
    }
    EXPECT_TRUE(requested.empty());
    EXPECT_LE(maxColorDiff(now, exact), 1e-5) << "after " << rounds << " rounds";
    for (const RayOutput& r : now) {
        EXPECT_FALSE(r.flags & BC_FLAG_STAND_IN);
        if (r.samples) EXPECT_EQ(rayLevels(r.flags), std::make_pair(0, 0));
        else EXPECT_EQ(rayLevels(r.flags), std::make_pair(-1, -1));
    }
    // The exact path reports level 0 and never stands in.
    for (const RayOutput& r : br.castPoints(frame, pts)) EXPECT_FALSE(r.flags & BC_FLAG_STAND_IN);
}

TEST_F(OutOfCore, FootprintLodReadsTheLevelWhoseVoxelSpansAPixel)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {64, 64, 64}, ValueType::F32);
    auto store = makeStore(v, 8, "f.bcs");
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
    RenderSettings s;
    s.integrator.step = 1.0 / 128;
    // Orthographic over the unit box: a pixel spans 64 / N level-0 voxels. The rule picks the
    // coarsest level whose voxel is not larger than that: floor(log2(64 / N)).
    for (auto [pixels, level] : {std::pair{48, 0}, std::pair{24, 1}, std::pair{12, 2}}) {
        CameraFrame frame = CameraFrame::make(testing::orthoDownZ(1.0), pixels, pixels);
        auto pts = pixelCentres(pixels, pixels);
        BrickedRaycaster br(*store, tf, s, Lod::Footprint, std::size_t(1) << 26, std::size_t(1) << 26);
        auto out = br.castPoints(frame, pts);
        EXPECT_LE(maxColorDiff(out, renderInCore(readStoreLevel(*store, level), tf, s, frame, pts)), 1e-5) << pixels;
        for (const RayOutput& r : out)
            if (r.samples) {
                ASSERT_EQ(rayLevels(r.flags), std::make_pair(level, level)) << pixels;
            }
        for (std::size_t r = 0; r < store->records().size(); ++r)
            if (br.pool().resident(r)) {
                EXPECT_EQ(store->records()[r].level, std::uint32_t(level));
            }
    }
}

TEST_F(OutOfCore, TolerateMissingMarksTheRaysThatCrossedAnUnreadableBrick)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {32, 32, 32}, ValueType::F32);
    auto store = makeStore(v, 8, "m.bcs", 4);  // 4 bricks per file: one bad file hides a few bricks
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {1.0, {1, 0.6, 0.3}, 6}});
    RenderSettings s;
    s.integrator.step = 1.0 / 64;
    CameraFrame frame = CameraFrame::make(defaultCamera(), 32, 32);
    auto pts = pixelCentres(32, 32);
    auto reference = renderInCore(v, tf, s, frame, pts);
    const std::string path = store->path();
    const std::string bad = (fs::path(path) / store->info().files[3]).string();
    store.reset();
    fs::resize_file(bad, fs::file_size(bad) / 2);  // truncated
    auto damaged = BrickStore::open(path);

    BrickedRaycaster strict(*damaged, tf, s, Lod::Full, 1 << 24, 1 << 24);
    try {
        strict.castPoints(frame, pts);
        FAIL() << "an unreadable brick stops the render by default";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("brick L0"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
    BrickedRaycaster tolerant(*damaged, tf, s, Lod::Full, 1 << 24, 1 << 24);
    tolerant.setTolerateMissing(true);
    auto out = tolerant.castPoints(frame, pts);
    ASSERT_FALSE(tolerant.failedBricks().empty());
    for (const FailedBrick& f : tolerant.failedBricks()) {
        EXPECT_EQ(damaged->records()[f.record].file, 3u);
        EXPECT_NE(f.message.find("brick L0"), std::string::npos) << f.message;
    }
    std::size_t marked = 0, clean = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
        for (int k = 0; k < 4; ++k) ASSERT_TRUE(std::isfinite(out[i].color[k]));
        if (out[i].flags & BC_FLAG_MISSING) {
            ++marked;
        } else {
            ++clean;
            // A ray that never read the lost bricks is exact.
            for (int k = 0; k < 4; ++k) ASSERT_NEAR(out[i].color[k], reference[i].color[k], 1e-5) << "ray " << i;
        }
    }
    EXPECT_GT(marked, 0u);
    EXPECT_GT(clean, marked) << "only the rays through the lost bricks are marked";
}

TEST_F(OutOfCore, AStoreChangedOnDiskWhileOpenIsDetected)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {16, 16, 16}, ValueType::F32);
    auto store = makeStore(v, 8, "c.bcs");
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {1.0, {1, 1, 1}, 5}});
    RenderSettings s;
    CameraFrame frame = CameraFrame::make(defaultCamera(), 8, 8);
    BrickedRaycaster br(*store, tf, s, Lod::Full, 1 << 24, 1 << 24);
    br.castPoints(frame, pixelCentres(8, 8));
    const std::string brickFile = (fs::path(store->path()) / store->info().files[0]).string();
    fs::last_write_time(brickFile, fs::last_write_time(brickFile) + std::chrono::seconds(5));
    try {
        br.castPoints(frame, pixelCentres(8, 8));
        FAIL() << "a rewritten brick file must be noticed";
    } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("changed on disk"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find(brickFile), std::string::npos) << e.what();
    }
    // Opening it again accepts the new state.
    auto again = BrickStore::open(store->path());
    EXPECT_NO_THROW(again->checkUnchanged());
    fs::remove(fs::path(store->path()) / "manifest.json");
    EXPECT_THROW(again->checkUnchanged(), FormatError);
}

TEST_F(OutOfCore, AnInterruptStopsTheRenderBetweenPassesAndLeavesItUsable)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32);
    auto store = makeStore(v, 8, "i.bcs");
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {1.0, {1, 1, 1}, 5}});
    RenderSettings s;
    CameraFrame frame = CameraFrame::make(defaultCamera(), 16, 16);
    auto pts = pixelCentres(16, 16);
    BrickedRaycaster br(*store, tf, s, Lod::Full, std::size_t(BrickPool::kMinSlots) * slotBytes(*store), 1 << 24);
    interruptRequested().store(true);
    EXPECT_THROW(br.castPoints(frame, pts), Interrupted);
    clearInterrupt();
    EXPECT_LE(maxColorDiff(br.castPoints(frame, pts), renderInCore(v, tf, s, frame, pts)), 1e-5);
}

/// The sampler on the 32^3 Marschner-Lobb volume in core and as @p store, to pixel accuracy (so
/// the reconstruction is the full image), with a pool below the working set.
struct SamplerCase {
    Scene dense, bricked;
    SamplerOptions so;
    app::OutOfCoreOptions budgets;
    SamplerCase(const BrickStore& store, const TransferFunction& tf)
    {
        dense.volume.generator = "marschner-lobb";
        dense.volume.dims = {32, 32, 32};
        dense.transferFunction = tf;
        dense.camera = defaultCamera();
        dense.width = 32;
        dense.height = 32;
        dense.settings.integrator.step = 1.0 / 64;
        bricked = dense;
        bricked.volume.kind = VolumeSource::Kind::Store;
        bricked.volume.store = store.path();
        so.tolerance = 0;
        so.m = 64;
        budgets.gpuBudgetBytes = 40 * slotBytes(store);
    }
};

TEST_F(OutOfCore, TheAdaptiveSamplerRunsOnStoresAndKeepsItsCachesAcrossRestarts)
{
    BC_REQUIRE_GL();
    auto store = makeStore(generateVolume("marschner-lobb", {32, 32, 32}, ValueType::F32), 8, "s.bcs");
    SamplerCase c(*store, TransferFunction({{0.0, {0, 0, 0}, 0}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}}));
    const Scene &dense = c.dense, &bricked = c.bricked;
    const SamplerOptions so = c.so;
    app::ProgressiveRender a(so), b(so, false, c.budgets);
    a.begin(dense, dense.camera);
    b.begin(bricked, bricked.camera);
    ASSERT_NE(b.outOfCore(), nullptr);
    // The harness compiles the kernels before it times a run: that casts nothing and loads no
    // brick, and the images below still equal each other.
    a.compileKernels();
    b.compileKernels();
    EXPECT_EQ(b.outOfCore()->stats().passes, 0u);
    EXPECT_EQ(b.outOfCore()->stats().bricksLoaded, 0u);
    EXPECT_EQ(b.outOfCore()->stats().raycastSeconds, 0.0);
    while (!a.done()) a.step();
    while (!b.done()) b.step();
    const auto& ia = a.sampler().image();
    const auto& ib = b.sampler().image();
    double m = 0;
    for (std::size_t i = 0; i < ia.size(); ++i)
        for (int k = 0; k < 4; ++k) m = std::max(m, std::fabs(ia[i][k] - ib[i][k]));
    EXPECT_LE(m, 1e-5);
    EXPECT_GT(b.outOfCore()->stats().bricksEvicted, 0u);
    // A transfer-function change restarts the sampler on the same driver and caches.
    const BrickedRaycaster* driver = b.outOfCore();
    const std::uint64_t misses = driver->stats().hostMisses;
    Scene recoloured = bricked;
    recoloured.transferFunction = TransferFunction({{0.0, {0.1, 0, 0}, 0.5}, {1.0, {1, 1, 1}, 8}});
    b.begin(recoloured, recoloured.camera);
    EXPECT_EQ(b.outOfCore(), driver);
    EXPECT_EQ(b.sampler().last().iteration, 0);
    b.step();
    EXPECT_GT(driver->stats().hostHits, 0u) << "bricks come from the host cache after the restart";
    EXPECT_GE(driver->stats().hostMisses, misses);
}

TEST_F(OutOfCore, TheStreamingSamplerShowsCoarserLevelsFirstAndEndsOnTheExactImage)
{
    BC_REQUIRE_GL();
    auto store = makeStore(generateVolume("marschner-lobb", {32, 32, 32}, ValueType::F32), 8, "st.bcs");
    const int top = int(store->info().levels.size()) - 1;
    // Nowhere transparent, so every missing brick needs a stand-in.
    SamplerCase c(*store, TransferFunction({{0.0, {0.05, 0.05, 0.1}, 0.2}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}}));
    const Scene &dense = c.dense, &bricked = c.bricked;
    const SamplerOptions so = c.so;
    c.budgets.streaming = true;
    app::ProgressiveRender a(so), b(so, false, c.budgets);
    a.begin(dense, dense.camera);
    b.begin(bricked, bricked.camera);
    ASSERT_NE(b.streaming(), nullptr);

    // Cold: the first call returns the coarsest level's values as stand-ins.
    EXPECT_FALSE(b.advance(Clock::now()));
    ASSERT_TRUE(b.sampler().provisional());
    RenderVolume coarsest(readStoreLevel(*store, top));
    GpuRaycaster gpu(coarsest, dense.transferFunction, dense.settings);
    app::GpuPointEvaluator coarseEval(gpu, CameraFrame::make(dense.camera, 32, 32));
    AdaptiveSampler coarse(32, 32, so, coarseEval);
    coarse.step();
    double d = 0;
    for (std::size_t i = 0; i < coarse.image().size(); ++i)
        for (int k = 0; k < 4; ++k) d = std::max(d, std::fabs(coarse.image()[i][k] - b.sampler().image()[i][k]));
    EXPECT_LE(d, 1e-5) << "the first image is the initial grid on the coarsest level";

    // Slices of a few milliseconds until done: the same image as the in-core sampler.
    while (!a.done()) a.step();
    int calls = 0;
    while (!b.done() && calls < 100000) {
        b.advance(Clock::now() + std::chrono::milliseconds(2));
        ++calls;
    }
    ASSERT_TRUE(b.done());
    EXPECT_FALSE(b.sampler().provisional());
    d = 0;
    for (std::size_t i = 0; i < a.sampler().image().size(); ++i)
        for (int k = 0; k < 4; ++k) d = std::max(d, std::fabs(a.sampler().image()[i][k] - b.sampler().image()[i][k]));
    EXPECT_LE(d, 1e-5);
    EXPECT_EQ(b.sampler().last().rays, a.sampler().last().rays);
    EXPECT_GT(b.outOfCore()->stats().bricksEvicted, 0u) << "the pool was smaller than the working set";
    EXPECT_GT(b.streaming()->previewPasses(), 1u);
}

TEST_F(OutOfCore, IsoSurfacesEqualInCoreForAnyPoolSizeWithEmptySpaceSkipping)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("sdf", {40, 40, 40}, ValueType::F32);
    auto store = makeStore(v, 8, "iso.bcs");
    RenderVolume dense(readStoreLevel(*store, 0));
    // Transparent everywhere but a thin shell, so most bricks are empty and only the iso value keeps
    // the surface's bricks in.
    const double lo = store->info().valueMin, hi = store->info().valueMax;
    TransferFunction tf({{lo, {0, 0, 0}, 0}, {lo + 0.8 * (hi - lo), {0, 0, 0}, 0}, {hi, {0.4, 0.6, 1.0}, 3}});
    CameraFrame frame = CameraFrame::make(defaultCamera(), 36, 30);
    auto pts = pixelCentres(36, 30);
    // Also with the rays' error estimates (unshaded): the companion rule and the step-doubling
    // sums carry across suspended rays and skipped space as in core.
    for (IntegratorKind kind : {IntegratorKind::Fixed, IntegratorKind::StepDoubling})
        for (int variant = 0; variant < 3; ++variant) {
            const bool shading = variant == 1, estimates = variant == 2;
            RenderSettings s = loopSettings(kind, shading, 1.0 / 90, 1.0 / 20);
            s.effects.isoSurface = true;
            s.iso.value = 0.0;
            s.estimates = estimates;
            // In core skips blocks of the store's brick size, so both skip the same space.
            GpuRaycaster inCore(dense, tf, s);
            inCore.setEmptySkipping(true, store->info().brickSize);
            auto reference = inCore.castPoints(frame, pts);
            std::size_t hits = 0, estimated = 0;
            for (const RayOutput& r : reference) {
                hits += (r.flags & BC_FLAG_HIT_ISO) ? 1 : 0;
                estimated += r.rayError > 0 ? 1 : 0;
            }
            ASSERT_GT(hits, 100u);
            if (estimates) {
                ASSERT_GT(estimated, 100u);
            }
            // A ray cast alone leaps wherever it may; in a SIMD group an in-core ray also samples
            // empty space while others of its group still run (fixed steps), never less.
            const std::vector<RayOutput> alone = castAlone(inCore, frame, pts, 3);
            std::vector<RayOutput> first;
            for (std::size_t slots : {std::size_t(4096), std::size_t(BrickPool::kMinSlots)}) {
                BrickedRaycaster br(*store, tf, s, Lod::Full, slots * slotBytes(*store), std::size_t(1) << 26);
                auto out = br.castPoints(frame, pts);
                EXPECT_LE(maxColorDiff(out, reference), 1e-5) << slots << " slots, variant " << variant;
                EXPECT_GT(br.stats().bricksSkipped, 0u) << "empty space is still skipped";
                if (first.empty()) first = out;
                for (std::size_t i = 0; i < out.size(); ++i) {
                    ASSERT_EQ(out[i].flags & 0xFFu, reference[i].flags & 0xFFu) << "ray " << i;
                    ASSERT_EQ(out[i].lookups, first[i].lookups) << "no lookup twice (ray " << i << ")";
                    ASSERT_LE(out[i].lookups, reference[i].lookups) << "ray " << i;
                    ASSERT_NEAR(out[i].rayError, reference[i].rayError, 1e-5) << slots << " slots, ray " << i;
                }
                for (std::size_t k = 0; k < alone.size(); ++k) {
                    const std::size_t i = 3 * k;
                    ASSERT_EQ(out[i].lookups, alone[k].lookups) << "the same space skipped (ray " << i << ")";
                    for (int c = 0; c < 4; ++c) ASSERT_EQ(alone[k].color[c], reference[i].color[c]) << "ray " << i;
                }
            }
        }
}

}  // namespace
}  // namespace brickcast

namespace brickcast {
namespace {

/// The point of frame's image plane (pixel units) whose orthographic ray passes through world x, y.
glm::vec2 orthoPoint(const CameraFrame& f, double x, double y)
{
    return {float((x / f.halfWidth + 1) * f.width / 2), float((1 - y / f.halfHeight) * f.height / 2)};
}

TEST_F(OutOfCore, RaysAlongBrickFacesThroughCornersAndFromInsideABrickEqualInCore)
{
    BC_REQUIRE_GL();
    // Each axis ends with a brick of one voxel (4 B + 1), so edge bricks are the odd ones out.
    Volume v = generateVolume("marschner-lobb", {33, 25, 17}, ValueType::F32);
    auto store = makeStore(v, 8, "odd.bcs");
    RenderVolume dense(readStoreLevel(*store, 0));
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.35, {0, 0, 0}, 0}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
    const glm::dvec3 lo = dense.boxMin(), size = dense.extent();
    const Dims d = v.dims();
    // World coordinate of the face between bricks b - 1 and b along an axis of n voxels.
    auto face = [](double boxLo, double extent, std::size_t n, int b) { return boxLo + extent * (8.0 * b) / double(n); };

    // Orthographic rays down z along brick faces in x, in y, and along the lines where they meet.
    CameraFrame ortho = CameraFrame::make(testing::orthoDownZ(1.0), 64, 64);
    std::vector<glm::vec2> along;
    for (int bx = 1; bx <= 4; ++bx)
        for (int by = 1; by <= 3; ++by) {
            const double fx = face(lo.x, size.x, d.x, bx), fy = face(lo.y, size.y, d.y, by);
            along.push_back(orthoPoint(ortho, fx, fy));
            along.push_back(orthoPoint(ortho, fx, fy + 0.013));
            along.push_back(orthoPoint(ortho, fx + 0.011, fy));
        }
    // A perspective ray through a brick corner exactly (the centre pixel of an odd image), and a
    // camera inside a brick looking across several.
    const glm::dvec3 corner(face(lo.x, size.x, d.x, 2), face(lo.y, size.y, d.y, 1), face(lo.z, size.z, d.z, 1));
    Camera atCorner;
    atCorner.position = {1.1, 0.9, 1.3};
    atCorner.lookAt = corner;
    Camera inside;
    inside.position = {0.04, -0.03, 0.05};
    inside.lookAt = {0.4, 0.3, -0.3};
    inside.fovY = 70;
    struct View {
        CameraFrame frame;
        std::vector<glm::vec2> points;
    };
    const std::vector<View> views = {{ortho, along},
                                      {CameraFrame::make(atCorner, 5, 5), pixelCentres(5, 5)},
                                      {CameraFrame::make(inside, 24, 20), pixelCentres(24, 20)}};
    for (IntegratorKind kind : {IntegratorKind::Fixed, IntegratorKind::StepDoubling})
        for (bool shading : {false, true}) {
            RenderSettings s = loopSettings(kind, shading, 1.0 / 70, 1.0 / 30);
            GpuRaycaster inCore(dense, tf, s);
            inCore.setEmptySkipping(true, store->info().brickSize);
            // Each view in core, as a batch and ray by ray: cast alone, an in-core ray skips the
            // space the bricked one does (in a SIMD group it may also sample empty space, see the
            // iso-surface test above).
            std::vector<std::vector<RayOutput>> references, alones;
            for (const View& view : views) {
                references.push_back(inCore.castPoints(view.frame, view.points));
                alones.push_back(castAlone(inCore, view.frame, view.points, 1));
            }
            for (std::size_t slots : {std::size_t(4096), std::size_t(BrickPool::kMinSlots)}) {
                BrickedRaycaster br(*store, tf, s, Lod::Full, slots * slotBytes(*store), std::size_t(1) << 26);
                for (std::size_t k = 0; k < views.size(); ++k) {
                    const std::vector<RayOutput>& reference = references[k];
                    const std::vector<RayOutput>& alone = alones[k];
                    auto out = br.castPoints(views[k].frame, views[k].points);
                    EXPECT_LE(maxColorDiff(out, reference), 1e-5) << "view " << k << " slots " << slots << " shading " << shading;
                    std::uint64_t samples = 0;
                    for (std::size_t i = 0; i < out.size(); ++i) {
                        ASSERT_EQ(out[i].samples, alone[i].samples) << "view " << k << " ray " << i;
                        ASSERT_EQ(out[i].lookups, alone[i].lookups) << "view " << k << " ray " << i;
                        for (int c = 0; c < 4; ++c) ASSERT_EQ(alone[i].color[c], reference[i].color[c]) << "view " << k << " ray " << i;
                        samples += out[i].samples;
                    }
                    EXPECT_GT(samples, 0u) << "view " << k;
                }
            }
        }
}

TEST_F(OutOfCore, TextureFilteringIsAsCloseToTheCpuReferenceAsInCore)
{
    BC_REQUIRE_GL();
    // The texture unit's weights are as exact as its texture coordinate, which differs between the
    // volume and the atlas: both stay within what the GLSL kernel guarantees against the CPU
    // reference (gpu_raycaster_test, 2e-3).
    const MlScene m = mlScene();
    for (bool shading : {false, true}) {
        RenderSettings s = loopSettings(IntegratorKind::Fixed, shading, 1.0 / 100, 1.0 / 32);
        s.filter = Filter::Texture;
        BrickedRaycaster br(*m.store, m.tf, s, Lod::Full, std::size_t(1) << 26, std::size_t(1) << 26);
        auto out = br.castPoints(m.frame, m.points);
        auto inCore = GpuRaycaster(*m.dense, m.tf, s).castPoints(m.frame, m.points);
        CpuRaycaster cpu(*m.dense, m.tf, s);
        double worstOut = 0, worstIn = 0;
        for (std::size_t i = 0; i < m.points.size(); ++i) {
            RayOutput c = cpu.cast(m.frame.ray(m.points[i].x, m.points[i].y));
            for (int k = 0; k < 4; ++k) {
                worstOut = std::max(worstOut, std::fabs(out[i].color[k] - c.color[k]));
                worstIn = std::max(worstIn, std::fabs(inCore[i].color[k] - c.color[k]));
            }
        }
        EXPECT_LE(worstOut, 2e-3) << "shading " << shading;
        EXPECT_LE(worstIn, 2e-3) << "shading " << shading;
    }
}

}  // namespace
}  // namespace brickcast
