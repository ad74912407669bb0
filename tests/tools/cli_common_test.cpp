// SPDX-License-Identifier: MIT
// The rendering subcommands' shared flags (tools/cli_common.h): what each does to the scene and
// the render options, and the message a bad value or combination gets, without a GL context.
#include "tools/cli_common.h"

#include "core/error.h"
#include "scene/scene.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace brickcast::tools {
namespace {

/// A scene on a generated volume, or with @p store on a brick store (parsing does not open it).
Scene generatedScene(bool store = false)
{
    const char* volume = store ? R"({"store": "never-opened.bcs"})" : R"({"generator": "marschner-lobb", "dims": [16, 16, 16]})";
    return Scene::parse(nlohmann::json::parse(std::string(R"({"volume": )") + volume + R"(,
      "transfer_function": {"points": [{"value": 0.0}, {"value": 1.0, "emission": [1, 1, 1], "absorption": 4}]},
      "camera": {"position": [1.5, 1.2, 1.8], "look_at": [0, 0, 0], "fov_y": 40},
      "image": {"width": 64, "height": 48},
      "integrator": {"method": "fixed", "step": 0.01}})"),
                        "cli.json", ".");
}

/// The flags of @p args (as typed after the subcommand) applied to a generated scene.
struct Applied {
    Scene scene;
    app::RenderOptions options;
};
Applied apply(const std::vector<std::string>& args, bool store = false)
{
    CLI::App cli("test");
    CommonFlags f;
    addCommonFlags(cli, f);
    EXPECT_EQ(parseArgs(cli, args), -1);
    Applied a{generatedScene(store), {}};
    a.options = applyCommonFlags(f, a.scene);
    return a;
}

/// The message applying @p args throws (empty: none thrown).
std::string failure(const std::vector<std::string>& args, bool store = false)
{
    try {
        apply(args, store);
    } catch (const Error& e) {
        return e.what();
    }
    return {};
}

bool mentions(const std::string& message, const std::string& part) { return message.find(part) != std::string::npos; }

TEST(CliFlags, NoFlagsKeepTheScene)
{
    const Applied a = apply({});
    const Scene s = generatedScene();
    EXPECT_EQ(a.scene.width, s.width);
    EXPECT_EQ(a.scene.height, s.height);
    EXPECT_TRUE(a.scene.settings == s.settings);
    EXPECT_FALSE(a.options.sampler.has_value());
    EXPECT_EQ(a.options.repeat, 1);
    EXPECT_EQ(a.options.gpuBudgetMiB, 512u);
    EXPECT_TRUE(a.options.progress);
}

TEST(CliFlags, ImageSizeOverridesTheSceneWithinItsRange)
{
    const Applied a = apply({"--width", "20", "--height", "16384"});
    EXPECT_EQ(a.scene.width, 20);
    EXPECT_EQ(a.scene.height, 16384);
    for (const char* bad : {"0", "16385", "-3"}) {
        const std::string m = failure({"--width", bad});
        EXPECT_TRUE(mentions(m, "--width") && mentions(m, "[1, 16384]") && mentions(m, bad)) << m;
    }
    EXPECT_TRUE(mentions(failure({"--height", "0"}), "--height"));
}

TEST(CliFlags, IntegratorFlagsOverrideTheScenesIntegrator)
{
    EXPECT_EQ(apply({"--integrator", "step-doubling"}).scene.settings.integrator.kind, IntegratorKind::StepDoubling);
    const Applied a = apply({"--integrator-tol", "0.004"});
    EXPECT_EQ(a.scene.settings.integrator.kind, IntegratorKind::StepDoubling) << "a tolerance implies step doubling";
    EXPECT_DOUBLE_EQ(a.scene.settings.integrator.tolerance, 0.004);
    const std::string m = failure({"--integrator", "rk4"});
    EXPECT_TRUE(mentions(m, "--integrator") && mentions(m, "fixed or step-doubling") && mentions(m, "rk4")) << m;
    EXPECT_FALSE(failure({"--integrator-tol", "-1"}).empty()) << "the integrator validates its tolerance";
}

