// SPDX-License-Identifier: MIT
#include "render/gpu_raycaster.h"

#include "render/ray_order.h"

#include "core/error.h"
#include "gl/context.h"
#include "core/interrupt.h"
#include "core/stopwatch.h"

#include "shaders/raycast_layout.h"

static_assert(BC_MAX_TF_POINTS == brickcast::TransferFunction::kMaxPoints,
              "one limit for both sides");

#include <chrono>
#include <cmath>

namespace brickcast {

namespace {
glm::vec4 v4(const glm::dvec3& v, double w = 0)
{
    return glm::vec4(float(v.x), float(v.y), float(v.z), float(w));
}
}  // namespace

std::vector<glm::vec2> pixelCentres(int width, int height)
{
    std::vector<glm::vec2> pts;
    pts.reserve(std::size_t(width) * std::size_t(height));
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) pts.emplace_back(float(x) + 0.5f, float(y) + 0.5f);
    return pts;
}

GpuRaycaster::GpuRaycaster(const RenderVolume& volume, const TransferFunction& tf,
                           const RenderSettings& settings, KernelCache* kernels, double valueError)
    : mVolume(volume), mSettings(settings),
      mVariant(ShaderVariant::of(settings, VolumeAccess::Texture,
                                 texelCodecFor(settings, volume.volume().type() == ValueType::F32), valueError > 0)
                   .forTransferPoints(packTransferFunction(tf).size())),
      mValueError(valueError)
{
    mSettings.validate();
    auto t0 = Clock::now();
    mKernels = kernels ? kernels : &mOwnKernels;
    mProgram = &mKernels->program(mVariant);
    mTimings.compileSeconds = secondsSince(t0);

    t0 = Clock::now();
    const Volume& v = volume.volume();
    const Dims& d = v.dims();
    GLenum internal = GL_R32F, type = GL_FLOAT;
    switch (v.type()) {
        case ValueType::U8:
            internal = mSettings.widenBytes(gl::filtersWithFloatWeights()) ? GL_R16 : GL_R8;  // GL widens k to k * 257
            type = GL_UNSIGNED_BYTE;
            mValueScale = 255.0;
            break;
        case ValueType::U16:
            internal = GL_R16;
            type = GL_UNSIGNED_SHORT;
            mValueScale = 65535.0;
            break;
        case ValueType::F32:
            internal = GL_R32F;
            type = GL_FLOAT;
            mValueScale = 1.0;
            break;
    }
    mTexture =
        gl::Texture3D::create(internal, int(d.x), int(d.y), int(d.z), GL_RED, type, v.bytes());
    mParams = gl::Buffer::create(sizeof(gpu::RaycastParams));
    mTf = gl::Buffer::create(sizeof(gpu::TfPoint) * TransferFunction::kMaxPoints);
    mSlackBuf = gl::Buffer::create(sizeof(glm::vec4) * (BC_DATA_SLACK_BINS / 2));
    mTfCopy = tf;
    setEmptySkipping(true);
    glFinish();
    gl::checkErrors("volume upload");
    mTimings.uploadSeconds = secondsSince(t0);
}

std::vector<gpu::TfPoint> packTransferFunction(const TransferFunction& tf)
{
    std::vector<gpu::TfPoint> all;
    for (const TfPoint& p : tf.points())
        all.push_back({glm::vec4(float(p.emission[0]), float(p.emission[1]), float(p.emission[2]),
                                 float(p.absorption)),
                       glm::vec4(float(p.value), 0, 0, 0)});
    std::vector<gpu::TfPoint> pts;
    for (std::size_t i = 0; i < all.size(); ++i) {
        const bool sameBefore = i == 0 || all[i - 1].emissionAbsorption == all[i].emissionAbsorption;
        const bool sameAfter = i + 1 == all.size() || all[i + 1].emissionAbsorption == all[i].emissionAbsorption;
        // An interior point joins two segments: only where the joined one's width is finite in
        // float (positions spanning more than FLT_MAX would make its weight inf / inf).
        const bool joinsFinite = i == 0 || i + 1 == all.size() || pts.empty() ||
                                 std::isfinite(all[i + 1].position.x - pts.back().position.x);
        if (!(sameBefore && sameAfter && joinsFinite)) pts.push_back(all[i]);
    }
    if (pts.empty() && !all.empty()) pts.push_back(all.front());  // one value everywhere
    return pts;
}

void GpuRaycaster::setStepScale(double scale)
{
    BC_CHECK(scale > 0);
    mStepScale = scale;
}

