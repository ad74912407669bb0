// SPDX-License-Identifier: MIT
// Everything that controls how rays are integrated, shared by the GLSL kernel and the CPU
// reference: integrator, optical effects, shading and iso-surface parameters, background.
#pragma once

#include "render/transfer_function.h"

#include <array>
#include <string>
#include <vector>

namespace brickcast {

enum class IntegratorKind { Fixed, StepDoubling };

struct IntegratorSettings {
    IntegratorKind kind = IntegratorKind::Fixed;
    double step = 1.0 / 256;   ///< fixed: segment length; step doubling: initial step (world units)
    double tolerance = 1e-3;   ///< step doubling: accepted colour difference per step
    double hMin = 1.0 / 4096;  ///< step doubling: smallest step (always accepted)
    double hMax = 1.0 / 32;    ///< step doubling: largest step
    double termination = 1e-4;  ///< a ray stops once its transmittance falls below this (0: never)
    int maxSteps = 1 << 20;     ///< hard cap on integrator iterations per ray

    /// @throw ValueError naming the field and the allowed range.
    void validate() const;
};

/// Optical effects a scene may name. Emission-absorption is always on; each flag adds code to the
/// shader variant only when set.
struct Effects {
    bool shading = false;     ///< gradient Blinn-Phong with a headlight
    bool isoSurface = false;  ///< first hit of an iso-value, refined and shaded
    /// Meshes with the volume (render/mesh_set.h): set where a scene lists meshes.
    bool meshes = false;
    bool operator==(const Effects& o) const
    {
        return shading == o.shading && isoSurface == o.isoSurface && meshes == o.meshes;
    }
};

/// The table of effects: the name scenes use, the define ShaderVariant injects for it, its flag.
struct EffectInfo {
    const char* name;
    const char* define;
    bool Effects::*flag;
};
const std::vector<EffectInfo>& effectTable();

/// Effects from names. @throw ValueError for an unknown name, listing the known ones.
Effects parseEffects(const std::vector<std::string>& names);
std::vector<std::string> effectNames(const Effects& e);

struct ShadingSettings {
    double ambient = 0.3, diffuse = 0.7, specular = 0.3, shininess = 32;
    /// Gradient magnitude (data units per world unit) at which a sample is half shaded; the
    /// shading weight is |g| / (|g| + reference), so flat regions, whose normals are noise, stay
    /// unshaded. 0 picks 1 % of the transfer function's value span per world unit.
    double gradientReference = 0;
    void validate() const;
    double resolvedGradientReference(const TransferFunction& tf) const;
};

struct IsoSettings {
    double value = 0;
    std::array<double, 3> color{0.85, 0.8, 0.7};
    int refineSteps = 10;  ///< bisection steps after a sign change is found
    void validate() const;
};

/// How the volume is reconstructed between voxels (trilinear either way).
enum class Filter {
    Auto,     ///< float volumes as Texture; integer ones as Texture where the driver filters 16-bit
              ///< texels with float weights (llvmpipe: u8 then held as 16-bit texels, twice the
              ///< GPU memory, since its R8 weights have 8 bits: up to 1.3e-2 on the shaded MRI),
              ///< else as Exact
    Texture,  ///< filtered by the texture unit, texels as stored: fastest; its weights are as
              ///< exact as the texture coordinate (float precision for R16, R16F and R32F on
              ///< llvmpipe; 8 bits for R8 there and for every format on many GPUs)
    Exact,    ///< float weights from texel fetches everywhere, so in core and out of core, and any
              ///< two GPUs, agree to float rounding; u8 stays 8-bit
};

/// "auto", "texture" or "exact"; @throw ValueError listing them.
Filter parseFilter(const std::string& name);
const char* filterName(Filter f);

struct RenderSettings {
    IntegratorSettings integrator;
    Filter filter = Filter::Auto;

    /// Whether the texture unit filters a volume of float (or integer) texels, else the kernel
    /// weighs texel fetches; @p floatWeights: the driver's (gl::filtersWithFloatWeights()).
    bool textureFilters(bool floatTexels, bool floatWeights) const
    {
        return filter == Filter::Texture || (filter == Filter::Auto && (floatTexels || floatWeights));
    }
    /// Whether u8 values are held as 16-bit normalized texels (the same values: k * 257 / 65535
    /// = k / 255), so that a texture unit with float weights filters them with those.
    bool widenBytes(bool floatWeights) const { return filter == Filter::Auto && floatWeights; }
    Effects effects;
    ShadingSettings shading;
    IsoSettings iso;
    std::array<double, 3> background{0, 0, 0};
    /// Rays also return their error estimates (docs/error.md): the integrator's and, on lossy
    /// values, the data's. Not a scene field: the sampler turns it on (it stops on them); without
    /// it the kernel carries no code for them.
    bool estimates = false;
    /// With estimates on lossy values, under shading or an iso-surface: the data's bound also
    /// covers what the value error does to gradients (normals, shading weights) and iso crossings,
    /// a bound far above the typical error (docs/error.md "Shading and iso-surfaces"); without it
    /// the lit colour counts as emission and a crossing stays where the values put it.
    bool strictDataBound = false;
    /// Rays' error estimates whose order the sampler can measure by casting again at a coarser
    /// step (docs/error.md "The integrator's order"): fixed steps with estimates and no
    /// iso-surface (whose first-order hits and misses the estimate models itself).
    bool stepOrderMeasurable() const
    {
        return estimates && integrator.kind == IntegratorKind::Fixed && !effects.isoSurface;
    }

    void validate() const;
    /// Equal where rays could tell them apart: every field, but the step-doubling ones (tolerance,
    /// h_min, h_max) only under step doubling, as scene files write them. (ShaderVariant::of
    /// gives the kernel these settings need.)
    bool operator==(const RenderSettings& o) const;
    bool operator!=(const RenderSettings& o) const { return !(*this == o); }
};

}  // namespace brickcast
