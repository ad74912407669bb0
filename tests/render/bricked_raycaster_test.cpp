// SPDX-License-Identifier: MIT
// Out-of-core rendering equals in-core rendering of the same volume, whatever the pool size.
#include "render/bricked_raycaster.h"

#include "bricking/generators.h"
#include "core/error.h"
#include "render/gpu_raycaster.h"
#include "scene/scene.h"
#include "shaders/raycast_layout.h"
#include "testing/gl_fixture.h"
#include "testing/scenes.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"

#include <cmath>
#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

class OutOfCore : public testing::ScratchDirTest {
protected:
    std::unique_ptr<BrickStore> makeStore(const Volume& v, int brick, const std::string& name)
    {
        ConvertOptions opt;
        opt.brickSize = brick;
        opt.progress = false;
        auto src = volumeSource(v);
        std::string path = (mDir / name).string();
        convertToStore(*src, path, opt);
        return BrickStore::open(path);
    }

};

double maxDiff(const std::vector<RayOutput>& a, const std::vector<RayOutput>& b)
{
    double m = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
        for (int k = 0; k < 4; ++k) m = std::max(m, std::fabs(a[i].color[k] - b[i].color[k]));
    return m;
}

std::size_t slotBytes(const BrickStore& s)
{
    std::size_t e = std::size_t(s.info().edge());
    return e * e * e * (s.info().type == ValueType::U8 ? 1 : s.info().type == ValueType::U16 ? 2 : 4);
}

TEST_F(OutOfCore, EqualsInCoreForAnyPoolSizeBothIntegratorsWithAndWithoutShading)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("marschner-lobb", {40, 40, 40}, ValueType::F32);
    auto store = makeStore(v, 8, "ml.bcs");
    RenderVolume dense(readStoreLevel(*store, 0));
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.3, {0.1, 0.1, 0.2}, 0.5}, {0.6, {1.5, 0.8, 0.2}, 6}, {1.0, {3, 3, 3}, 20}});
    CameraFrame frame = CameraFrame::make(defaultCamera(), 40, 32);
    auto pts = pixelCentres(40, 32);
    for (IntegratorKind kind : {IntegratorKind::Fixed, IntegratorKind::StepDoubling})
        for (bool shading : {false, true}) {
            RenderSettings s;
            s.integrator.kind = kind;
            s.integrator.step = 1.0 / 100;
            s.integrator.hMin = 1.0 / 1024;
            s.integrator.hMax = 1.0 / 32;
            s.effects.shading = shading;
            GpuRaycaster inCore(dense, tf, s);
            auto reference = inCore.castPoints(frame, pts);

            // All of the working set, then 10 % of it, then the minimum pool.
            BrickedRaycaster all(*store, tf, s, Lod::Full, std::size_t(1) << 28, std::size_t(1) << 28);
            auto full = all.castPoints(frame, pts);
            const std::uint64_t workingSet = all.stats().bricksRequested;
            ASSERT_GT(workingSet, 50u);
            EXPECT_EQ(all.stats().bricksEvicted, 0u);
            EXPECT_LE(maxDiff(full, reference), 1e-5) << "all resident, shading " << shading;
            for (std::size_t slots : {std::size_t(workingSet / 10), std::size_t(BrickPool::kMinSlots)}) {
                slots = std::max<std::size_t>(slots, BrickPool::kMinSlots);
                BrickedRaycaster small(*store, tf, s, Lod::Full, slots * slotBytes(*store), std::size_t(1) << 28);
                EXPECT_LE(std::size_t(small.stats().gpuSlots), slots + slots / 2) << "the pool stays near its budget";
                auto out = small.castPoints(frame, pts);
                EXPECT_LE(maxDiff(out, reference), 1e-5) << slots << " slots, shading " << shading;
                EXPECT_GT(small.stats().bricksEvicted, 0u) << "a pool below the working set evicts";
                EXPECT_GT(small.stats().passes, all.stats().passes) << "and needs more passes";
                for (std::size_t i = 0; i < out.size(); ++i) {
                    ASSERT_EQ(out[i].samples, reference[i].samples) << "no sample is taken twice (ray " << i << ")";
                    ASSERT_EQ(out[i].lookups, reference[i].lookups);
                }
            }
        }
}

TEST_F(OutOfCore, EmptySpaceSkippingChangesCountersNotTheImage)
{
    BC_REQUIRE_GL();
    Volume v = generateVolume("ct-solid", {48, 48, 48}, ValueType::U8);
    auto store = makeStore(v, 8, "ct.bcs");
    RenderVolume dense(readStoreLevel(*store, 0));
    // Air (0) and the block (140) are transparent; only the steel liners (255) show.
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {150.0, {0, 0, 0}, 0}, {255.0, {2, 1.5, 1}, 12}});
    RenderSettings s;
    s.integrator.step = 1.0 / 120;
    CameraFrame frame = CameraFrame::make(defaultCamera(), 36, 36);
    auto pts = pixelCentres(36, 36);
    auto reference = GpuRaycaster(dense, tf, s).castPoints(frame, pts);
    BrickedRaycaster skip(*store, tf, s, Lod::Full, std::size_t(1) << 26, std::size_t(1) << 26);
    auto a = skip.castPoints(frame, pts);
    BrickedRaycaster noSkip(*store, tf, s, Lod::Full, std::size_t(1) << 26, std::size_t(1) << 26);
    noSkip.setEmptySkipping(false);
    auto b = noSkip.castPoints(frame, pts);
    EXPECT_LE(maxDiff(a, reference), 1e-5);
    EXPECT_LE(maxDiff(b, reference), 1e-5);
    EXPECT_GT(skip.stats().bricksSkipped, 0u);
    EXPECT_EQ(noSkip.stats().bricksSkipped, 0u);
    EXPECT_LT(skip.stats().bricksLoaded, noSkip.stats().bricksLoaded);
    // A transfer function change re-evaluates emptiness: everything visible, nothing empty.
    skip.setTransferFunction(TransferFunction({{0.0, {0.1, 0.1, 0.1}, 0.2}, {255.0, {1, 1, 1}, 4}}));
    EXPECT_EQ(skip.stats().bricksEmpty, 0u);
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
    EXPECT_THROW(BrickedRaycaster(*store, tf, iso, Lod::Full, 1 << 24, 1 << 24), ValueError);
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
        s.effects.shading = true;
        CameraFrame frame = CameraFrame::make(defaultCamera(), 32, 32);
        auto pts = pixelCentres(32, 32);
        auto reference = GpuRaycaster(dense, tf, s).castPoints(frame, pts);
        auto out = BrickedRaycaster(*store, tf, s, Lod::Full, 1 << 24, 1 << 24).castPoints(frame, pts);
        EXPECT_LE(maxDiff(out, reference), 1e-5) << valueTypeName(t);
        for (const auto& r : out)
            for (int k = 0; k < 4; ++k) ASSERT_TRUE(std::isfinite(r.color[k]));
    }
}

}  // namespace
}  // namespace brickcast
