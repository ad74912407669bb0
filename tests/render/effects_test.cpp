// SPDX-License-Identifier: MIT
// Effect selection: the shader variant holds only what the scene names, and the counters prove it.
#include "render/gpu_raycaster.h"

#include "render/shader_variant.h"

#include "sources/generators.h"
#include "core/error.h"
#include "shaders/raycast_layout.h"
#include "testing/defines.h"
#include "testing/gl_fixture.h"
#include "testing/scenes.h"

#include "scene/scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace brickcast {
namespace {

using testing::hasDefine;

std::vector<gl::Define> definesOf(const RenderSettings& s)
{
    return ShaderVariant::of(s, VolumeAccess::Texture).defines();
}

TEST(Effects, VariantDefinesFollowTheSceneAlone)
{
    RenderSettings s;
    EXPECT_FALSE(hasDefine(definesOf(s), "BC_EFFECT_SHADING"));
    EXPECT_FALSE(hasDefine(definesOf(s), "BC_EFFECT_ISO_SURFACE"));
    EXPECT_TRUE(hasDefine(definesOf(s), "BC_INTEGRATOR_FIXED"));
    s.effects = parseEffects({"shading"});
    EXPECT_TRUE(hasDefine(definesOf(s), "BC_EFFECT_SHADING"));
    EXPECT_FALSE(hasDefine(definesOf(s), "BC_EFFECT_ISO_SURFACE"));
    EXPECT_THROW(parseEffects({"shadows"}), ValueError);
    // Meshes are compiled in only for a scene that lists some.
    EXPECT_FALSE(hasDefine(definesOf(s), "BC_EFFECT_MESHES"));
    Scene withMeshes = defaultScene();
    EXPECT_FALSE(hasDefine(definesOf(withMeshes.settings), "BC_EFFECT_MESHES"));
    nlohmann::json doc = withMeshes.toJson();
    doc["meshes"] = {{{"source", "bone.ply"}}};
    withMeshes = Scene::parse(doc, "scene.json", "");
    EXPECT_TRUE(hasDefine(definesOf(withMeshes.settings), "BC_EFFECT_MESHES"));
}

class EffectCounters : public ::testing::TestWithParam<bool> {};

// Orthographic rays down -z through the unit cube (path length 1) with a fixed step of 0.0123:
// ceil(1 / 0.0123) = 82 segments, the last one partial. Absorption is positive everywhere but
// small, so no ray terminates early.
TEST_P(EffectCounters, UnshadedTakesPredictedSamplesAndShadingAddsOnlyGradientLookups)
{
    const bool gpu = GetParam();
    if (gpu) BC_REQUIRE_GL();
    RenderVolume vol(generateVolume("marschner-lobb", {16, 16, 16}, ValueType::F32));
    TransferFunction tf({{0.0, {0.1, 0.1, 0.1}, 0.01}, {1.0, {1, 1, 1}, 0.5}});
    RenderSettings s;
    s.integrator.kind = IntegratorKind::Fixed;
    s.integrator.step = 0.0123;
    s.integrator.termination = 1e-4;
    CameraFrame frame = CameraFrame::make(testing::orthoDownZ(0.9), 6, 6);
    auto pts = testing::pixelCentresD(6, 6);
    auto run = [&](const RenderSettings& rs) {
        if (!gpu) return CpuRaycaster(vol, tf, rs).castPoints(frame, pts);
        GpuRaycaster g(vol, tf, rs);
        return g.castPoints(frame, std::vector<glm::vec2>(pts.begin(), pts.end()));
    };
    const std::uint32_t predicted = std::uint32_t(std::ceil(1.0 / 0.0123));
    ASSERT_EQ(predicted, 82u);
    auto plain = run(s);
    s.effects.shading = true;
    auto shaded = run(s);
    for (std::size_t i = 0; i < pts.size(); ++i) {
        EXPECT_EQ(plain[i].samples, predicted);
        EXPECT_EQ(plain[i].lookups, plain[i].samples)
            << "an unshaded variant takes no gradient lookups";
        EXPECT_EQ(shaded[i].samples, plain[i].samples) << "shading must not change the integration";
        EXPECT_EQ(shaded[i].lookups, plain[i].samples + 6 * plain[i].samples)
            << "6 gradient lookups per sample";
        EXPECT_DOUBLE_EQ(shaded[i].color.a, plain[i].color.a)
            << "shading changes colour, not opacity";
    }
}

INSTANTIATE_TEST_SUITE_P(CpuAndGpu, EffectCounters, ::testing::Values(false, true),
                         [](const auto& param) { return param.param ? "glsl" : "cpu"; });

TEST(Effects, IsoSurfaceStopsAtTheShellOfASphere)
{
    // Signed distance to a sphere of radius 0.3: the ray down the axis hits at z = 0.3.
    Volume v(Dims{48, 48, 48}, ValueType::F32);
    for (std::size_t k = 0; k < 48; ++k)
        for (std::size_t j = 0; j < 48; ++j)
            for (std::size_t i = 0; i < 48; ++i) {
                glm::dvec3 p((i + 0.5) / 48 - 0.5, (j + 0.5) / 48 - 0.5, (k + 0.5) / 48 - 0.5);
                v.set(i, j, k, glm::length(p) - 0.3);
            }
    RenderVolume vol(std::move(v));
    RenderSettings s;
    s.integrator.step = 1.0 / 100;
    s.effects.isoSurface = true;
    s.iso.value = 0;
    s.iso.color = {1, 1, 1};
    s.shading = {0.0, 1.0, 0.0, 8, 0};
    TransferFunction clear({{0.0, {0, 0, 0}, 0}});
    RayOutput r = CpuRaycaster(vol, clear, s).cast({{0, 0, 2}, {0, 0, -1}});
    EXPECT_NE(r.flags & BC_FLAG_HIT_ISO, 0u);
    EXPECT_EQ(r.color.a, 1.0);
    // Head-on, the normal faces the eye: diffuse 1 * |N.L| ~ 1 (the trilinear SDF's gradient is
    // within a few degrees of radial).
    EXPECT_NEAR(r.color.r, 1.0, 0.01);
    EXPECT_EQ(r.lookups, r.samples + std::uint32_t(s.iso.refineSteps) + 6u);
}

}  // namespace
}  // namespace brickcast
