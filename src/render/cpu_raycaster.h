// SPDX-License-Identifier: MIT
// The CPU reference ray caster: the same emission-absorption model, integrators and effects as
// the GLSL kernel (shaders/raycast_points.comp), evaluated in double precision. It is the ground
// truth of the tests; keep the two in step (docs/rendering.md describes the model both follow).
#pragma once

#include "render/camera.h"
#include "render/error_bounds.h"
#include "render/mesh_set.h"
#include "render/render_settings.h"
#include "render/render_volume.h"
#include "render/transfer_function.h"

#include <cstdint>
#include <limits>
#include <vector>

namespace brickcast {

/// What a ray returns, on either implementation.
struct RayOutput {
    glm::dvec4 color{0, 0, 0, 0};  ///< rgb over the background, a = 1 - transmittance
    std::uint32_t samples = 0;     ///< integration samples
    std::uint32_t lookups = 0;     ///< all volume lookups (samples + gradients + iso refinement)
    std::uint32_t steps = 0;       ///< integrator iterations
    std::uint32_t flags = 0;       ///< BC_FLAG_* of shaders/raycast_layout.h
    double rayError = 0;           ///< the integrator's error estimate (rgb norm; docs/error.md), under settings.estimates
    double dataError = 0;          ///< first-order bound of the colour error from lossy values (rgb norm)
};

class CpuRaycaster {
public:
    /// @throw ValueError if @p settings are invalid.
    CpuRaycaster(const RenderVolume& volume, const TransferFunction& tf,
                 const RenderSettings& settings);

    /// @param meshNear, meshFar mesh surfaces count between these t (meshNear() and meshFar() of
    /// the ray's frame: the GLSL path's rasteriser clips there).
    RayOutput cast(const Ray& ray, double meshNear = 0,
                   double meshFar = std::numeric_limits<double>::infinity()) const;
    /// Meshes with the volume, used under the meshes effect (@p meshes must outlive the ray
    /// caster; nullptr: none). castPoints() chooses footprint fragments for its frame in it.
    void setMeshes(MeshSet* meshes);
    /// The volume's values are off by up to @p delta (a lossy store or codec): with
    /// settings.estimates, rays bound the colour error that causes (RayOutput::dataError). 0: lossless.
    void setValueError(double delta);
    const RenderSettings& settings() const { return mSettings; }
    /// Casts take the fixed step times @p scale (> 0; 1: the settings' own), as GpuRaycaster's.
    void setStepScale(double scale);

    /// Where the GLSL path's rasteriser starts to see surfaces along @p ray of @p frame.
    static double meshNear(const CameraFrame& frame, const Ray& ray);
    static double meshFar(const CameraFrame& frame, const Ray& ray);

    /// Casts the rays of @p points (pixel coordinates) through @p frame on @p threads threads (0:
    /// all cores).
    std::vector<RayOutput> castPoints(const CameraFrame& frame,
                                      const std::vector<glm::dvec2>& points,
                                      unsigned threads = 0) const;

private:
    const RenderVolume& mVolume;  ///< must outlive the ray caster
    TransferFunction mTf;
    RenderSettings mSettings;
    RenderSettings mCast;  ///< what rays take: mSettings with the step scaled
    MeshSet* mMeshes = nullptr;
    DataSlack mSlack;  ///< empty when lossless
};

}  // namespace brickcast
