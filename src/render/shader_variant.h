// SPDX-License-Identifier: MIT
// The ray-cast kernel's variants. A variant names what is compiled into raycast_points.comp: the
// integrator, the optical effects a scene asks for, how the kernel reaches the volume and how it
// decodes texels. It is the one place shader defines are made, it checks the combination once,
// and its key names a compiled program in a KernelCache. docs/architecture.md shows how an effect
// is added.
#pragma once

#include "gl/shader.h"
#include "render/render_settings.h"

#include <cstddef>
#include <string>
#include <vector>

namespace brickcast {

/// How the kernel reaches the volume: each is a GLSL file providing the hooks listed at the top of
/// shaders/raycast_points.comp.
enum class VolumeAccess {
    Texture,  ///< the whole volume in one 3D texture (shaders/volume_texture.glsl)
    Bricked,  ///< a brick store through a page table and a GPU brick pool
              ///< (shaders/volume_bricked.glsl)
};

/// How the kernel turns texels into values.
enum class TexelCodec {
    Raw,         ///< float values filtered by the texture unit (bricked: in fast steps; general
                 ///< lookups always use float weights)
    Normalized,  ///< trilinear from texel fetches with float weights: u8/u16 volumes and atlases,
                 ///< and float ones under Filter::Exact
    Zfp,         ///< bricked only: slots hold zfp payloads, each lookup decodes the blocks it reads
                 ///< (float weights; GpuDecode::Direct)
    Quantised,   ///< bricked only: slots hold q8/q16 codes (unsigned integer texels), each corner
                 ///< decoded with its brick's min and step (float weights; GpuDecode::Direct)
};

/// The codec @p settings' filter reads a volume (or atlas) of float or integer texels with, on the
/// current GL context's driver.
TexelCodec texelCodecFor(const RenderSettings& settings, bool floatTexels);

const char* volumeAccessName(VolumeAccess a);
const char* texelCodecName(TexelCodec c);

class ShaderVariant {
public:
    /// @throw ValueError for a codec the access cannot read (zfp in core).
    /// @param rayError rays return their integrator's error estimate (BC_RAY_ERROR); @param
    /// dataError also the bound of their colour error from lossy values (BC_DATA_ERROR, only with
    /// rayError; docs/error.md). @throw ValueError for a data error bound without the estimate.
    /// @param dataLod the data error bound also covers footprint level of detail, brick by brick
    /// (BC_DATA_LOD: bricked access with dataError only). @throw ValueError otherwise.
    /// @param dataStrict the bound also covers what lossy values do to gradients and iso crossings
    /// (BC_DATA_STRICT: with dataError, under shading or an iso-surface). @throw ValueError otherwise.
    /// @param standIns (bricked fixed steps, not zfp) a lookup may read another brick than the one
    /// it addresses: a preview pass's coarser stand-in for a missing brick, a failed brick's
    /// minimum (BC_STAND_INS: each step's first sample takes general lookups, not fast ones).
    /// @throw ValueError otherwise.
    ShaderVariant(IntegratorKind integrator, Effects effects, VolumeAccess access, TexelCodec codec,
                  bool rayError = false, bool dataError = false, bool dataLod = false, bool dataStrict = false,
                  bool standIns = false);
    /// The variant @p settings need on a volume reached through @p access; @p lossy: its values
    /// are (the data error bound, where settings.estimates asks for estimates); @p lod: bricks
    /// read at coarser levels bound their difference from level 0 too (with estimates); @p
    /// standIns: lookups may read stand-ins (ignored where first samples are general anyway:
    /// step doubling, zfp).
    static ShaderVariant of(const RenderSettings& settings, VolumeAccess access,
                            TexelCodec codec = TexelCodec::Raw, bool lossy = false, bool lod = false,
                            bool standIns = false);
    /// Every variant: each integrator, each set of effects, each access and the codecs it reads,
    /// without estimates, with the integrator's and with both (bricked: also with level of detail's;
    /// under shading or an iso-surface, the data's strict bound too); bricked fixed steps with fast
    /// ones (not zfp), each of those also with stand-ins; and each of them with each of
    /// transferCompareCounts().
    static std::vector<ShaderVariant> all();

    /// This variant for a transfer function of @p points control points: the kernel compares a
    /// value with that many points or more written out, no loop (BC_TF_COMPARES: 4 or 8), or,
    /// above 8, counts them in a loop (0, the constructor's). llvmpipe runs both sides of every
    /// branch, so a kernel that can take either pays for both: a fixed count saves a third of
    /// the instructions a sample takes on an unshaded scene (docs/performance.md).
    ShaderVariant forTransferPoints(std::size_t points) const;
    /// The compare counts variants are compiled with: 4, 8 and 0 (the loop).
    static std::vector<int> transferCompareCounts() { return {4, 8, 0}; }

    /// The #defines of this variant, and nothing else.
    std::vector<gl::Define> defines() const;
    /// Names the variant, e.g. "step-doubling+shading/bricked/raw"; equal keys, equal programs.
    std::string key() const;
    /// The kernel's file in shaders/.
    static const char* kernelFile() { return "raycast_points.comp"; }

    IntegratorKind integrator() const { return mIntegrator; }
    const Effects& effects() const { return mEffects; }
    VolumeAccess access() const { return mAccess; }
    TexelCodec codec() const { return mCodec; }
    bool rayError() const { return mRayError; }
    bool dataError() const { return mDataError; }
    bool dataLod() const { return mDataLod; }
    bool dataStrict() const { return mDataStrict; }
    bool standIns() const { return mStandIns; }
    /// Transfer-function points compared without a loop (0: counted in a loop, any number).
    int transferCompares() const { return mTfCompares; }
    bool operator==(const ShaderVariant& o) const { return key() == o.key(); }
    bool operator!=(const ShaderVariant& o) const { return !(*this == o); }

private:
    IntegratorKind mIntegrator;
    Effects mEffects;
    VolumeAccess mAccess;
    TexelCodec mCodec;
    bool mRayError;
    bool mDataLod = false;
    bool mDataError;
    bool mDataStrict = false;
    bool mStandIns = false;
    int mTfCompares = 0;
};

}  // namespace brickcast