gpu::RaycastParams makeRaycastParams(const CameraFrame& frame, const glm::dvec3& boxMin, const glm::dvec3& boxMax,
                                     const glm::dvec3& voxelWorld, double valueScale, const RenderSettings& s,
                                     int tfCount, double gradientReference, double stepScale)
{
    const IntegratorSettings& in = s.integrator;
    gpu::RaycastParams p{};
    p.camPosition = v4(frame.position);
    p.camForward = v4(frame.forward);
    p.camRight = v4(frame.right);
    p.camUp = v4(frame.up);
    p.camExtent = glm::vec4(float(frame.halfWidth), float(frame.halfHeight), float(frame.width), float(frame.height));
    p.boxMin = v4(boxMin);
    p.boxMax = v4(boxMax);
    p.voxelWorld = v4(voxelWorld, valueScale);
    p.background = glm::vec4(float(s.background[0]), float(s.background[1]), float(s.background[2]), 0);
    p.integrator = glm::vec4(float(in.step * stepScale), float(in.tolerance), float(in.hMin), float(in.hMax));
    p.termination = glm::vec4(float(in.termination), float(s.iso.value), float(gradientReference), 0);
    const ShadingSettings& sh = s.shading;
    p.shading = glm::vec4(float(sh.ambient), float(sh.diffuse), float(sh.specular), float(sh.shininess));
    p.isoColor = glm::vec4(float(s.iso.color[0]), float(s.iso.color[1]), float(s.iso.color[2]), 0);
    p.counts = glm::ivec4(frame.projection == Projection::Perspective ? 0 : 1, tfCount, in.maxSteps, s.iso.refineSteps);
    return p;
}

void GpuRaycaster::setTransferFunction(const TransferFunction& tf)
{
    mTfCopy = tf;
    std::vector<gpu::TfPoint> pts = packTransferFunction(tf);
    const ShaderVariant v = mVariant.forTransferPoints(pts.size());
    if (v != mVariant) {  // another count of compares: that kernel (compiled on first use) first
        mProgram = &mKernels->program(v);
        mVariant = v;
    }
    mTf.upload(0, pts.size() * sizeof(gpu::TfPoint), pts.data());
    mTfCount = int(pts.size());
    mGradientReference = mSettings.shading.resolvedGradientReference(tf);
    if (mVariant.dataError()) mSlack = dataSlack(tf, mValueError, BC_DATA_SLACK_BINS);
    mEmptyBlocks = 0;
    if (!mSkipEmpty) return;
    std::vector<std::uint32_t> reach = mBlocks.reach(tf, mSettings, &mEmptyBlocks, mVariant.dataError() ? mValueError : 0.0);
    mBlockReach.upload(0, reach.size() * sizeof(std::uint32_t), reach.data());
}

std::vector<glm::vec4> packDataSlack(const DataSlack& slack, const RenderSettings& s, gpu::RaycastParams& p, std::size_t rows)
{
    BC_CHECK(slack.bins.empty() || slack.binsPerRow == BC_DATA_SLACK_BINS);
    BC_CHECK_LE(slack.rows(), rows);
    BC_CHECK_LE(slack.deltas.size(), std::size_t(4 * 4));
    p.dataError = glm::vec4(float(slack.v0), float(slack.binsPerUnit), float(slack.binsPerRow), float(slack.emissionMax));
    // Rounded up: the kernel's gradient and iso bounds grow with them.
    for (std::size_t r = 0; r < slack.deltas.size(); ++r)
        if (slack.deltas[r] > 0) p.dataDeltas[r / 4][int(r % 4)] = std::nextafter(float(slack.deltas[r]), INFINITY);
    const glm::vec3 bg(p.background);
    const double beyond = slack.lightBeyond(glm::length(glm::dvec3(p.boxMax - p.boxMin)), std::max({bg.x, bg.y, bg.z}), &s);
    p.termination.w = std::isfinite(beyond) ? std::nextafter(float(beyond), INFINITY) : INFINITY;
    std::vector<glm::vec4> bins(rows * (BC_DATA_SLACK_BINS / 2), glm::vec4(0));
    for (std::size_t k = 0; k < slack.bins.size(); ++k) {
        glm::vec4& pair = bins[k / 2];
        pair[int(2 * (k % 2))] = float(slack.bins[k].x);
        pair[int(2 * (k % 2) + 1)] = float(slack.bins[k].y);
    }
    return bins;
}

void GpuRaycaster::setEmptySkipping(bool on, int blockSize)
{
    if (blockSize < 1 || blockSize > 1024 || (blockSize & (blockSize - 1)) != 0)
        throw ValueError("empty-space block size: " + std::to_string(blockSize) +
                         " is not a power of two in [1, 1024]");
    mSkipEmpty = on;
    if (on) {
        int log2Size = 0;
        while ((1 << log2Size) < blockSize) ++log2Size;
        if (mBlocks.min.empty() || mBlocks.log2Size != log2Size) {
            mBlocks = blockRanges(mVolume.volume(), log2Size);
            mBlockMin = gl::Buffer::create(mBlocks.min.size() * sizeof(float), mBlocks.min.data());
            mBlockReach = gl::Buffer::create(mBlocks.min.size() * sizeof(std::uint32_t));
        }
    }
    setTransferFunction(mTfCopy);
}

