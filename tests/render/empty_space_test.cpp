// SPDX-License-Identifier: MIT
// Empty-space skipping in core: block ranges cover what a sample in the block reads, and skipping
// changes no image while it takes fewer samples.
#include "render/empty_space.h"

#include "core/error.h"
#include "render/cpu_raycaster.h"
#include "render/gpu_raycaster.h"
#include "scene/scene.h"
#include "shaders/raycast_layout.h"
#include "sources/generators.h"
#include "testing/gl_fixture.h"
#include "testing/scenes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

namespace brickcast {
namespace {

TEST(BlockRanges, CoverEachBlockAndOneVoxelBeyondItsFaces)
{
    // Every voxel a distinct value, so each range names exactly the voxels it covers.
    Volume v(Dims{10, 7, 5}, ValueType::U16);
    for (std::size_t i = 0; i < v.voxelCount(); ++i) v.set(i, double((i * 7919) % 4001));
    for (int log2Size : {0, 2}) {
        const int S = 1 << log2Size;
        const BlockRanges r = blockRanges(v, log2Size);
        const glm::ivec3 nb((10 + S - 1) / S, (7 + S - 1) / S, (5 + S - 1) / S);
        ASSERT_EQ(r.blocks, nb);
        auto span = [S](int b, std::size_t n, std::size_t& a, std::size_t& e) {
            a = std::size_t(std::max(0, S * b - 1));
            e = std::min(n - 1, std::size_t(S * b + S));
        };
        for (int bz = 0; bz < nb.z; ++bz)
            for (int by = 0; by < nb.y; ++by)
                for (int bx = 0; bx < nb.x; ++bx) {
                    double lo = 1e9, hi = -1e9;
                    std::size_t x0, x1, y0, y1, z0, z1;
                    span(bx, 10, x0, x1), span(by, 7, y0, y1), span(bz, 5, z0, z1);
                    for (std::size_t z = z0; z <= z1; ++z)
                        for (std::size_t y = y0; y <= y1; ++y)
                            for (std::size_t x = x0; x <= x1; ++x)
                                lo = std::min(lo, v.value(x, y, z)), hi = std::max(hi, v.value(x, y, z));
                    const std::size_t k = std::size_t(bx + nb.x * (by + nb.y * bz));
                    EXPECT_EQ(r.min[k], lo) << S << ": " << bx << " " << by << " " << bz;
                    EXPECT_EQ(r.max[k], hi) << S << ": " << bx << " " << by << " " << bz;
                }
    }
}

TEST(BlockRanges, ReachAndLeapAreChessboardDistancesToTheNearestBlockOfTheOtherKind)
{
    BlockRanges r;
    r.blocks = glm::ivec3(5, 4, 3);
    r.min.assign(60, 0.5f);
    r.max.assign(60, 1.0f);
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.2, {0, 0, 0}, 0}, {0.5, {1, 1, 1}, 1}});
    std::size_t empty = 0;
    for (std::uint32_t d : r.reach(tf, RenderSettings{}, &empty)) EXPECT_EQ(d, BlockRanges::kUnbounded);
    EXPECT_EQ(empty, 0u);
    // Two transparent blocks: every other block's reach is its distance to the nearer one.
    const glm::ivec3 e1(1, 2, 0), e2(4, 0, 2);
    for (const glm::ivec3& e : {e1, e2}) r.min[std::size_t(e.x + 5 * (e.y + 4 * e.z))] = r.max[std::size_t(e.x + 5 * (e.y + 4 * e.z))] = 0.1f;
    auto cheb = [](const glm::ivec3& a, const glm::ivec3& b) {
        return std::max({std::abs(a.x - b.x), std::abs(a.y - b.y), std::abs(a.z - b.z)});
    };
    auto reach = r.reach(tf, RenderSettings{}, &empty);
    EXPECT_EQ(empty, 2u);
    for (int z = 0; z < 3; ++z)
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 5; ++x) {
                const glm::ivec3 c(x, y, z);
                const std::uint32_t w = reach[std::size_t(x + 5 * (y + 4 * z))];
                if (c == e1 || c == e2) EXPECT_EQ(w, BC_BLOCK_EMPTY | 1u) << "a visible block beside it";
                else EXPECT_EQ(w, std::uint32_t(std::min(cheb(c, e1), cheb(c, e2)))) << x << " " << y << " " << z;
            }
    // All transparent but two blocks: each transparent block may leap to within one block of the
    // nearer visible one; visible blocks reach 1 (transparent neighbours).
    r.min.assign(60, 0.1f);
    r.max.assign(60, 0.1f);
    const glm::ivec3 v1(0, 0, 0), v2(3, 3, 2);
    for (const glm::ivec3& v : {v1, v2}) r.min[std::size_t(v.x + 5 * (v.y + 4 * v.z))] = 0.5f, r.max[std::size_t(v.x + 5 * (v.y + 4 * v.z))] = 1.0f;
    reach = r.reach(tf, RenderSettings{}, &empty);
    EXPECT_EQ(empty, 58u);
    for (int z = 0; z < 3; ++z)
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 5; ++x) {
                const glm::ivec3 c(x, y, z);
                const std::uint32_t w = reach[std::size_t(x + 5 * (y + 4 * z))];
                if (c == v1 || c == v2) EXPECT_EQ(w, 1u);
                else EXPECT_EQ(w, BC_BLOCK_EMPTY | std::uint32_t(std::min(cheb(c, v1), cheb(c, v2)))) << x << " " << y << " " << z;
            }
    // Nothing visible: every block leaps over the whole grid.
    r.min.assign(60, 0.1f);
    r.max.assign(60, 0.1f);
    for (std::uint32_t w : r.reach(tf, RenderSettings{}, &empty)) EXPECT_EQ(w, BC_BLOCK_EMPTY | BlockRanges::kUnbounded);
}

