// SPDX-License-Identifier: MIT
// The progressive API the viewer and the harness drive: begin(scene, camera) sets up the kernel for
// a scene (or, for the same volume, only what changed), step() runs one sampler iteration, image()
// is the current reconstruction at any time. A new camera or transfer function restarts the
// sampler from the initial grid; stopping is not calling step() again. A scene whose volume is a
// brick store renders out of core (BrickedRaycaster) with the given budgets; its brick caches
// survive camera and transfer-function changes.
#pragma once

#include "store/brick_store.h"
#include "render/bricked_raycaster.h"
#include "render/gpu_raycaster.h"
#include "render/kernel_cache.h"
#include "render/render_volume.h"
#include "sampler/adaptive_sampler.h"
#include "app/backend.h"
#include "app/point_evaluators.h"

#include <memory>
#include <string>

namespace brickcast::app {



struct OutOfCoreOptions {
    std::size_t gpuBudgetBytes = std::size_t(512) << 20;
    std::size_t hostBudgetBytes = std::size_t(1024) << 20;
    bool tolerateMissing = false;
    /// Interactive use: time-sliced iterations (advance()) never wait for a batch's bricks; coarser
    /// resident levels stand in for the first image while they stream (StreamingPointEvaluator).
    bool streaming = false;
};

/// Where a store's or a scene's in-core volume's meshes are placed (a store's orientation, also
/// when the scene's store is rendered in core; other in-core volumes have none).
MeshPlacement meshPlacementOf(const BrickStore& store);
MeshPlacement meshPlacementOf(const Scene& scene, const RenderVolume& volume);
/// The largest value error of @p scene's volume read in core: a store's level 0 as stored
/// (valueErrorBound with the raw codec), 0 for other sources.
double inCoreValueError(const Scene& scene);

class ProgressiveRender {
public:
    /// @param options sampler options; @param cpu use the CPU reference instead of the GLSL kernel
    /// (which needs a current GL context for the object's lifetime); @param outOfCore budgets for
    /// brick stores (the CPU reference reads a store's level 0 in core).
    ProgressiveRender(const SamplerOptions& options, bool cpu = false, const OutOfCoreOptions& outOfCore = {});
    ~ProgressiveRender();

    /// Starts (or restarts) on @p scene seen through @p camera at the scene's image size. The volume
    /// is loaded once per volume source; a changed camera or transfer function keeps it.
    /// @throw brickcast::Error for bad scenes or GL failures.
    void begin(const Scene& scene, const Camera& camera);
    IterationStats step();
    /// Compiles the current driver's ray-casting kernel (and a store's decoding pass) by
    /// dispatching it over no rays (GpuRaycaster/BrickedRaycaster::compileKernel), so the
    /// iterations that follow time ray casting only: the harness and `render --sampler` call it
    /// before their iterations. Returns its seconds; 0 for the CPU reference.
    double compileKernels();
    /// AdaptiveSampler::advance on the current view.
    bool advance(Clock::time_point deadline);
    /// The streaming evaluator (stores with OutOfCoreOptions::streaming), null otherwise.
    const StreamingPointEvaluator* streaming() const { return dynamic_cast<const StreamingPointEvaluator*>(mEval.get()); }
    /// New sampler options (method, m, tolerance, ...); the next begin() starts a fresh sampler and
    /// keeps the volume, the kernel and the brick caches. @throw ValueError for bad options.
    void setOptions(const SamplerOptions& options);
    const SamplerOptions& options() const { return mOptions; }
    bool done() const { return mSampler && mSampler->done(); }
    /// True once begin() made a sampler (sampler() may be called).
    bool started() const { return mSampler != nullptr; }
    const AdaptiveSampler& sampler() const { return *mSampler; }
    /// The renderer of the current volume (valid after begin()).
    Backend backend() const { return mBackend; }
    /// What is rendered, for reports ("generator ...", "store PATH (...)").
    std::string volumeDescription() const;
    /// The in-core volume (null for stores rendered out of core, and before begin()).
    const RenderVolume* inCoreVolume() const { return mVolume.get(); }
    /// The GLSL driver for in-core volumes (null otherwise), for its compile and upload timings.
    const GpuRaycaster* gpu() const { return mGpu.get(); }
    /// The out-of-core driver for brick stores (null otherwise), for its counters.
    const BrickedRaycaster* outOfCore() const { return mBricked.get(); }
    BrickedRaycaster* outOfCore() { return mBricked.get(); }
    const BrickStore* store() const { return mStore.get(); }
    /// The largest error of the values the current volume's rays read (docs/error.md).
    double valueError() const { return mValueError; }
    /// Whether the data error bound covers footprint level of detail (BrickedRaycaster::boundsLevelOfDetail()).
    bool boundsLevelOfDetail() const { return mBricked && mBricked->boundsLevelOfDetail(); }

private:
    void beginOn(const Scene& scene, const Camera& camera);

    SamplerOptions mOptions;
    bool mCpu;
    OutOfCoreOptions mOutOfCore;
    Backend mBackend = Backend::Glsl;
    std::string mVolumeKey;
    std::string mMeshKey;  ///< the scene's meshes (JSON) and volume key that mMeshes was loaded for
    MeshSet mMeshes;
    RenderSettings mSettings;   ///< those the current GPU driver (mGpu or mBricked) was built for (estimates on)
    GpuCodec mGpuCodec;         ///< the one mBricked was built for, and how it decodes
    GpuDecode mGpuDecode = GpuDecode::Cached;
    double mGpuDecodedShare = kDefaultDecodedShare;
    KernelCache mKernels;       ///< outlives the drivers below: they use its programs
    std::unique_ptr<RenderVolume> mVolume;
    std::unique_ptr<BrickStore> mStore;
    std::unique_ptr<GpuRaycaster> mGpu;
    std::unique_ptr<BrickedRaycaster> mBricked;
    std::unique_ptr<CpuRaycaster> mCpuCaster;
    std::unique_ptr<PointEvaluator> mEval;
    std::unique_ptr<AdaptiveSampler> mSampler;
    double mValueError = 0;
    CameraFrame mFrame;  ///< the current view's, for compileKernels()
};

}  // namespace brickcast::app
