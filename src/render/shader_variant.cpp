// SPDX-License-Identifier: MIT
#include "render/shader_variant.h"

#include "core/error.h"
#include "gl/context.h"

namespace brickcast {

namespace {
struct AccessInfo {
    VolumeAccess access;
    const char* name;
    const char* define;
};
const AccessInfo kAccesses[] = {
    {VolumeAccess::Texture, "texture", "BC_VOLUME_TEXTURE"},
    {VolumeAccess::Bricked, "bricked", "BC_VOLUME_BRICKED"},
};

struct CodecInfo {
    TexelCodec codec;
    const char* name;
    const char* define;  ///< nullptr: none
};
const CodecInfo kCodecs[] = {
    {TexelCodec::Raw, "raw", nullptr},
    {TexelCodec::Normalized, "normalized", "BC_TEXEL_NORMALIZED"},
    {TexelCodec::Zfp, "zfp", "BC_TEXEL_ZFP"},
    {TexelCodec::Quantised, "quantised", "BC_TEXEL_QUANTISED"},
};

bool reads(VolumeAccess a, TexelCodec c)
{
    return (c != TexelCodec::Zfp && c != TexelCodec::Quantised) || a == VolumeAccess::Bricked;
}

/// Whether the kernel reads a step's first samples with fast lookups (shaders/volume_bricked.glsl,
/// BC_FAST_FIRST): bricked fixed steps whose codec takes fast steps (not zfp). Only there does a
/// pass whose lookups may read stand-ins need a variant of its own.
bool takesFastFirstSteps(IntegratorKind integrator, VolumeAccess a, TexelCodec c)
{
    return integrator == IntegratorKind::Fixed && a == VolumeAccess::Bricked && c != TexelCodec::Zfp;
}

const char* integratorName(IntegratorKind k)
{
    return k == IntegratorKind::Fixed ? "fixed" : "step-doubling";
}
}  // namespace

TexelCodec texelCodecFor(const RenderSettings& settings, bool floatTexels)
{
    return settings.textureFilters(floatTexels, gl::filtersWithFloatWeights()) ? TexelCodec::Raw : TexelCodec::Normalized;
}

const char* volumeAccessName(VolumeAccess a)
{
    for (const auto& i : kAccesses)
        if (i.access == a) return i.name;
    BC_CHECK(false);
    return "";
}

const char* texelCodecName(TexelCodec c)
{
    for (const auto& i : kCodecs)
        if (i.codec == c) return i.name;
    BC_CHECK(false);
    return "";
}

ShaderVariant::ShaderVariant(IntegratorKind integrator, Effects effects, VolumeAccess access, TexelCodec codec,
                             bool rayError, bool dataError, bool dataLod, bool dataStrict, bool standIns)
    : mIntegrator(integrator), mEffects(effects), mAccess(access), mCodec(codec), mRayError(rayError),
      mDataLod(dataLod), mDataError(dataError), mDataStrict(dataStrict), mStandIns(standIns)
{
    if (standIns && !takesFastFirstSteps(integrator, access, codec))
        throw ValueError("only bricked fixed steps read their first samples fast, so only they have a stand-in variant");
    if (dataStrict && !(dataError && (effects.shading || effects.isoSurface)))
        throw ValueError("the strict data error bound is the data error bound's, under shading or an iso-surface");
    if (dataError && !rayError) throw ValueError("the data error bound comes with the rays' error estimates");
    if (dataLod && !(dataError && access == VolumeAccess::Bricked))
        throw ValueError("the level of detail's data error is bounded by bricked rays with the data error bound only");
    if (!reads(access, codec))
        throw ValueError(std::string("the ") + volumeAccessName(access) + " access cannot read " + texelCodecName(codec) + " texels");
}

ShaderVariant ShaderVariant::of(const RenderSettings& settings, VolumeAccess access,
                                TexelCodec codec, bool lossy, bool lod, bool standIns)
{
    const bool data = settings.estimates && (lossy || lod);
    return ShaderVariant(settings.integrator.kind, settings.effects, access, codec, settings.estimates, data,
                         settings.estimates && lod,
                         data && settings.strictDataBound && (settings.effects.shading || settings.effects.isoSurface),
                         standIns && takesFastFirstSteps(settings.integrator.kind, access, codec));
}

std::vector<ShaderVariant> ShaderVariant::all()
{
    std::vector<ShaderVariant> out;
    const std::size_t effectSets = std::size_t(1) << effectTable().size();
    for (IntegratorKind integrator : {IntegratorKind::Fixed, IntegratorKind::StepDoubling})
        for (std::size_t bits = 0; bits < effectSets; ++bits) {
            Effects e;
            for (std::size_t k = 0; k < effectTable().size(); ++k)
                if (bits & (std::size_t(1) << k)) e.*effectTable()[k].flag = true;
            for (const auto& a : kAccesses)
                for (const auto& c : kCodecs)
                    if (reads(a.access, c.codec))
                        for (int estimates = 0; estimates < (a.access == VolumeAccess::Bricked ? 4 : 3); ++estimates)
                            for (bool strict : {false, true})
                                for (bool standIns : {false, true}) {
                                    if (strict && !(estimates >= 2 && (e.shading || e.isoSurface))) continue;
                                    if (standIns && !takesFastFirstSteps(integrator, a.access, c.codec)) continue;
                                    const ShaderVariant v(integrator, e, a.access, c.codec, estimates >= 1,
                                                          estimates >= 2, estimates == 3, strict, standIns);
                                    for (int compares : transferCompareCounts()) {
                                        out.push_back(v);
                                        out.back().mTfCompares = compares;
                                    }
                                }
        }
    return out;
}

ShaderVariant ShaderVariant::forTransferPoints(std::size_t points) const
{
    ShaderVariant v = *this;
    v.mTfCompares = points <= 4 ? 4 : points <= 8 ? 8 : 0;
    return v;
}

std::vector<gl::Define> ShaderVariant::defines() const
{
    std::vector<gl::Define> d;
    d.emplace_back(mIntegrator == IntegratorKind::Fixed ? "BC_INTEGRATOR_FIXED"
                                                        : "BC_INTEGRATOR_STEP_DOUBLING",
                   "1");
    for (const auto& info : effectTable())
        if (mEffects.*info.flag) d.emplace_back(info.define, "1");
    for (const auto& a : kAccesses)
        if (a.access == mAccess) d.emplace_back(a.define, "1");
    for (const auto& c : kCodecs)
        if (c.codec == mCodec && c.define) d.emplace_back(c.define, "1");
    if (mRayError) d.emplace_back("BC_RAY_ERROR", "1");
    if (mDataError) d.emplace_back("BC_DATA_ERROR", "1");
    if (mDataLod) d.emplace_back("BC_DATA_LOD", "1");
    if (mDataStrict) d.emplace_back("BC_DATA_STRICT", "1");
    if (mStandIns) d.emplace_back("BC_STAND_INS", "1");
    if (mTfCompares > 0) d.emplace_back("BC_TF_COMPARES", std::to_string(mTfCompares));
    return d;
}

std::string ShaderVariant::key() const
{
    std::string k = integratorName(mIntegrator);
    for (const auto& info : effectTable())
        if (mEffects.*info.flag) k += std::string("+") + info.name;
    return k + "/" + volumeAccessName(mAccess) + "/" + texelCodecName(mCodec) +
           (mDataLod ? "/ray+data+lod-error" : mDataError ? "/ray+data-error" : mRayError ? "/ray-error" : "") +
           (mDataStrict ? "+strict" : "") + (mStandIns ? "/stand-ins" : "") +
           (mTfCompares > 0 ? "/tf" + std::to_string(mTfCompares) : "");
}

}  // namespace brickcast