void GpuRaycaster::setMeshes(MeshSet meshes)
{
    mMeshLayer = std::make_unique<MeshLayer>(std::move(meshes));
}

void GpuRaycaster::reserveRays(std::size_t n)
{
    if (mPointBuf.size() >= n * sizeof(glm::vec2) && mResultBuf.size() >= n * sizeof(gpu::RayResult)) return;
    // Both made before either is kept, so a failed allocation keeps a matching pair.
    gl::Buffer pointsUp = gl::Buffer::create(n * sizeof(glm::vec2));
    gl::Buffer resultsBack = gl::Buffer::create(n * sizeof(gpu::RayResult), nullptr, GL_MAP_READ_BIT);
    mPointBuf = std::move(pointsUp);
    mResultBuf = std::move(resultsBack);
}

void GpuRaycaster::bindKernel(const CameraFrame& frame)
{
    gpu::RaycastParams p = makeRaycastParams(frame, mVolume.boxMin(), mVolume.boxMax(), mVolume.voxelSize(),
                                             mValueScale, mSettings, mTfCount, mGradientReference, mStepScale);
    if (mVariant.dataError()) {
        std::vector<glm::vec4> bins = packDataSlack(mSlack, mSettings, p, 1);
        mSlackBuf.upload(0, bins.size() * sizeof(glm::vec4), bins.data());
    }
    mParams.upload(0, sizeof p, &p);
    if (mSettings.effects.meshes) {
        if (!mMeshLayer) setMeshes(MeshSet{});
        mMeshLayer->render(mParams, frame);
    }
    mProgram->use();
    mParams.bindBase(GL_UNIFORM_BUFFER, 0);
    mPointBuf.bindBase(GL_SHADER_STORAGE_BUFFER, 1);
    mResultBuf.bindBase(GL_SHADER_STORAGE_BUFFER, 2);
    mTf.bindBase(GL_UNIFORM_BUFFER, 1);
    if (mVariant.dataError()) mSlackBuf.bindBase(GL_SHADER_STORAGE_BUFFER, 0);
    glBindTextureUnit(0, mTexture.name());
    if (mMeshLayer) mMeshLayer->bind();
    if (mSkipEmpty) {
        mBlockReach.bindBase(GL_SHADER_STORAGE_BUFFER, 3);
        mBlockMin.bindBase(GL_SHADER_STORAGE_BUFFER, 4);
        glUniform4i(3, mBlocks.blocks.x, mBlocks.blocks.y, mBlocks.blocks.z, mBlocks.log2Size);
    } else {
        glUniform4i(3, 0, 0, 0, -1);
    }
}

void GpuRaycaster::compileKernel(const CameraFrame& frame)
{
    reserveRays(1);  // every binding a buffer; the kernel returns before reading them
    bindKernel(frame);
    glUniform1ui(0, 0);
    glUniform1ui(1, 0);
    glDispatchCompute(1, 1, 1);
    glFinish();
    gl::checkErrors("compiling the ray-casting kernel");
}

std::vector<RayOutput> GpuRaycaster::castPoints(const CameraFrame& frame,
                                                const std::vector<glm::vec2>& points,
                                                const ProgressFn& progress, std::size_t chunk)
{
    std::vector<RayOutput> out(points.size());
    if (points.empty()) return out;
    // Point indices travel as GLuint uniforms.
    BC_CHECK_LE(points.size(), std::size_t(0xFFFFFFFFu));
    reserveRays(points.size());
    // Cast in tiles of neighbouring pixels (render/ray_order.h); results in the caller's order.
    const std::vector<std::uint32_t> order = coherentOrder(points);
    const std::vector<glm::vec2> ordered = gatherInOrder(points, order);
    mPointBuf.upload(0, ordered.size() * sizeof(glm::vec2), ordered.data());
    bindKernel(frame);
    for (std::size_t first = 0; first < points.size(); first += chunk) {
        checkInterrupt();
        std::size_t count = std::min(chunk, points.size() - first);
        glUniform1ui(0, GLuint(first));
        glUniform1ui(1, GLuint(count));
        glDispatchCompute(GLuint((count + 63) / 64), 1, 1);
        if (progress) {
            glFinish();
            progress(first + count);
        }
    }
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
    const auto* raw = static_cast<const gpu::RayResult*>(mResultBuf.mapForReading(points.size() * sizeof(gpu::RayResult)));
    for (std::size_t k = 0; k < out.size(); ++k) {
        const gpu::RayResult& r = raw[k];
        out[order[k]] = {glm::dvec4(r.color), r.samples, r.lookups, r.steps, r.flags, r.error.x, r.error.y};
    }
    mResultBuf.unmap();
    gl::checkErrors("ray casting");
    return out;
}

}  // namespace brickcast
