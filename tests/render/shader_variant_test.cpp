// SPDX-License-Identifier: MIT
// Shader variants: one value names what is compiled into the kernel, refuses combinations the
// kernel does not have, and keys the compiled programs.
#include "render/shader_variant.h"

#include "core/error.h"
#include "render/bricked_raycaster.h"
#include "render/gpu_raycaster.h"
#include "render/kernel_cache.h"
#include "testing/defines.h"
#include "testing/gl_fixture.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <type_traits>
#include <vector>

namespace brickcast {
namespace {

using testing::hasDefine;

TEST(ShaderVariant, KeysNameEveryChoice)
{
    RenderSettings s;
    s.integrator.kind = IntegratorKind::StepDoubling;
    s.effects = parseEffects({"shading", "iso-surface"});
    const ShaderVariant v = ShaderVariant::of(s, VolumeAccess::Bricked);
    EXPECT_EQ(v.key(), "step-doubling+shading+iso-surface/bricked/raw");
    EXPECT_TRUE(hasDefine(v.defines(), "BC_VOLUME_BRICKED"));
    EXPECT_FALSE(hasDefine(v.defines(), "BC_VOLUME_TEXTURE"));
    // Settings that only feed uniforms (the step, the background) leave the variant as it is.
    RenderSettings t = s;
    t.integrator.step *= 2;
    t.background = {0.5, 0.5, 0.5};
    EXPECT_EQ(ShaderVariant::of(t, VolumeAccess::Bricked), v);
    EXPECT_NE(t, s);
    // Step-doubling fields a fixed-step integrator never reads do not tell settings apart.
    RenderSettings f1, f2;
    f2.integrator.tolerance = 0.5;
    EXPECT_EQ(f1, f2);
    f1.integrator.kind = f2.integrator.kind = IntegratorKind::StepDoubling;
    EXPECT_NE(f1, f2);
    static_assert(!std::is_move_constructible_v<GpuRaycaster> && !std::is_move_constructible_v<BrickedRaycaster>,
                  "drivers may point into their own kernel cache");
    EXPECT_NE(ShaderVariant::of(s, VolumeAccess::Texture, TexelCodec::Normalized),
              ShaderVariant::of(s, VolumeAccess::Texture));
    // Exact filtering reads float volumes through the normalized codec's texel fetches.
    RenderSettings exact = s;
    exact.filter = Filter::Exact;
    EXPECT_NE(exact, s);
    // Two integrators x eight sets of effects x (in core: two codecs x no estimates, the
    // integrator's, and the integrator's and the data's; bricked: four codecs x those and the
    // data's with level of detail's); every key distinct; zfp and quantised slots exist only out
    // of core.
    std::vector<std::string> keys;
    for (const ShaderVariant& a : ShaderVariant::all()) keys.push_back(a.key());
    // Under shading or an iso-surface (6 of the 8 sets) the data's strict bound too: texture 2
    // codecs x 1, bricked 4 codecs x 2. And the bricked fixed-step variants whose codec takes
    // fast steps (all but zfp: 3 codecs) again with stand-ins.
    // Each of them with 4, 8 and a loop of transfer-function compares.
    EXPECT_EQ(keys.size(), 3u * (2u * 8u * (2u * 3u + 4u * 4u) + 2u * 6u * (2u + 4u * 2u) + 8u * (3u * 4u) + 6u * (3u * 2u)));
    // Lossy values add the data error bound only where estimates are asked for.
    EXPECT_EQ(ShaderVariant::of(s, VolumeAccess::Bricked, TexelCodec::Raw, true), ShaderVariant::of(s, VolumeAccess::Bricked));
    RenderSettings e = s;
    e.estimates = true;
    EXPECT_NE(e, s);
    EXPECT_TRUE(ShaderVariant::of(e, VolumeAccess::Bricked).rayError());
    EXPECT_FALSE(ShaderVariant::of(e, VolumeAccess::Bricked).dataError());
    EXPECT_TRUE(ShaderVariant::of(e, VolumeAccess::Bricked, TexelCodec::Raw, true).dataError());
    EXPECT_THROW(ShaderVariant(IntegratorKind::Fixed, {}, VolumeAccess::Texture, TexelCodec::Raw, false, true), ValueError);
    // Level of detail's bound: bricked rays with the data error bound only.
    const ShaderVariant lod = ShaderVariant::of(e, VolumeAccess::Bricked, TexelCodec::Raw, false, true);
    EXPECT_TRUE(lod.dataError() && lod.dataLod());
    EXPECT_FALSE(ShaderVariant::of(s, VolumeAccess::Bricked, TexelCodec::Raw, false, true).dataLod());
    EXPECT_THROW(ShaderVariant(IntegratorKind::Fixed, {}, VolumeAccess::Texture, TexelCodec::Raw, true, true, true), ValueError);
    EXPECT_THROW(ShaderVariant(IntegratorKind::Fixed, {}, VolumeAccess::Bricked, TexelCodec::Raw, true, false, true), ValueError);
    // The strict bound: where there is a data bound, under shading or an iso-surface.
    RenderSettings strict = e;
    strict.strictDataBound = true;
    EXPECT_NE(strict, e);
    EXPECT_TRUE(ShaderVariant::of(strict, VolumeAccess::Bricked, TexelCodec::Raw, true).dataStrict());
    strict.effects = {};
    EXPECT_FALSE(ShaderVariant::of(strict, VolumeAccess::Bricked, TexelCodec::Raw, true).dataStrict()) << "no effect it covers";
    strict.effects.shading = true;
    EXPECT_FALSE(ShaderVariant::of(strict, VolumeAccess::Bricked).dataStrict()) << "lossless";
    EXPECT_THROW(ShaderVariant(IntegratorKind::Fixed, {}, VolumeAccess::Texture, TexelCodec::Raw, true, true, false, true), ValueError);
    // Stand-ins: a variant of its own only where first samples are fast (bricked fixed steps
    // that take fast steps); zfp slots take none, step doubling's first samples are general.
    RenderSettings fixed = s;
    fixed.integrator.kind = IntegratorKind::Fixed;
    EXPECT_TRUE(ShaderVariant::of(fixed, VolumeAccess::Bricked, TexelCodec::Raw, false, false, true).standIns());
    EXPECT_NE(ShaderVariant::of(fixed, VolumeAccess::Bricked, TexelCodec::Raw, false, false, true),
              ShaderVariant::of(fixed, VolumeAccess::Bricked));
    EXPECT_EQ(ShaderVariant::of(fixed, VolumeAccess::Bricked, TexelCodec::Zfp, false, false, true),
              ShaderVariant::of(fixed, VolumeAccess::Bricked, TexelCodec::Zfp));
    EXPECT_FALSE(ShaderVariant::of(s, VolumeAccess::Bricked, TexelCodec::Raw, false, false, true).standIns());
    EXPECT_TRUE(hasDefine(ShaderVariant::of(fixed, VolumeAccess::Bricked, TexelCodec::Raw, false, false, true).defines(),
                          "BC_STAND_INS"));
    EXPECT_FALSE(hasDefine(ShaderVariant::of(fixed, VolumeAccess::Bricked).defines(), "BC_STAND_INS"));
    EXPECT_THROW(ShaderVariant(IntegratorKind::Fixed, {}, VolumeAccess::Texture, TexelCodec::Raw, false, false, false, false, true),
                 ValueError);
    EXPECT_THROW(ShaderVariant::of(s, VolumeAccess::Texture, TexelCodec::Zfp), ValueError);
    EXPECT_THROW(ShaderVariant::of(s, VolumeAccess::Texture, TexelCodec::Quantised), ValueError);
    // The transfer function's compares: 4 up to 4 points, 8 up to 8, a loop beyond; only the
    // count's define and key change.
    const ShaderVariant general = ShaderVariant::of(fixed, VolumeAccess::Texture);
    EXPECT_EQ(general.transferCompares(), 0);
    EXPECT_FALSE(hasDefine(general.defines(), "BC_TF_COMPARES"));
    for (auto [points, compares] : {std::pair{1, 4}, std::pair{4, 4}, std::pair{5, 8}, std::pair{8, 8}, std::pair{9, 0}, std::pair{256, 0}}) {
        const ShaderVariant v = general.forTransferPoints(std::size_t(points));
        EXPECT_EQ(v.transferCompares(), compares) << points;
        EXPECT_EQ(v.key(), compares ? general.key() + "/tf" + std::to_string(compares) : general.key()) << points;
        EXPECT_EQ(hasDefine(v.defines(), "BC_TF_COMPARES"), compares != 0) << points;
        EXPECT_EQ(v.defines().size(), general.defines().size() + (compares ? 1u : 0u)) << points;
        EXPECT_EQ(v.forTransferPoints(3).key(), general.key() + "/tf4");
    }
    std::sort(keys.begin(), keys.end());
    EXPECT_EQ(std::unique(keys.begin(), keys.end()), keys.end());
}

TEST(ShaderVariant, TheRayCastKernelCompilesInEveryVariantOnceACache)
{
    BC_REQUIRE_GL();
    // Every variant without estimates or stand-ins, and with them every integrator, access and
    // codec under all effects at once: their code sits only in the integrators' steps, the
    // surfaces and the ray's end, which all effects together reach; all with 4 transfer-function
    // compares (most functions'), and those of all effects without estimates with 8 and the loop
    // (the compares sit in one function of their own) (190 programs of the 1,812: about six
    // minutes on llvmpipe).
    KernelCache cache;
    std::size_t compiled = 0;
    for (const ShaderVariant& v : ShaderVariant::all()) {
        const Effects& e = v.effects();
        const bool allEffects = e.shading && e.isoSurface && e.meshes;
        if ((v.rayError() || v.standIns()) && !allEffects) continue;
        if (v.transferCompares() != 4 && !(allEffects && !v.rayError() && !v.standIns())) continue;
        EXPECT_NO_THROW(cache.program(v)) << v.key();
        ++compiled;
    }
    EXPECT_EQ(cache.compiled(), compiled);
    EXPECT_EQ(compiled, 190u);
    // The same variant again is the same program, not another compile.
    const gl::Program& first = cache.program(ShaderVariant::all().front());
    EXPECT_EQ(&cache.program(ShaderVariant::all().front()), &first);
    EXPECT_EQ(cache.compiled(), compiled);
}

}  // namespace
}  // namespace brickcast