TEST(TransparentOver, NeedsZeroEmissionAndAbsorptionAndNoIsoValueInRange)
{
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.5, {0, 0, 0}, 0}, {1.0, {1, 0, 0}, 0}});
    RenderSettings s;
    EXPECT_TRUE(transparentOver(tf, s, 0.1, 0.5));
    EXPECT_FALSE(transparentOver(tf, s, 0.1, 0.6)) << "emission alone is not empty";
    s.effects.isoSurface = true;
    s.iso.value = 0.3;
    EXPECT_FALSE(transparentOver(tf, s, 0.1, 0.5)) << "a crossing of the iso value must be found";
    EXPECT_TRUE(transparentOver(tf, s, 0.35, 0.5));
}

struct SkipCase {
    IntegratorKind kind;
    bool shading, iso;
};

TEST(InCoreSkipping, ChangesNoImageAndTakesFewerSamples)
{
    BC_REQUIRE_GL();
    // The CT-like solid: air and the block are transparent under this transfer function, only the
    // steel liners show, and the iso value sits in the block's range.
    RenderVolume vol(generateVolume("ct-solid", {40, 36, 44}, ValueType::F32));
    const double hi = vol.sourceStats().max;
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.6 * hi, {0, 0, 0}, 0}, {hi, {2, 1.5, 1}, 12}});
    CameraFrame frame = CameraFrame::make(defaultCamera(), 40, 32);
    auto pts = pixelCentres(40, 32);
    for (const SkipCase& c : {SkipCase{IntegratorKind::Fixed, false, false}, SkipCase{IntegratorKind::Fixed, true, true},
                              SkipCase{IntegratorKind::StepDoubling, false, true},
                              SkipCase{IntegratorKind::StepDoubling, true, false}})
        for (int block : {1, 4, 32, 1024})
          for (bool estimates : {false, true}) {
            RenderSettings s;
            s.estimates = estimates;  // and the rays' error estimates (the sampler's kernel)
            s.integrator.kind = c.kind;
            s.integrator.step = 1.0 / 150;
            s.integrator.hMax = 1.0 / 40;
            s.effects.shading = c.shading;
            s.effects.isoSurface = c.iso;
            s.iso.value = 0.3 * hi;
            GpuRaycaster skip(vol, tf, s), plain(vol, tf, s);
            skip.setEmptySkipping(true, block);
            plain.setEmptySkipping(false);
            EXPECT_EQ(plain.emptyBlocks(), 0u);
            auto a = skip.castPoints(frame, pts);
            auto b = plain.castPoints(frame, pts);
            std::uint64_t sa = 0, sb = 0;
            for (std::size_t i = 0; i < a.size(); ++i) {
                // A skipped segment is transparent: it changes neither colour nor transmittance.
                for (int k = 0; k < 4; ++k) ASSERT_EQ(a[i].color[k], b[i].color[k]) << "ray " << i << " block " << block;
                ASSERT_LE(a[i].samples, b[i].samples);
                ASSERT_EQ(a[i].steps, b[i].steps) << "skipped steps still count as steps";
                ASSERT_EQ(a[i].flags, b[i].flags);
                // Skipped space leaves the estimate too: a medium's edge at an empty block's
                // start is still a jump between two steps.
                ASSERT_NEAR(a[i].rayError, b[i].rayError, 1e-6 + 1e-5 * b[i].rayError) << "ray " << i << " block " << block;
                sa += a[i].samples, sb += b[i].samples;
            }
            if (block < 1024) {
                EXPECT_GT(skip.emptyBlocks(), 0u) << block;
                EXPECT_LT(sa, sb) << "block " << block;
            }
        }
}

