// SPDX-License-Identifier: MIT
#include "sampler/progressive_render.h"

#include "scene/scene.h"

namespace brickcast {

ProgressiveRender::ProgressiveRender(const SamplerOptions& options, bool cpu) : mOptions(options), mCpu(cpu)
{
    mOptions.validate();
}

ProgressiveRender::~ProgressiveRender() = default;

void ProgressiveRender::begin(const Scene& scene, const Camera& camera)
{
    std::string key = scene.toJson()["volume"].dump();
    if (!mVolume || key != mVolumeKey) {
        mEval.reset();
        mGpu.reset();
        mCpuCaster.reset();
        mVolume = std::make_unique<RenderVolume>(scene.volume.load());
        mVolumeKey = key;
    }
    CameraFrame frame = CameraFrame::make(camera, scene.width, scene.height);
    // The kernel variant and the transfer function follow the scene; both are cheap to rebuild
    // next to a render, and rebuilding keeps every setting in step with the scene.
    if (mCpu) {
        mCpuCaster = std::make_unique<CpuRaycaster>(*mVolume, scene.transferFunction, scene.settings);
        mEval = std::make_unique<CpuPointEvaluator>(*mCpuCaster, frame);
    } else {
        mGpu = std::make_unique<GpuRaycaster>(*mVolume, scene.transferFunction, scene.settings);
        mEval = std::make_unique<GpuPointEvaluator>(*mGpu, frame);
    }
    if (mSampler && mWidth == scene.width && mHeight == scene.height) {
        mSampler->restart(mEval.get());
    } else {
        mSampler = std::make_unique<AdaptiveSampler>(scene.width, scene.height, mOptions, *mEval);
        mWidth = scene.width;
        mHeight = scene.height;
    }
}

IterationStats ProgressiveRender::step()
{
    return mSampler->step();
}

}  // namespace brickcast
