// SPDX-License-Identifier: MIT
// The sampler on the real renderers: the GLSL kernel through its point evaluator, and the
// progressive API (camera changes, failed begins) the viewer and the harness drive.
#include "app/progressive_render.h"

#include "app/point_evaluators.h"
#include "core/error.h"
#include "scene/scene.h"
#include "sources/generators.h"
#include "testing/gl_fixture.h"
#include "testing/sampler_runs.h"
#include "testing/scenes.h"

#include <gtest/gtest.h>

#include <cmath>

namespace brickcast {
namespace {

using testing::runToEnd;
using testing::samplerOptions;

TEST(Sampler, GlslRampSceneIsLinearAndStiffVolumesAreFinite)
{
    BC_REQUIRE_GL();
    // The ramp volume seen orthographically with constant absorption and emission linear in the
    // value: the image is linear in x (docs/sampler.md), so fem stops after the initial grid.
    RenderVolume vol(generateVolume("ramp", {32, 32, 32}, ValueType::F32));
    TransferFunction tf({{0.0, {0.1, 0.2, 0.3}, 1.0}, {1.0, {1.1, 0.7, 0.4}, 1.0}});
    RenderSettings rs;
    rs.integrator.step = 1.0 / 64;
    rs.integrator.termination = 0;
    Camera cam = testing::orthoDownZ(0.8);
    CameraFrame frame = CameraFrame::make(cam, 64, 64);
    GpuRaycaster gpu(vol, tf, rs);
    app::GpuPointEvaluator eval(gpu, frame);
    AdaptiveSampler s(64, 64, samplerOptions(Estimator::Fem), eval);
    IterationStats st = s.step();
    EXPECT_LE(st.etaRel, 1e-5) << "float noise only";
    EXPECT_TRUE(st.done);
    // Stiff: absorption 1e4 with a sharp CT-like part; estimates and image stay finite.
    RenderVolume ct(generateVolume("ct-solid", {32, 32, 32}, ValueType::F32));
    TransferFunction stiff({{0.0, {0, 0, 0}, 0}, {0.5, {1e4, 5e3, 1e3}, 1e4}});
    GpuRaycaster g2(ct, stiff, rs);
    app::GpuPointEvaluator e2(g2, CameraFrame::make(defaultCamera(), 48, 40));
    AdaptiveSampler s2(48, 40, samplerOptions(Estimator::Fem, 1e-3, 200, 8), e2);
    st = runToEnd(s2);
    EXPECT_TRUE(std::isfinite(st.eta));
    for (const auto& v : s2.image())
        for (int k = 0; k < 4; ++k) ASSERT_TRUE(std::isfinite(v[k]));
}

TEST(Sampler, GlslPixelAccuracyEqualsTheFullImageFromTheSameKernel)
{
    BC_REQUIRE_GL();
    RenderVolume vol(generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32));
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {0.5, {2, 1, 0.5}, 8}, {1.0, {1, 2, 3}, 30}});
    RenderSettings rs;
    CameraFrame frame = CameraFrame::make(defaultCamera(), 40, 28);
    GpuRaycaster gpu(vol, tf, rs);
    auto full = gpu.castPoints(frame, pixelCentres(40, 28));
    app::GpuPointEvaluator eval(gpu, frame);
    AdaptiveSampler s(40, 28, samplerOptions(Estimator::Fem, 0.0, 30, 8), eval);
    runToEnd(s);
    for (std::size_t i = 0; i < full.size(); ++i) ASSERT_EQ(s.image()[i], full[i].color) << "pixel " << i;
}

TEST(ProgressiveRender, CameraChangeMidRefinementRestartsFromTheInitialGrid)
{
    for (bool cpu : {true, false}) {
        if (!cpu) {
            std::string reason;
            if (!testing::sharedContext(reason)) continue;
        }
        Scene scene = defaultScene();
        scene.volume.dims = {24, 24, 24};
        scene.width = 48;
        scene.height = 32;
        app::ProgressiveRender pr(samplerOptions(Estimator::Fem, 1e-4, 20, 8), cpu);
        pr.begin(scene, scene.camera);
        pr.step();
        pr.step();
        IterationStats before = pr.step();
        ASSERT_EQ(before.iteration, 2);
        ASSERT_FALSE(pr.done());
        Camera moved = scene.camera;
        moved.position = {-1.5, 0.4, 1.2};
        pr.begin(scene, moved);
        IterationStats after = pr.step();
        EXPECT_EQ(after.iteration, 0) << "the iteration counter resets";
        EXPECT_EQ(after.rays, after.newNodes) << "only the new camera's initial grid was cast";
        std::size_t alive = 0;
        for (const auto& c : pr.sampler().cells()) alive += c.alive ? 1 : 0;
        EXPECT_EQ(alive, std::size_t(6 * 4)) << "no stale cells: 48x32 at 8 px is 6x4 initial cells";
        // The image is the new view's: equal to a fresh sampler on the moved camera.
        app::ProgressiveRender fresh(samplerOptions(Estimator::Fem, 1e-4, 20, 8), cpu);
        fresh.begin(scene, moved);
        fresh.step();
        EXPECT_EQ(pr.sampler().image(), fresh.sampler().image());
    }
}

TEST(ProgressiveRender, ABeginThatFailsLeavesNothingThatPointsAtTheOldDriver)
{
    std::string reason;
    if (!testing::sharedContext(reason)) GTEST_SKIP() << reason;
    Scene scene = defaultScene();
    scene.volume.dims = {16, 16, 16};
    scene.width = 24;
    scene.height = 16;
    app::ProgressiveRender pr(samplerOptions(Estimator::Fem, 1e-4, 20, 8));
    pr.begin(scene, scene.camera);
    pr.step();
    Scene bad = scene;
    bad.settings.background = {2e6, 0, 0};  // out of range: the kernel's settings are refused
    EXPECT_THROW(pr.begin(bad, bad.camera), ValueError);
    EXPECT_FALSE(pr.started());
    EXPECT_THROW(pr.step(), InvariantError) << "a clear failure, not a driver that is gone";
    // It recovers with a good scene.
    pr.begin(scene, scene.camera);
    EXPECT_TRUE(pr.started());
    EXPECT_EQ(pr.step().iteration, 0);
}

}  // namespace
}  // namespace brickcast
