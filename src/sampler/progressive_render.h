// SPDX-License-Identifier: MIT
// The progressive API the viewer and the harness drive: begin(scene, camera) sets up the kernel for
// a scene (or, for the same volume, only what changed), step() runs one sampler iteration, image()
// is the current reconstruction at any time. A new camera or transfer function restarts the
// sampler from the initial grid; stopping is not calling step() again.
#pragma once

#include "render/gpu_raycaster.h"
#include "render/render_volume.h"
#include "sampler/adaptive_sampler.h"
#include "sampler/point_evaluator.h"

#include <memory>

namespace brickcast {

struct Scene;

class ProgressiveRender {
public:
    /// @param options sampler options; @param cpu use the CPU reference instead of the GLSL kernel
    /// (which needs a current GL context for the object's lifetime).
    ProgressiveRender(const SamplerOptions& options, bool cpu = false);
    ~ProgressiveRender();

    /// Starts (or restarts) on @p scene seen through @p camera at the scene's image size. The volume
    /// is loaded once per volume source; a changed camera or transfer function keeps it.
    /// @throw brickcast::Error for bad scenes or GL failures.
    void begin(const Scene& scene, const Camera& camera);
    IterationStats step();
    bool done() const { return mSampler && mSampler->done(); }
    const AdaptiveSampler& sampler() const { return *mSampler; }
    const RenderVolume& volume() const { return *mVolume; }
    /// The GLSL driver (null with the CPU reference), for its compile and upload timings.
    const GpuRaycaster* gpu() const { return mGpu.get(); }

private:
    SamplerOptions mOptions;
    bool mCpu;
    std::string mVolumeKey;
    std::unique_ptr<RenderVolume> mVolume;
    std::unique_ptr<GpuRaycaster> mGpu;
    std::unique_ptr<CpuRaycaster> mCpuCaster;
    std::unique_ptr<PointEvaluator> mEval;
    std::unique_ptr<AdaptiveSampler> mSampler;
    int mWidth = 0, mHeight = 0;
};

}  // namespace brickcast
