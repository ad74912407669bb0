// SPDX-License-Identifier: MIT
#include "app/progressive_render.h"

#include "core/error.h"
#include "core/stopwatch.h"
#include "scene/scene.h"
#include "render/error_bounds.h"

namespace brickcast::app {

ProgressiveRender::ProgressiveRender(const SamplerOptions& options, bool cpu, const OutOfCoreOptions& outOfCore)
    : mOptions(options), mCpu(cpu), mOutOfCore(outOfCore)
{
    mOptions.validate();
}

ProgressiveRender::~ProgressiveRender() = default;

std::string ProgressiveRender::volumeDescription() const
{
    if (mStore) return "store " + mStore->path() + " (" + mStore->info().source + ")";
    return mVolume ? mVolume->volume().description() : std::string();
}

void ProgressiveRender::begin(const Scene& scene, const Camera& camera)
{
    try {
        beginOn(scene, camera);
    } catch (...) {
        // A driver that failed to build may have replaced the one the evaluator and the sampler
        // pointed at: drop both (started() is false until a begin() succeeds).
        mSampler.reset();
        mEval.reset();
        throw;
    }
}

MeshPlacement meshPlacementOf(const BrickStore& store)
{
    const StoreInfo& info = store.info();
    MeshPlacement where;
    where.dims = info.dims;
    where.spacing = info.spacing;
    where.orientation = info.orientation;
    return where;
}

MeshPlacement meshPlacementOf(const Scene& scene, const RenderVolume& volume)
{
    // A store rendered in core (the CPU reference) keeps the store's physical frame.
    if (scene.volume.kind == VolumeSource::Kind::Store) return meshPlacementOf(*BrickStore::open(scene.volume.store));
    MeshPlacement where;
    where.dims = volume.volume().dims();
    where.spacing = volume.volume().spacing();
    return where;
}

double inCoreValueError(const Scene& scene)
{
    if (scene.volume.kind != VolumeSource::Kind::Store) return 0;
    return valueErrorBound(*BrickStore::open(scene.volume.store), GpuCodec{});
}

void ProgressiveRender::beginOn(const Scene& scene, const Camera& camera)
{
    // The volume is loaded again only for another volume source (its JSON names it whole).
    const std::string key = scene.toJson()["volume"].dump();
    mBackend = chooseBackend(scene.volume, mCpu);
    const bool outOfCore = mBackend == Backend::GlslOutOfCore;
    if ((!mVolume && !mStore) || key != mVolumeKey) {
        mEval.reset();
        mGpu.reset();
        mBricked.reset();
        mCpuCaster.reset();
        mVolume.reset();
        mStore.reset();
        if (outOfCore) mStore = BrickStore::open(scene.volume.store);
        else mVolume = std::make_unique<RenderVolume>(scene.volume.load());
        mValueError = outOfCore ? 0.0 : inCoreValueError(scene);
        mVolumeKey = key;
    }
    // The meshes are loaded again only when they or the volume change; showing or hiding one
    // (the viewer's toggles) keeps them.
    nlohmann::json meshJson = scene.toJson().value("meshes", nlohmann::json::array());
    for (auto& m : meshJson) m.erase("visible");
    const std::string meshKey = meshJson.dump() + key;
    const bool newMeshes = meshKey != mMeshKey;
    if (newMeshes) {
        mMeshes = MeshSet();
        mMeshKey.clear();
        if (!scene.meshes.empty())
            mMeshes = MeshSet::load(scene.meshes, mStore ? meshPlacementOf(*mStore) : meshPlacementOf(scene, *mVolume));
        mMeshKey = meshKey;
    }
    for (std::size_t i = 0; i < scene.meshes.size(); ++i) {
        mMeshes.setVisible(i, scene.meshes[i].visible);
        MeshLayer* layer = mGpu ? mGpu->meshLayer() : mBricked ? mBricked->meshLayer() : nullptr;
        if (layer && !newMeshes) layer->setVisible(i, scene.meshes[i].visible);
    }
    CameraFrame frame = CameraFrame::make(camera, scene.width, scene.height);
    mFrame = frame;
    // The GPU drivers are kept while only the camera or the transfer function changes (the
    // out-of-core one keeps its brick caches warm; a function of another size class switches
    // their kernel, from mKernels); new settings build a new driver, whose kernel comes from
    // mKernels when its variant was compiled before.
    // The sampler stops on the rays' own error estimates too (docs/error.md).
    RenderSettings settings = scene.settings;
    settings.estimates = true;
    const bool sameSettings = settings == mSettings;
    if (mCpu) {
        mCpuCaster = std::make_unique<CpuRaycaster>(*mVolume, scene.transferFunction, settings);
        mCpuCaster->setMeshes(&mMeshes);
        mCpuCaster->setValueError(mValueError);
        mEval = std::make_unique<CpuPointEvaluator>(*mCpuCaster, frame);
    } else if (outOfCore) {
        if (!mBricked || !sameSettings || scene.volume.gpuCodec != mGpuCodec || scene.volume.gpuDecode != mGpuDecode ||
            scene.volume.gpuDecodedShare != mGpuDecodedShare) {
            mBricked.reset();
            mBricked = std::make_unique<BrickedRaycaster>(*mStore, scene.transferFunction, settings,
                                                          parseLod(scene.volume.lod), mOutOfCore.gpuBudgetBytes,
                                                          mOutOfCore.hostBudgetBytes, &mKernels, scene.volume.gpuCodec,
                                                          scene.volume.gpuDecode, scene.volume.gpuDecodedShare);
            mGpuCodec = scene.volume.gpuCodec;
            mGpuDecode = scene.volume.gpuDecode;
            mGpuDecodedShare = scene.volume.gpuDecodedShare;
            mBricked->setTolerateMissing(mOutOfCore.tolerateMissing);
            mValueError = mBricked->valueError();
            if (scene.settings.effects.meshes) mBricked->setMeshes(mMeshes);
        } else {
            mBricked->setTransferFunction(scene.transferFunction);
            if (newMeshes && scene.settings.effects.meshes) mBricked->setMeshes(mMeshes);
        }
        if (mOutOfCore.streaming) mEval = std::make_unique<StreamingPointEvaluator>(*mBricked, frame);
        else mEval = std::make_unique<BrickedPointEvaluator>(*mBricked, frame);
    } else {
        // The volume texture stays while only the camera or the transfer function change (every
        // frame of a camera drag restarts the sampler), and the kernel unless the function's
        // size class does.
        if (!mGpu || !sameSettings) {
            mGpu.reset();
            mGpu = std::make_unique<GpuRaycaster>(*mVolume, scene.transferFunction, settings, &mKernels, mValueError);
            if (scene.settings.effects.meshes) mGpu->setMeshes(mMeshes);
        } else {
            mGpu->setTransferFunction(scene.transferFunction);
            if (newMeshes && scene.settings.effects.meshes) mGpu->setMeshes(mMeshes);
        }
        mEval = std::make_unique<GpuPointEvaluator>(*mGpu, frame);
    }
    mSettings = settings;
    // The same size keeps the sampler's buffers (a camera drag restarts it every frame).
    if (mSampler && mSampler->width() == scene.width && mSampler->height() == scene.height) mSampler->restart(mEval.get());
    else mSampler = std::make_unique<AdaptiveSampler>(scene.width, scene.height, mOptions, *mEval);
}

void ProgressiveRender::setOptions(const SamplerOptions& options)
{
    options.validate();
    mOptions = options;
    mSampler.reset();
}

IterationStats ProgressiveRender::step()
{
    BC_CHECK(mSampler);  // begin() first (or again, after setOptions() or a failed begin())
    return mSampler->step();
}

double ProgressiveRender::compileKernels()
{
    BC_CHECK(mSampler);  // begin() first
    const auto t0 = Clock::now();
    if (mBricked) mBricked->compileKernel(mFrame);
    else if (mGpu) mGpu->compileKernel(mFrame);
    else return 0;
    return secondsSince(t0);
}

bool ProgressiveRender::advance(Clock::time_point deadline)
{
    BC_CHECK(mSampler);
    return mSampler->advance(deadline);
}

}  // namespace brickcast::app