TEST(CliFlags, SamplerFlagsBecomeSamplerOptions)
{
    const Applied a = apply({"--sampler", "levoy", "--tol", "3e-3", "--m", "200", "--initial-cell", "8", "--max-rays", "5000",
                             "--quadtree", "tree.png"});
    ASSERT_TRUE(a.options.sampler.has_value());
    EXPECT_EQ(a.options.sampler->estimator, Estimator::Levoy);
    EXPECT_DOUBLE_EQ(a.options.sampler->tolerance, 3e-3);
    EXPECT_EQ(a.options.sampler->m, 200u);
    EXPECT_EQ(a.options.sampler->initialCell, 8);
    EXPECT_EQ(a.options.sampler->maxRays, 5000u);
    EXPECT_EQ(a.options.quadtree, "tree.png");
    EXPECT_TRUE(mentions(failure({"--sampler", "best"}), "fem")) << "the error lists the estimators";
    EXPECT_TRUE(mentions(failure({"--sampler", "fem", "--initial-cell", "6"}), "initial_cell"));
    EXPECT_TRUE(mentions(failure({"--m", "0"}), "--m")) << "CLI11 refuses what is not a whole number >= 1";
    // Flags that mean something only to the sampler.
    EXPECT_TRUE(mentions(failure({"--quadtree", "tree.png"}), "need --sampler"));
    EXPECT_TRUE(mentions(failure({"--every-iteration", "dir"}), "need --sampler"));
}

TEST(CliFlags, CombinationsThatCannotWorkAreRefusedWithTheFlagsNamed)
{
    EXPECT_EQ(apply({"--repeat", "3"}).options.repeat, 3);
    for (const char* bad : {"0", "1001"}) EXPECT_TRUE(mentions(failure({"--repeat", bad}), "1..1000")) << bad;
    EXPECT_TRUE(mentions(failure({"--repeat", "2", "--cpu"}), "not with --cpu"));
    EXPECT_TRUE(mentions(failure({"--sampler", "fem", "--repeat", "2"}), "do not combine with --sampler"));
    EXPECT_TRUE(mentions(failure({"--sampler", "fem", "--preview", "p.png"}, true), "do not combine with --sampler"));
    const Applied s = apply({"--preview", "p.png", "--tolerate-missing", "--bench-loader", "10", "--gpu-budget", "64"}, true);
    EXPECT_EQ(s.options.preview, (std::vector<std::string>{"p.png"}));
    EXPECT_TRUE(s.options.tolerateMissing);
    EXPECT_EQ(s.options.benchLoader, 10u);
    EXPECT_EQ(s.options.gpuBudgetMiB, 64u);
    // Brick-store flags on a generated volume.
    for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
             {"--tolerate-missing"}, {"--preview", "p.png"}, {"--bench-loader", "10"}})
        EXPECT_TRUE(mentions(failure(args), "apply to brick stores")) << args[0];
}

TEST(CliFlags, GpuCodecFlagsAreCheckedBeforeAnyStoreIsOpened)
{
    const Applied a = apply({"--gpu-codec", "zfp:8", "--gpu-decode", "direct", "--gpu-decoded-share", "0.5"});
    EXPECT_DOUBLE_EQ(a.scene.volume.gpuDecodedShare, 0.5);
    EXPECT_TRUE(mentions(failure({"--gpu-codec", "zfp:99"}), "--gpu-codec"));
    EXPECT_TRUE(mentions(failure({"--gpu-decode", "lazy"}), "--gpu-decode"));
    for (const char* bad : {"0", "1", "1.5"}) {
        const std::string m = failure({"--gpu-decoded-share", bad});
        EXPECT_TRUE(mentions(m, "--gpu-decoded-share") && mentions(m, "(0, 1)")) << m;
    }
    EXPECT_TRUE(mentions(failure({"--filter", "cubic"}), "--filter"));
    EXPECT_TRUE(mentions(failure({"--gpu-budget", "-5"}), "--gpu-budget")) << "no wrap-around to 2^64 - 5";
}

TEST(CliFlags, OutputNamesAndJsonAreCheckedAndQuietTheProgress)
{
    const Applied a = apply({"-o", "a.exr", "-o", "b.png", "--json"});
    EXPECT_EQ(a.options.outputs, (std::vector<std::string>{"a.exr", "b.png"}));
    EXPECT_FALSE(a.options.progress) << "--json prints one document: no progress lines";
    EXPECT_FALSE(apply({"--no-progress"}).options.progress);
    EXPECT_FALSE(failure({"-o", "image.tiff"}).empty()) << "only .exr and .png are written";
    EXPECT_FALSE(failure({"--gl", "vulkan"}).empty());
}

}  // namespace
}  // namespace brickcast::tools
