// SPDX-License-Identifier: MIT
// Driver of the GLSL ray-cast kernel (shaders/raycast_points.comp) for in-core volumes: compiles
// the shader variant the settings call for, uploads the volume as a 3D texture in its own value
// type (R8, R16 or R32F) and the transfer function, then casts rays for any list of image-plane
// points. Full images, reference images and the adaptive sampler all go through castPoints.
#pragma once

#include "gl/objects.h"
#include "gl/shader.h"
#include "render/camera.h"
#include "render/cpu_raycaster.h"
#include "render/empty_space.h"
#include "render/kernel_cache.h"
#include "render/mesh_layer.h"
#include "render/render_settings.h"
#include "render/render_volume.h"
#include "render/transfer_function.h"

#include "shaders/raycast_layout.h"

#include <functional>
#include <memory>
#include <vector>

namespace brickcast {

struct GpuTimings {
    double compileSeconds = 0;  ///< shader variant compile + link (a look-up when the kernel cache had it)
    double uploadSeconds = 0;   ///< volume texture and transfer function
};

class GpuRaycaster {
public:
    /// Needs a current OpenGL 4.5 context. The kernel comes from @p kernels when given (it must
    /// outlive this driver), else from a cache of its own. @p valueError > 0: the volume's values
    /// are off by up to this much (a lossy store), and with settings.estimates rays bound the
    /// colour error it causes (RayOutput::dataError). @throw GlError (compile errors name file and line), ValueError for
    /// invalid settings.
    GpuRaycaster(const RenderVolume& volume, const TransferFunction& tf,
                 const RenderSettings& settings, KernelCache* kernels = nullptr, double valueError = 0);
    /// Neither copied nor moved: mProgram may point into mOwnKernels.
    GpuRaycaster(const GpuRaycaster&) = delete;
    GpuRaycaster& operator=(const GpuRaycaster&) = delete;

    /// Called after each dispatched chunk with the number of rays done so far.
    using ProgressFn = std::function<void(std::size_t done)>;

    /// Casts one ray per point, in chunks of at most @p chunk rays, and waits for the results.
    std::vector<RayOutput> castPoints(const CameraFrame& frame,
                                      const std::vector<glm::vec2>& points,
                                      const ProgressFn& progress = {}, std::size_t chunk = 1 << 16);
    /// Dispatches the kernel once over no rays, with everything bound as castPoints binds it, so
    /// a driver that compiles a program at its first dispatch (llvmpipe: seconds for the large
    /// variants) does it now; timed casts after it measure ray casting only. Casts nothing.
    void compileKernel(const CameraFrame& frame);

    /// Replaces the transfer function and re-evaluates which blocks are empty. The kernel stays
    /// unless the function has another size class (ShaderVariant::forTransferPoints): then that
    /// kernel is taken from the cache, compiled on first use (@throw GlError, the driver as it was).
    void setTransferFunction(const TransferFunction& tf);
    /// Meshes with the volume (the meshes effect): rasterised for each new camera frame, their
    /// surfaces end rays (render/mesh_layer.h). Kept (move it in where the caller needs no copy);
    /// needs this driver's context current.
    void setMeshes(MeshSet meshes);
    /// The uploaded meshes (nullptr before setMeshes): the viewer toggles them here.
    MeshLayer* meshLayer() { return mMeshLayer.get(); }

    /// Blocks of this many voxels a side are skipped where the transfer function makes them
    /// transparent (the default brick size of a store, so both paths skip the same space).
    static constexpr int kDefaultEmptyBlock = 32;
    /// Turns empty-space skipping on or off, with blocks of @p blockSize voxels (a power of two
    /// in [1, 1024]). Never changes the image; skipped samples are not counted.
    void setEmptySkipping(bool on, int blockSize = kDefaultEmptyBlock);
    /// Blocks empty under the current transfer function (0 with skipping off).
    std::size_t emptyBlocks() const { return mEmptyBlocks; }

    const GpuTimings& timings() const { return mTimings; }
    const ShaderVariant& variant() const { return mVariant; }
    const RenderSettings& settings() const { return mSettings; }
    /// Casts take the fixed step times @p scale (> 0; 1: the settings' own). The sampler's
    /// order measure (docs/error.md) casts a few rays at 3 h.
    void setStepScale(double scale);

private:
    /// Grows the point and result buffers to hold @p n rays (kept for later calls).
    void reserveRays(std::size_t n);
    /// Uploads the frame's parameters and binds the kernel's buffers and textures.
    void bindKernel(const CameraFrame& frame);

    const RenderVolume& mVolume;
    RenderSettings mSettings;
    double mStepScale = 1;
    ShaderVariant mVariant;
    KernelCache mOwnKernels;
    KernelCache* mKernels = nullptr;  ///< the given cache, or mOwnKernels
    const gl::Program* mProgram = nullptr;
    gl::Texture3D mTexture;
    gl::Buffer mTf;
    gl::Buffer mParams;
    bool mSkipEmpty = true;
    std::unique_ptr<MeshLayer> mMeshLayer;
    BlockRanges mBlocks;
    gl::Buffer mBlockMin, mBlockReach;
    std::size_t mEmptyBlocks = 0;
    TransferFunction mTfCopy;
    int mTfCount = 0;
    double mValueScale = 1;
    double mGradientReference = 0;
    double mValueError = 0;
    DataSlack mSlack;
    gl::Buffer mSlackBuf;
    // Points and results of castPoints, kept for the next call (grown when a call needs more).
    gl::Buffer mPointBuf, mResultBuf;
    GpuTimings mTimings;
};

/// The kernel's uniform block for one frame (shared by the in-core and brick-store drivers), with
/// the fixed step times @p stepScale (setStepScale()).
gpu::RaycastParams makeRaycastParams(const CameraFrame& frame, const glm::dvec3& boxMin, const glm::dvec3& boxMax,
                                     const glm::dvec3& voxelWorld, double valueScale, const RenderSettings& s,
                                     int tfCount, double gradientReference, double stepScale);
/// The data error's fields of @p p and its slack table as the kernel reads them (DataSlackBlock).
/// @p rows: the rows the kernel may read (the table's, zero-padded).
std::vector<glm::vec4> packDataSlack(const DataSlack& slack, const RenderSettings& s, gpu::RaycastParams& p, std::size_t rows);
/// Transfer-function control points as the kernel reads them, less those that change no value:
/// a point whose emission and absorption (in float) equal both its neighbours', or its one
/// neighbour's at an end (between equal points the kernel's interpolation returns that value
/// exactly; beyond the ends the end value holds), unless the segment it would join is wider than
/// float can hold. At least one point. Fewer points, fewer compares a sample
/// (ShaderVariant::forTransferPoints).
std::vector<gpu::TfPoint> packTransferFunction(const TransferFunction& tf);

/// Pixel centres of a width x height image, row by row from the top.
std::vector<glm::vec2> pixelCentres(int width, int height);

}  // namespace brickcast