TEST(InCoreSkipping, KeepsTheJumpIntoTransparentSpaceInStepDoublingsEstimate)
{
    BC_REQUIRE_GL();
    // Values rise along z; a transfer function that steps from a medium to nothing makes the
    // medium's far side a jump into transparent blocks. Step doubling estimates such a jump
    // between two steps (docs/error.md); where the next step lies in an empty block the kernel
    // leaps over it, and the jump must still count, as it does without skipping and on the CPU.
    Volume v({32, 32, 32}, ValueType::F32);
    std::size_t i = 0;
    for (int z = 0; z < 32; ++z)
        for (int y = 0; y < 32; ++y)
            for (int x = 0; x < 32; ++x) v.set(i++, (z + 0.5) / 32);
    RenderVolume vol(std::move(v));
    CameraFrame frame = CameraFrame::make(defaultCamera(), 40, 40);
    auto pts = pixelCentres(40, 40);
    const std::array<double, 3> e{1.2, 0.9, 0.5}, none{0, 0, 0};
    for (double edge : {0.41, 0.53})
      for (bool below : {false, true}) {  // the medium below or above the edge: both sides of it
        const std::array<double, 3> lo = below ? e : none, hi = below ? none : e;
        const double aLo = below ? 8 : 0, aHi = below ? 0 : 8;
        TransferFunction tf({{0.0, lo, aLo}, {edge - 0.005, lo, aLo}, {edge + 0.005, hi, aHi}, {1.0, hi, aHi}});
        RenderSettings s;
        s.estimates = true;
        s.integrator.kind = IntegratorKind::StepDoubling;
        s.integrator.tolerance = 1e-2;
        s.integrator.hMax = 1.0 / 8;
        GpuRaycaster skip(vol, tf, s), plain(vol, tf, s);
        skip.setEmptySkipping(true, 4);
        plain.setEmptySkipping(false);
        const auto a = skip.castPoints(frame, pts);
        const auto b = plain.castPoints(frame, pts);
        const auto c = CpuRaycaster(vol, tf, s).castPoints(frame, testing::pixelCentresD(40, 40));
        std::size_t jumps = 0;
        for (std::size_t k = 0; k < a.size(); ++k) {
            ASSERT_NEAR(a[k].rayError, b[k].rayError, 1e-6 + 1e-4 * b[k].rayError) << "edge " << edge << " ray " << k;
            ASSERT_NEAR(b[k].rayError, c[k].rayError, 1e-5 + 1e-3 * c[k].rayError) << "edge " << edge << " ray " << k;
            jumps += b[k].rayError > 1e-3 ? 1 : 0;
        }
        EXPECT_GT(jumps, 10u) << "rays that see the edge";
    }
}

TEST(InCoreSkipping, ARayThroughTransparentSpaceTakesOneSampleHoweverManyBlocksItCrosses)
{
    BC_REQUIRE_GL();
    // Nothing in the volume is visible: a ray leaps from its first sample's block over the whole
    // grid and samples only its last step (fixed: one sample, which an iso crossing test would
    // need; step doubling: that step's two quarter points and midpoint), for every block size;
    // block by block it would sample once a block it crosses (up to 135 blocks of 1 voxel).
    RenderVolume vol(generateVolume("ct-solid", {40, 36, 44}, ValueType::F32));
    const double hi = vol.sourceStats().max;
    TransferFunction tf({{2 * hi, {0, 0, 0}, 0}, {3 * hi, {1, 1, 1}, 1}});
    CameraFrame frame = CameraFrame::make(defaultCamera(), 24, 20);
    auto pts = pixelCentres(24, 20);
    for (IntegratorKind kind : {IntegratorKind::Fixed, IntegratorKind::StepDoubling})
        for (int block : {1, 4, 32}) {
            RenderSettings s;
            s.integrator.kind = kind;
            s.integrator.step = 1.0 / 150;
            s.integrator.hMax = 1.0 / 150;  // doubling never outgrows a block of 1 voxel's leaps
            GpuRaycaster g(vol, tf, s);
            g.setEmptySkipping(true, block);
            const std::uint32_t most = kind == IntegratorKind::Fixed ? 1u : 3u;
            std::size_t hit = 0;
            for (const RayOutput& r : g.castPoints(frame, pts)) {
                ASSERT_LE(r.samples, most) << "block " << block;
                if (r.steps > 1) {
                    ++hit;
                    ASSERT_GE(r.samples, 1u) << "block " << block;
                }
            }
            EXPECT_GT(hit, pts.size() / 4) << "rays that cross the volume";
        }
}

TEST(InCoreSkipping, RefusesABlockSizeThatIsNotAPowerOfTwo)
{
    BC_REQUIRE_GL();
    RenderVolume vol(generateVolume("ct-solid", {8, 8, 8}, ValueType::U8));
    GpuRaycaster g(vol, TransferFunction({{0.0, {1, 1, 1}, 1}}), RenderSettings{});
    EXPECT_THROW(g.setEmptySkipping(true, 24), ValueError);
    EXPECT_THROW(g.setEmptySkipping(true, 0), ValueError);
}

}  // namespace
}  // namespace brickcast
