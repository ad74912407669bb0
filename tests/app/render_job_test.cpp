// SPDX-License-Identifier: MIT
// The render job behind `brickcast render` and `demo`: the one backend choice, the image and the
// summary of a full render, and outputs checked before any work.
#include "app/render_job.h"

#include "app/backend.h"
#include "core/error.h"
#include "image/image_io.h"
#include "scene/scene.h"
#include "testing/gl_fixture.h"
#include "testing/scratch_dir.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

namespace brickcast {
namespace {

TEST(Backend, TheCpuFlagThenTheVolumeKindChooseTheRenderer)
{
    VolumeSource generated;
    VolumeSource store;
    store.kind = VolumeSource::Kind::Store;
    store.store = "x.bcs";
    EXPECT_EQ(app::chooseBackend(generated, false), app::Backend::Glsl);
    EXPECT_EQ(app::chooseBackend(generated, true), app::Backend::CpuReference);
    EXPECT_EQ(app::chooseBackend(store, false), app::Backend::GlslOutOfCore);
    EXPECT_EQ(app::chooseBackend(store, false, true), app::Backend::Glsl) << "level 0 in core";
    EXPECT_EQ(app::chooseBackend(store, true, false), app::Backend::CpuReference);
    EXPECT_STREQ(app::backendName(app::Backend::CpuReference), "cpu-reference");
    EXPECT_STREQ(app::backendName(app::Backend::Glsl), "glsl");
    EXPECT_STREQ(app::backendName(app::Backend::GlslOutOfCore), "glsl-out-of-core");
}

class RenderJob : public testing::ScratchDirTest {
protected:
    static Scene tinyScene()
    {
        Scene s = defaultScene();
        s.volume.dims = {12, 12, 12};
        s.width = 12;
        s.height = 8;
        return s;
    }
};

TEST_F(RenderJob, ACpuRenderReportsEveryRayAndWritesItsOutputs)
{
    app::RenderOptions opt;
    opt.cpu = true;
    opt.progress = false;
    opt.outputs = {path("out.exr"), path("out.png")};
    const app::RenderReport r = app::renderScene(tinyScene(), opt);
    EXPECT_EQ(r.summary["renderer"], "cpu-reference");
    EXPECT_EQ(r.summary["rays"], 12 * 8);
    EXPECT_TRUE(r.summary["gl"].is_null()) << "no context for the CPU reference";
    // The summary's samples are the sum of the image's per-pixel counts.
    double samples = 0;
    for (float v : r.image.channel("samples")) samples += v;
    EXPECT_EQ(r.summary["samples"].get<double>(), samples);
    EXPECT_GT(samples, 0);
    for (float v : r.image.channel("A")) EXPECT_TRUE(std::isfinite(v) && v >= 0 && v <= 1);
    // The EXR written holds the image returned.
    const Image back = readExr(path("out.exr"));
    EXPECT_EQ(back.channel("R"), r.image.channel("R"));
    EXPECT_TRUE(std::filesystem::exists(path("out.png")));
}

TEST_F(RenderJob, OutputNamesAreCheckedBeforeAnyWork)
{
    app::RenderOptions opt;
    opt.cpu = true;
    opt.progress = false;
    opt.outputs = {path("good.exr"), path("bad.jpg")};
    try {
        app::renderScene(tinyScene(), opt);
        FAIL() << "a .jpg output was taken";
    } catch (const ValueError& e) {
        EXPECT_EQ(std::string(e.what()),
                  "output '" + path("bad.jpg") + "': expected a name ending in .exr or .png");
    }
    EXPECT_FALSE(std::filesystem::exists(path("good.exr"))) << "nothing rendered or written";
}

TEST_F(RenderJob, TheGlslKernelAndTheAdaptivePathReportTheirRenderer)
{
    std::string reason;
    if (!testing::sharedContext(reason)) GTEST_SKIP() << reason;
    app::RenderOptions opt;
    opt.progress = false;
    const app::RenderReport full = app::renderScene(tinyScene(), opt);
    EXPECT_EQ(full.summary["renderer"], "glsl");
    EXPECT_EQ(full.summary["rays"], 12 * 8);
    SamplerOptions so;
    so.initialCell = 4;
    so.tolerance = 0;  // to pixel accuracy: the image equals the per-pixel one
    opt.sampler = so;
    const app::RenderReport adaptive = app::renderScene(tinyScene(), opt);
    EXPECT_EQ(adaptive.summary["renderer"], "glsl");
    EXPECT_EQ(adaptive.summary["sampler"]["stop_reason"], "pixel-accuracy");
    EXPECT_EQ(adaptive.image.channel("R"), full.image.channel("R"));
}

}  // namespace
}  // namespace brickcast
