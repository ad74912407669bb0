// SPDX-License-Identifier: MIT
#include "render/bricked_raycaster.h"
#include "core/parallel.h"

#include "render/error_bounds.h"
#include "render/ray_order.h"

#include "core/error.h"
#include "core/interrupt.h"
#include "core/stopwatch.h"
#include "gl/context.h"
#include "render/empty_space.h"
#include "render/gpu_raycaster.h"
#include "render/render_volume.h"

#include "shaders/raycast_layout.h"


#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <unordered_set>

namespace brickcast {

namespace {

/// Bytes this process has read through read() so far (/proc/self/io rchar), or 0 where unknown.
std::uint64_t processReadBytes()
{
    std::ifstream in("/proc/self/io");
    std::string key;
    std::uint64_t v = 0;
    while (in >> key >> v)
        if (key == "rchar:") return v;
    return 0;
}

/// The records whose bits are set in a bitmask buffer of @p words 32-bit words, ascending.
std::vector<std::size_t> setBits(const gl::Buffer& buffer, std::size_t words)
{
    std::vector<std::uint32_t> bits(words);
    buffer.download(0, words * 4, bits.data());
    std::vector<std::size_t> out;
    for (std::size_t w = 0; w < words; ++w)
        for (std::uint32_t b = bits[w]; b; b &= b - 1) out.push_back(w * 32 + std::size_t(__builtin_ctz(b)));
    return out;
}

}  // namespace

Lod parseLod(const std::string& name)
{
    if (name == "full") return Lod::Full;
    if (name == "footprint") return Lod::Footprint;
    throw ValueError("lod: unknown level-of-detail rule '" + name + "' (expected full or footprint)");
}

OutOfCoreStats OutOfCoreStats::since(const OutOfCoreStats& e) const
{
    OutOfCoreStats d = *this;
    d.bricksRequested -= e.bricksRequested;
    d.bricksLoaded -= e.bricksLoaded;
    d.bricksEvicted -= e.bricksEvicted;
    d.passes -= e.passes;
    d.bytesRead -= e.bytesRead;
    d.bytesDecompressed -= e.bytesDecompressed;
    d.hostHits -= e.hostHits;
    d.hostMisses -= e.hostMisses;
    d.readSeconds -= e.readSeconds;
    d.decompressSeconds -= e.decompressSeconds;
    d.loadSeconds -= e.loadSeconds;
    d.uploadSeconds -= e.uploadSeconds;
    d.raycastSeconds -= e.raycastSeconds;
    d.bricksDecoded -= e.bricksDecoded;
    d.compressedHits -= e.compressedHits;
    d.compressedBytesUploaded -= e.compressedBytesUploaded;
    d.decodeSeconds -= e.decodeSeconds;
    d.decodeGpuSeconds -= e.decodeGpuSeconds;
    d.blocksDecoded -= e.blocksDecoded;
    return d;
}

std::pair<int, int> rayLevels(std::uint32_t flags)
{
    const std::uint32_t finest = (flags >> BC_FLAG_LEVEL_SHIFT) & 15u, coarsest = (flags >> (BC_FLAG_LEVEL_SHIFT + 4)) & 15u;
    if (finest == 0 && coarsest == 0) return {-1, -1};  // no sample (a ray at level 0 has finest = 15)
    return {int(15 - finest), int(coarsest)};
}

BrickedRaycaster::BrickedRaycaster(const BrickStore& store, const TransferFunction& tf, const RenderSettings& settings,
                                   Lod lod, std::size_t gpuBudgetBytes, std::size_t hostBudgetBytes,
                                   KernelCache* kernels, const GpuCodec& codec, GpuDecode decode, double decodedShare)
    : mStore(store), mSettings(settings), mLod(lod), mCodec(codec), mDirect(decode == GpuDecode::Direct)
{
    mSettings.validate();
    const StoreInfo& info = store.info();
    if (mSettings.effects.isoSurface) {
        // A crossing is bisected within one step and shaded one voxel around it; the kernel waits
        // for the bricks around that segment, at most 2 x 2 x 2 when a step spans <= B - 2 voxels.
        const glm::dvec3 v = voxelExtent(info.dims, info.spacing);
        const double voxel = std::min({v.x, v.y, v.z});
        const double longest = mSettings.integrator.kind == IntegratorKind::Fixed ? mSettings.integrator.step : mSettings.integrator.hMax;
        const double limit = double(info.brickSize - 2) * voxel;
        if (longest > limit)
            throw ValueError(std::string("iso-surface on a brick store: the integrator's ") +
                             (mSettings.integrator.kind == IntegratorKind::Fixed ? "step" : "h_max") + " " +
                             std::to_string(longest) + " spans more than B - 2 = " + std::to_string(info.brickSize - 2) +
                             " voxels; use at most " + std::to_string(limit));
    }
    if (info.levels.size() > BC_MAX_LEVELS)
        throw ValueError(store.path() + ": " + std::to_string(info.levels.size()) + " levels, at most " +
                         std::to_string(BC_MAX_LEVELS) + " are supported");
    mCache = std::make_unique<HostBrickCache>(store, hostBudgetBytes);
    std::size_t decodedBudget = gpuBudgetBytes;
    if (mDirect) {
        if (codec.raw())
            throw ValueError("gpu_decode direct: decodes a GPU codec's payloads in the ray caster (zfp:RATE, q8 or "
                             "q16); raw bricks are not coded");
        mPayloads = &store.payloads(codec);
        if (mPayloads->info.grid > 0)
            throw ValueError(store.path() + ": " + std::to_string(mPayloads->info.grid) + " bricks hold NaN or Inf, which " +
                             codec.name() + " cannot code: they keep their grid, which direct decoding cannot read; render "
                             "this store with --gpu-decode cached");
        if (zfpDirect()) {
            mPool = std::make_unique<BrickPool>(info, gpuBudgetBytes, codec.payloadBytes(info.edge()));
            mDecodeCount = gl::Buffer::create(4);
            mWorkBudget = directWorkBudget();
            mBlockCache = gl::Buffer::create(std::size_t(kDispatchRays) * kCachedBlocks * 64 * 4);
        } else {
            mPool = std::make_unique<BrickPool>(info, gpuBudgetBytes,
                                                BrickPool::QuantisedSlots{codec.kind == GpuCodec::Kind::Q8 ? 8 : 16});
        }
    } else if (!codec.raw()) {
        mPayloads = &store.payloads(codec);
        const std::size_t e = std::size_t(info.edge()), slotBytes = e * e * e * 4, payload = codec.payloadBytes(info.edge());
        const std::size_t least = BrickPool::kMinSlots * (slotBytes + payload);
        if (gpuBudgetBytes < least)
            throw OptionError("gpu_budget", std::to_string(gpuBudgetBytes >> 20) + " MiB is below what " + codec.name() +
                                                " needs: " + std::to_string(BrickPool::kMinSlots) +
                                                " decoded and compressed bricks (" +
                                                std::to_string((least + (1 << 20) - 1) >> 20) + " MiB)");
        decodedBudget = std::max(BrickPool::kMinSlots * slotBytes, std::size_t(double(gpuBudgetBytes) * decodedShare));
        mTier = std::make_unique<CompressedTier>(payload, gpuBudgetBytes - decodedBudget, BrickPool::kMinSlots);
        mDecoder = std::make_unique<BrickDecoder>(codec, info.edge());
        mStats.compressedSlots = mTier->slots();
    }
    if (!mPool) {
        using Texels = BrickPool::Texels;
        const Texels texels = !codec.raw() ? Texels::Float
                              : mSettings.widenBytes(gl::filtersWithFloatWeights()) ? Texels::Wide
                                                                                    : Texels::Stored;
        mPool = std::make_unique<BrickPool>(info, decodedBudget, texels);
    }
    mStats.gpuSlots = mPool->slots();
    // Constant bricks need no slot: every value is the index's minimum, which the kernel reads
    // (all-NaN or infinite bricks, whose minimum cannot say so, are loaded like the others).
    for (std::size_t r = 0; r < store.records().size(); ++r) {
        const BrickRecord& rec = store.records()[r];
        if (rec.constant() && !(rec.flags & BrickRecord::kNonFinite)) mPool->markConstant(r);
    }
    const TexelCodec texels = zfpDirect() ? TexelCodec::Zfp
                              : mDirect   ? TexelCodec::Quantised
                                          : texelCodecFor(mSettings, mPool->valueScale() == 1);  // float atlas: scale 1
    mValueError = valueErrorBound(store, codec);
    // Footprint level of detail reads coarser levels: where the store records how far they lie
    // from level 0, each brick's own bound joins the value error (a row of the slack table).
    double epsMax = 0;
    if (mSettings.estimates && mLod == Lod::Footprint)
        for (float e : store.lodErrors()) epsMax = std::max(epsMax, double(e));
    mLodBound = epsMax > 0;
    mDataBound = mSettings.estimates && (mValueError > 0 || mLodBound);
    mKernels = kernels ? kernels : &mOwnKernels;
    const std::size_t tfPoints = packTransferFunction(tf).size();
    mVariant = ShaderVariant::of(mSettings, VolumeAccess::Bricked, texels, mValueError > 0, mLodBound).forTransferPoints(tfPoints);
    mStandInVariant = ShaderVariant::of(mSettings, VolumeAccess::Bricked, texels, mValueError > 0, mLodBound, true)
                          .forTransferPoints(tfPoints);
    mProgram = &mKernels->program(*mVariant);
    mParams = gl::Buffer::create(sizeof(gpu::RaycastParams));
    if (mLodBound) mLadder = LodLadder{mValueError, epsMax, BC_DATA_LOD_ROWS};
    mSlackBuf = gl::Buffer::create(sizeof(glm::vec4) * (BC_DATA_SLACK_BINS / 2) * std::size_t(mLadder.rows));
    if (mLodBound) {
        std::vector<std::uint32_t> rows(store.records().size());
        for (std::size_t r = 0; r < rows.size(); ++r) rows[r] = mLadder.rowOf(store.lodErrors()[r]);
        mDataRows = gl::Buffer::create(rows.size() * sizeof(std::uint32_t), rows.data());
    }
    mBrickParams = gl::Buffer::create(sizeof(gpu::BrickParams));
    mTf = gl::Buffer::create(sizeof(gpu::TfPoint) * TransferFunction::kMaxPoints);
    mBrickCells = gl::Buffer::create(std::max<std::size_t>(8, store.records().size() * 8));
    mRequested.assign(store.records().size(), false);
    mEverLoaded.assign(store.records().size(), false);
    setTransferFunction(tf);
}

void BrickedRaycaster::setStepScale(double scale)
{
    BC_CHECK(scale > 0);
    mStepScale = scale;
}

void BrickedRaycaster::setEmptySkipping(bool on)
{
    mSkipEmpty = on;
    setTransferFunction(mTfCopy);
}

void BrickedRaycaster::setTransferFunction(const TransferFunction& tf)
{
    mTfCopy = tf;
    std::vector<gpu::TfPoint> pts = packTransferFunction(tf);
    const ShaderVariant v = mVariant->forTransferPoints(pts.size());
    if (v != *mVariant) {  // another count of compares: that kernel (compiled on first use) first
        mProgram = &mKernels->program(v);
        mVariant = v;
        mStandInVariant = mStandInVariant->forTransferPoints(pts.size());  // (compiled when a pass needs it)
        mStandInsCompiled = false;
    }
    mTf.upload(0, pts.size() * sizeof(gpu::TfPoint), pts.data());
    mTfCount = int(pts.size());
    mGradientReference = mSettings.shading.resolvedGradientReference(tf);
    if (mDataBound)
        mSlack = mLodBound ? dataSlackRows(tf, mLadder.deltas(), BC_DATA_SLACK_BINS)
                           : dataSlack(tf, mValueError, BC_DATA_SLACK_BINS);
    // A brick is empty when the transfer function is zero over every value it can produce: its
    // range, widened to the volume's for bricks with non-finite voxels (replaced on upload).
    const StoreInfo& info = mStore.info();
    mEmpty.assign(mStore.records().size(), false);
    mStats.bricksEmpty = 0;
    for (std::size_t r = 0; r < mEmpty.size(); ++r) {
        const BrickRecord& rec = mStore.records()[r];
        double lo = rec.min, hi = rec.max;
        if (rec.flags & BrickRecord::kNonFinite) lo = std::min(lo, info.valueMin), hi = std::max(hi, info.valueMax);
        // Under the data error bound, lossy values may be off by up to the value error: a brick
        // is skipped only if what they stand for is empty too.
        const double widen = !mDataBound ? 0.0 : mValueError + (mLodBound ? double(mStore.lodErrors()[r]) : 0.0);
        mEmpty[r] = mSkipEmpty && transparentOver(tf, mSettings, lo - widen, hi + widen);
        mStats.bricksEmpty += mEmpty[r] ? 1 : 0;
    }
    mPool->setEmpty(mEmpty);
    // Per record its minimum and its leap word over its level's grid (the kernel leaps over
    // every empty brick within reach at once).
    std::vector<std::uint32_t> cells(2 * mEmpty.size());
    for (const LevelInfo& level : info.levels) {
        const glm::ivec3 nb(int(level.bricks[0]), int(level.bricks[1]), int(level.bricks[2]));
        const auto first = std::ptrdiff_t(level.firstRecord);
        const std::vector<bool> empty(mEmpty.begin() + first, mEmpty.begin() + first + std::ptrdiff_t(level.brickCount()));
        const std::vector<std::uint32_t> words = leapWords(empty, nb);
        for (std::size_t k = 0; k < words.size(); ++k) {
            const float m = float(mStore.records()[level.firstRecord + k].min);
            std::memcpy(&cells[2 * (level.firstRecord + k)], &m, 4);
            cells[2 * (level.firstRecord + k) + 1] = words[k];
        }
    }
    mBrickCells.upload(0, cells.size() * 4, cells.data());
}

/// The buffers of one castPoints call.
struct BrickedRaycaster::Pass {
    std::size_t n = 0;
    gl::Buffer points, results, states, suspended, needs, list, touched, requested, used;
    std::size_t touchWords = 0;
    std::size_t capacity = 0;  ///< rays the buffers hold
    bool suspends = false;     ///< whether they hold ray states and needs
    bool preview = false;      ///< rays never wait: missing bricks are read at a coarser level

    /// Lends @p owner's pass (a new one if it has none) to one call and gives it back however the
    /// call ends, so the next call reuses its buffers (first touches of fresh buffers cost more
    /// than the work on some machines).
    struct Lease {
        std::unique_ptr<Pass>& owner;
        std::unique_ptr<Pass> pass;
        explicit Lease(std::unique_ptr<Pass>& o) : owner(o), pass(o ? std::move(o) : std::make_unique<Pass>()) {}
        ~Lease() { owner = std::move(pass); }
        Lease(const Lease&) = delete;
        Lease& operator=(const Lease&) = delete;
    };
};

BrickedRaycaster::~BrickedRaycaster() = default;

void BrickedRaycaster::setMeshes(MeshSet meshes)
{
    mMeshLayer = std::make_unique<MeshLayer>(std::move(meshes));
}

void BrickedRaycaster::beginPass(Pass& pass, const CameraFrame& frame, const std::vector<glm::vec2>& points, bool preview)
{
    BC_CHECK_LE(points.size(), std::size_t(0x7FFFFFFFu));
    mStore.checkUnchanged();
    mRequested.assign(mStore.records().size(), false);  // requests are counted per call
    const StoreInfo& info = mStore.info();
    const glm::dvec3 extent = volumeExtent(info.dims, info.spacing);
    const glm::dvec3 voxel = voxelExtent(info.dims, info.spacing);
    gpu::RaycastParams p = makeRaycastParams(frame, -0.5 * extent, 0.5 * extent, voxel, mPool->valueScale(), mSettings,
                                             mTfCount, mGradientReference, mStepScale);
    if (mDataBound) {
        std::vector<glm::vec4> bins = packDataSlack(mSlack, mSettings, p, std::size_t(mLadder.rows));
        mSlackBuf.upload(0, bins.size() * sizeof(glm::vec4), bins.data());
    }
    mParams.upload(0, sizeof p, &p);
    if (mSettings.effects.meshes) {
        if (!mMeshLayer) setMeshes(MeshSet{});
        mMeshLayer->render(mParams, frame);
    }

    gpu::BrickParams bp{};
    bp.geometry = glm::ivec4(info.brickSize, info.apron, info.edge(), int(info.levels.size()));
    bp.atlas = glm::ivec4(mPool->slotsPerAxis()[0], mPool->slotsPerAxis()[1], mPool->slotsPerAxis()[2],
                          mLod == Lod::Full ? 0 : 1);
    // Footprint of a pixel in level-0 voxels: per unit distance (perspective) or constant (orthographic).
    const double minVoxel = std::min({voxel.x, voxel.y, voxel.z});
    const double pixel = 2 * frame.halfHeight / frame.height / minVoxel;
    bp.lod = glm::vec4(float(pixel), float(pixel), preview ? 1.0f : 0.0f, 0);
    for (std::size_t l = 0; l < info.levels.size(); ++l) {
        const LevelInfo& li = info.levels[l];
        const double s = double(1u << l);
        bp.levelScale[l] = glm::vec4(float(info.dims.x / s), float(info.dims.y / s), float(info.dims.z / s), 0);
        bp.levelDims[l] = glm::ivec4(int(li.dims.x), int(li.dims.y), int(li.dims.z), int(li.firstRecord));
        bp.levelBricks[l] = glm::ivec4(int(li.bricks[0]), int(li.bricks[1]), int(li.bricks[2]), 0);
    }
    bp.levelBricks[0].w = int(std::lround(std::log2(double(info.brickSize))));
    if (zfpDirect())
        bp.codec = glm::ivec4(int(mCodec.payloadBytes(info.edge()) / 4), 64 * mCodec.rate, (info.edge() + 3) / 4, 4);
    mBrickParams.upload(0, sizeof bp, &bp);

    const std::size_t n = points.size();
    pass.n = n;
    pass.preview = preview;
    // A preview pass never waits for bricks, so it needs no ray states, unless its rays decode
    // (they suspend when their share of loop iterations is spent: directWorkBudget()).
    const bool suspends = !preview || zfpDirect();
    pass.touchWords = (mStore.records().size() + 31) / 32;
    std::vector<std::uint32_t> zeros(pass.touchWords, 0);
    if (pass.capacity < n || (suspends && !pass.suspends)) {
        pass.capacity = 0;  // until every buffer below is made (an allocation may throw)
        pass.points = gl::Buffer::create(n * sizeof(glm::vec2));
        pass.results = gl::Buffer::create(n * sizeof(gpu::RayResult), nullptr, GL_MAP_READ_BIT);
        pass.states = gl::Buffer::create(suspends ? n * sizeof(gpu::RayState) : 16);
        pass.suspended = gl::Buffer::create((suspends ? n + 1 : 1) * 4);
        pass.needs = gl::Buffer::create(suspends ? n * BC_MAX_NEEDS * 4 : 16);
        pass.list = gl::Buffer::create(suspends ? n * 4 : 16);
        pass.touched = gl::Buffer::create(std::max<std::size_t>(4, pass.touchWords * 4));
        pass.requested = gl::Buffer::create(std::max<std::size_t>(4, pass.touchWords * 4));
        pass.used = gl::Buffer::create(std::max<std::size_t>(4, pass.touchWords * 4));
        pass.capacity = n;
        pass.suspends = suspends;
    }
    pass.points.upload(0, n * sizeof(glm::vec2), points.data());
    pass.touched.upload(0, pass.touchWords * 4, zeros.data());
    pass.requested.upload(0, pass.touchWords * 4, zeros.data());
    pass.used.upload(0, pass.touchWords * 4, zeros.data());
    if (zfpDirect()) {
        const std::uint32_t zero = 0;
        mDecodeCount.upload(0, 4, &zero);
    }
}

bool BrickedRaycaster::readsStandIns(const Pass& pass) const { return pass.preview || mPool->anyFailed(); }

const gl::Program& BrickedRaycaster::programFor(const Pass& pass)
{
    return readsStandIns(pass) ? mKernels->program(*mStandInVariant) : *mProgram;
}

void BrickedRaycaster::bindPass(const Pass& pass)
{
    programFor(pass).use();
    mParams.bindBase(GL_UNIFORM_BUFFER, 0);
    mTf.bindBase(GL_UNIFORM_BUFFER, 1);
    mBrickParams.bindBase(GL_UNIFORM_BUFFER, 2);
    if (mDataBound) mSlackBuf.bindBase(GL_SHADER_STORAGE_BUFFER, 0);
    if (mLodBound) mDataRows.bindBase(GL_SHADER_STORAGE_BUFFER, 3);
    pass.points.bindBase(GL_SHADER_STORAGE_BUFFER, 1);
    pass.results.bindBase(GL_SHADER_STORAGE_BUFFER, 2);
    pass.states.bindBase(GL_SHADER_STORAGE_BUFFER, 5);
    pass.suspended.bindBase(GL_SHADER_STORAGE_BUFFER, 6);
    pass.needs.bindBase(GL_SHADER_STORAGE_BUFFER, 7);
    pass.list.bindBase(GL_SHADER_STORAGE_BUFFER, 8);
    pass.touched.bindBase(GL_SHADER_STORAGE_BUFFER, 9);
    mBrickCells.bindBase(GL_SHADER_STORAGE_BUFFER, 10);
    pass.requested.bindBase(GL_SHADER_STORAGE_BUFFER, 11);
    pass.used.bindBase(GL_SHADER_STORAGE_BUFFER, 12);
    glBindTextureUnit(2, mPool->atlas());
    if (mMeshLayer) mMeshLayer->bind();
    if (zfpDirect()) {
        mPool->payloads().bindBase(GL_SHADER_STORAGE_BUFFER, 13);
        mDecodeCount.bindBase(GL_SHADER_STORAGE_BUFFER, 14);
        mBlockCache.bindBase(GL_SHADER_STORAGE_BUFFER, 15);
    } else if (mDirect) {
        mPool->slotScales().bindBase(GL_SHADER_STORAGE_BUFFER, 13);
    }
}

std::uint32_t BrickedRaycaster::directWorkBudget()
{
    // gallivm (llvmpipe) stops every loop of an invocation after LP_MAX_TGSI_LOOP_ITERATIONS
    // (65535) iterations of all its loops together, counted once per SIMD vector: the lanes of a
    // vector (LP_NATIVE_VECTOR_WIDTH bits of 32-bit lanes, 256 unless set) may each spend their
    // share. The rest (4096) is left to what the kernel does not count. Other drivers: no limit.
    const char* renderer = reinterpret_cast<const char*>(glGetString(GL_RENDERER));
    if (!renderer || !std::strstr(renderer, "llvmpipe")) return 0xFFFFFFFFu;
    unsigned bits = 256;
    if (const char* w = std::getenv("LP_NATIVE_VECTOR_WIDTH")) bits = std::max(32u, unsigned(std::strtoul(w, nullptr, 10)));
    return (65535u - 4096u) / (bits / 32u);
}

void BrickedRaycaster::bindRun(Pass& pass, bool resume)
{
    bindPass(pass);
    mPool->pageTable().bindBase(GL_SHADER_STORAGE_BUFFER, 4);
    const std::uint32_t zero = 0;
    pass.suspended.upload(0, 4, &zero);
    glUniform1ui(2, resume ? 1u : 0u);
    if (zfpDirect()) glUniform1ui(3, mWorkBudget);
    if (readsStandIns(pass) && !mStandInsCompiled) {
        // Drivers compile a program at its first dispatch (llvmpipe does): the stand-in kernel's
        // first pass compiles it here, with no rays, outside the pass's timed dispatches, as
        // compileKernel() does for the other.
        glUniform1ui(0, 0);
        glUniform1ui(1, 0);
        glDispatchCompute(1, 1, 1);
        glFinish();
        gl::checkErrors("compiling the out-of-core ray-casting kernel with stand-ins");
        mStandInsCompiled = true;
    }
}

void BrickedRaycaster::compileKernel(const CameraFrame& frame)
{
    Pass::Lease lease(mSparePass);
    Pass& pass = *lease.pass;
    beginPass(pass, frame, {glm::vec2(0)}, false);
    bindRun(pass, false);
    glUniform1ui(0, 0);
    glUniform1ui(1, 0);  // no rays: every invocation returns at once
    glDispatchCompute(1, 1, 1);
    glFinish();
    gl::checkErrors("compiling the out-of-core ray-casting kernel");
    // Cached decoding: the pass that fills decoded slots from the compressed tier.
    if (mDecoder) mDecoder->compile(mTier->buffer().name(), mPool->atlas());
}

std::uint32_t BrickedRaycaster::runPass(Pass& pass, std::uint32_t active, bool resume)
{
    checkInterrupt();
    ++mPass;
    ++mStats.passes;
    bindRun(pass, resume);
    auto t0 = Clock::now();
    // Chunks of rays, each finished before the next, so Ctrl-C is answered within one chunk.
    const std::uint32_t chunk = kDispatchRays;
    for (std::uint32_t first = 0; first < active; first += chunk) {
        checkInterrupt();
        std::uint32_t count = std::min(chunk, active - first);
        glUniform1ui(0, first);
        glUniform1ui(1, count);
        glDispatchCompute((count + 63) / 64, 1, 1);
        if (first + chunk < active) glFinish();
    }
    glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT | GL_SHADER_STORAGE_BARRIER_BIT);
    std::uint32_t count = 0;
    pass.suspended.download(0, 4, &count);
    mStats.raycastSeconds += secondsSince(t0);
    gl::checkErrors("out-of-core ray casting");
    return count;
}

std::vector<RayOutput> BrickedRaycaster::finishPass(Pass& pass)
{
    const std::size_t n = pass.n;
    mStats.bricksSkipped = setBits(pass.touched, pass.touchWords).size();
    if (zfpDirect()) {
        std::uint32_t blocks = 0;
        mDecodeCount.download(0, 4, &blocks);
        mStats.blocksDecoded += blocks;
    }
    const std::vector<std::size_t> used = setBits(pass.used, pass.touchWords);
    mStats.bricksUsed = used.size();
    mStats.constantBricks =
        std::size_t(std::count_if(used.begin(), used.end(), [&](std::size_t r) { return mPool->constant(r); }));
    HostCacheStats hs = mCache->stats();
    mStats.hostHits = hs.hits;
    mStats.hostMisses = hs.misses;
    mStats.hostPeakBytes = hs.peakBytes;
    mStats.bytesDecompressed = hs.bytesDecompressed;
    mStats.readSeconds = hs.readSeconds;
    mStats.decompressSeconds = hs.decompressSeconds;
    std::vector<RayOutput> out(n);
    const auto* raw = static_cast<const gpu::RayResult*>(pass.results.mapForReading(n * sizeof(gpu::RayResult)));
    for (std::size_t i = 0; i < n; ++i)
        out[i] = {glm::dvec4(raw[i].color), raw[i].samples, raw[i].lookups, raw[i].steps,
                  raw[i].flags,  double(raw[i].error.x), double(raw[i].error.y)};
    pass.results.unmap();
    return out;
}

int BrickedRaycaster::slotFor(std::size_t record, const std::unordered_set<std::size_t>& keep)
{
    bool evicted = false;
    const int slot = mPool->assign(record, keep, mPass, evicted);
    mStats.bricksEvicted += evicted ? 1 : 0;
    return slot;
}

void BrickedRaycaster::load(const std::vector<std::size_t>& toLoad, const std::unordered_set<std::size_t>& keep)
{
    if (mDirect) {
        loadCoded(toLoad, keep);  // the constructor refused stores with bricks that keep their grid
        return;
    }
    if (!mTier) {
        loadGrids(toLoad, keep);
        return;
    }
    std::vector<std::size_t> coded, grids;
    for (std::size_t r : toLoad) (mPayloads->records[r].kind == PayloadKind::Coded ? coded : grids).push_back(r);
    loadCoded(coded, keep);
    loadGrids(grids, keep);
}

void BrickedRaycaster::readFailed(std::size_t record, const std::string& message)
{
    mStore.checkUnchanged();  // a store rewritten under the renderer is named as such
    if (!mTolerateMissing) throw FormatError(message);
    mPool->markFailed(record);
    mFailed.push_back({record, message});
}

void BrickedRaycaster::loadCoded(const std::vector<std::size_t>& toLoad, const std::unordered_set<std::size_t>& keep)
{
    // In groups that the compressed tier holds at once: loader threads read the payloads the tier
    // lacks (checked against their hashes), this thread uploads them as they are and decodes the
    // group on the GPU into its slots.
    const std::size_t group = mTier ? std::min<std::size_t>(64, std::size_t(mTier->slots())) : 64;
    std::vector<std::vector<std::uint8_t>> bytes(group);
    std::vector<std::string> errors;
    std::vector<int> held;
    std::vector<BrickDecoder::Job> jobs;
    for (std::size_t first = 0; first < toLoad.size(); first += group) {
        const std::size_t count = std::min(group, toLoad.size() - first);
        ++mDecodeBatch;
        held.assign(count, -1);
        if (mTier)
            for (std::size_t i = 0; i < count; ++i) held[i] = mTier->find(toLoad[first + i], mDecodeBatch);
        auto t0 = Clock::now();
        const std::uint64_t read0 = processReadBytes();
        errors.assign(count, std::string());
        parallelFor(0, count, [&](std::size_t i) {
            if (held[i] >= 0 || interruptRequested().load()) return;
            try {
                mStore.readPayload(mCodec, toLoad[first + i], bytes[i]);
            } catch (const std::exception& ex) {
                errors[i] = ex.what();
            }
        });
        mStats.bytesRead += processReadBytes() - read0;
        mStats.loadSeconds += secondsSince(t0);
        checkInterrupt();
        t0 = Clock::now();
        jobs.clear();
        for (std::size_t i = 0; i < count; ++i) {
            const std::size_t r = toLoad[first + i];
            if (!errors[i].empty()) {
                readFailed(r, errors[i]);
                continue;
            }
            if (mDirect) {
                // The pool's slots are payloads (zfp) or their codes as integer texels (q8/q16):
                // the upload is the load.
                const PayloadRecord& p = mPayloads->records[r];
                if (zfpDirect()) mPool->upload(slotFor(r, keep), bytes[i]);
                else mPool->upload(slotFor(r, keep), bytes[i], p.qMin, p.qStep);
                mStats.compressedBytesUploaded += bytes[i].size();
                ++mStats.bricksLoaded;
                if (!mEverLoaded[r]) mEverLoaded[r] = true, mLoadedRecords.push_back(r);
                continue;
            }
            if (held[i] >= 0) {
                ++mStats.compressedHits;
            } else {
                held[i] = mTier->store(r, bytes[i], mDecodeBatch);
                mStats.compressedBytesUploaded += bytes[i].size();
            }
            const PayloadRecord& p = mPayloads->records[r];
            jobs.push_back({mTier->wordOffset(held[i]), mPool->slotOrigin(slotFor(r, keep)), p.qMin, p.qStep});
            ++mStats.bricksLoaded;
            ++mStats.bricksDecoded;
            if (!mEverLoaded[r]) mEverLoaded[r] = true, mLoadedRecords.push_back(r);
        }
        mStats.uploadSeconds += secondsSince(t0);
        if (mDirect) continue;
        const BrickDecoder::Seconds took = mDecoder->decode(mTier->buffer().name(), mPool->atlas(), jobs);
        mStats.decodeSeconds += took.wall;
        mStats.decodeGpuSeconds += took.gpu;
    }
}

void BrickedRaycaster::loadGrids(const std::vector<std::size_t>& toLoad, const std::unordered_set<std::size_t>& keep)
{
    const StoreInfo& info = mStore.info();
    // In groups (constant bricks never come here: they are resident without a slot): loader
    // threads read one group through the host cache while this thread waits, then it uploads the
    // group and lets it go, so at most one group of bricks lives outside the host cache's budget.
    constexpr std::size_t kGroup = 64;
    std::vector<std::shared_ptr<const BrickData>> data;
    std::vector<std::string> errors;
    std::vector<float> clean;
    for (std::size_t first = 0; first < toLoad.size(); first += kGroup) {
        const std::size_t count = std::min(kGroup, toLoad.size() - first);
        auto t0 = Clock::now();
        std::uint64_t read0 = processReadBytes();
        data.assign(count, nullptr);
        errors.assign(count, std::string());
        // Loader threads never let an exception escape: each brick's error is kept, so every
        // thread finishes its bricks and the decision (stop or mark) is taken here, in order.
        parallelFor(0, count, [&](std::size_t i) {
            if (interruptRequested().load()) return;
            try {
                data[i] = mCache->get(toLoad[first + i]);
            } catch (const std::exception& ex) {
                errors[i] = ex.what();
            }
        });
        mStats.bytesRead += processReadBytes() - read0;
        mStats.loadSeconds += secondsSince(t0);
        checkInterrupt();
        for (std::size_t i = 0; i < count; ++i)
            if (!errors[i].empty()) readFailed(toLoad[first + i], errors[i]);
        t0 = Clock::now();
        for (std::size_t i = 0; i < count; ++i) {
            if (!data[i]) continue;
            const std::size_t r = toLoad[first + i];
            const int slot = slotFor(r, keep);
            if (mStore.records()[r].flags & BrickRecord::kNonFinite) {
                clean = data[i]->values;
                for (float& v : clean) v = sanitizeValue(v, info.valueMin, info.valueMax);
                mPool->upload(slot, clean);
            } else {
                mPool->upload(slot, data[i]->values);
            }
            ++mStats.bricksLoaded;
            if (!mEverLoaded[r]) mEverLoaded[r] = true, mLoadedRecords.push_back(r);
            data[i].reset();
        }
        mStats.uploadSeconds += secondsSince(t0);
    }
}

std::vector<RayOutput> BrickedRaycaster::castPoints(const CameraFrame& frame, const std::vector<glm::vec2>& points,
                                                    const std::function<void(std::size_t)>& progress)
{
    if (points.empty()) return {};
    Pass::Lease lease(mSparePass);
    Pass& pass = *lease.pass;
    // Cast in tiles of neighbouring pixels (render/ray_order.h); results in the caller's order.
    const std::vector<std::uint32_t> order = coherentOrder(points);
    beginPass(pass, frame, gatherInOrder(points, order), false);
    const std::size_t n = points.size();

    // Suspended rays wait here with the bricks they need until all of those are resident.
    struct Waiting {
        std::uint32_t ray;
        std::array<std::uint32_t, BC_MAX_NEEDS> needs;
        int count;     ///< bricks listed
        int required;  ///< the first ones: what the ray's next step reads; the rest lie ahead
        int missing = 0;
    };
    std::vector<Waiting> waiting;
    std::vector<std::uint32_t> dispatch;  // rays to run this pass (empty: all rays, fresh)
    std::vector<std::uint32_t> suspended, needs;
    std::size_t finished = 0;
    bool resume = false;
    for (;;) {
        const std::uint32_t active = resume ? std::uint32_t(dispatch.size()) : std::uint32_t(n);
        if (resume) pass.list.upload(0, dispatch.size() * 4, dispatch.data());
        const std::uint32_t count = runPass(pass, active, resume);
        finished += active - count;
        if (progress) progress(finished);
        suspended.resize(count);
        needs.resize(std::size_t(count) * BC_MAX_NEEDS);
        if (count) {
            pass.suspended.download(4, count * 4, suspended.data());
            pass.needs.download(0, needs.size() * 4, needs.data());
        }
        for (std::uint32_t k = 0; k < count; ++k) {
            const std::uint32_t* e = &needs[std::size_t(k) * BC_MAX_NEEDS];
            Waiting w{suspended[k], {}, 0, int(e[0]), 0};
            for (int j = 1; j < BC_MAX_NEEDS; ++j) {
                std::uint32_t r = e[j];
                if (r == 0xFFFFFFFFu) break;
                w.needs[std::size_t(w.count++)] = r;
            }
            for (int j = 0; j < w.required; ++j)
                if (!mRequested[w.needs[std::size_t(j)]]) mRequested[w.needs[std::size_t(j)]] = true, ++mStats.bricksRequested;
            waiting.push_back(w);
        }
        if (waiting.empty()) break;

        // Serve rays that need the same bricks together: order by their first need, then by the
        // caller's order of their points (rows of pixels, not the tiles they are cast in: at a
        // 4 MiB pool the shaded 128^2 CT-like store took 537 loads in 42 passes by tiles, 431 in
        // 35 by rows), so the plan does not depend on the order the GPU suspended them in; and
        // take rays while the union of their needs fits the pool. The first ray always fits
        // (BC_MAX_NEEDS <= kMinSlots), so every pass lets at least one ray take a step.
        // Rays that miss the fewest bricks go first (those missing none run for free). A brick
        // marked failed (tolerate-missing) is no longer needed: the kernel reads its minimum.
        for (Waiting& w : waiting) {
            w.missing = 0;
            for (int j = 0; j < w.required; ++j) {
                std::size_t r = w.needs[std::size_t(j)];
                w.missing += mPool->resident(r) || mPool->failed(r) ? 0 : 1;
            }
        }
        std::sort(waiting.begin(), waiting.end(), [&order](const Waiting& a, const Waiting& b) {
            if (a.missing != b.missing) return a.missing < b.missing;
            return a.needs[0] != b.needs[0] ? a.needs[0] < b.needs[0] : order[a.ray] < order[b.ray];
        });
        std::unordered_set<std::size_t> keep;
        std::vector<std::size_t> toLoad;
        std::size_t served = 0;
        auto want = [&](std::size_t r) {
            if (!mPool->needsSlot(r)) return;
            if (keep.insert(r).second && !mPool->resident(r)) toLoad.push_back(r);
        };
        for (const Waiting& w : waiting) {
            std::size_t extra = 0;
            for (int j = 0; j < w.required; ++j) {
                const std::size_t r = w.needs[std::size_t(j)];
                extra += mPool->needsSlot(r) && !keep.count(r) ? 1 : 0;
            }
            if (keep.size() + extra > std::size_t(mPool->slots())) break;
            for (int j = 0; j < w.required; ++j) want(w.needs[std::size_t(j)]);
            ++served;
        }
        // Then the bricks the served rays will cross next, while the pool has room.
        for (std::size_t i = 0; i < served; ++i) {
            const Waiting& w = waiting[i];
            for (int j = w.required; j < w.count && keep.size() < std::size_t(mPool->slots()); ++j)
                want(w.needs[std::size_t(j)]);
        }
        for (std::size_t r : keep) mPool->touch(r, mPass);
        load(toLoad, keep);

        // Resume the rays whose bricks are all resident (or failed) now; the others keep waiting.
        dispatch.clear();
        std::vector<Waiting> still;
        for (const Waiting& w : waiting) {
            bool ready = true;
            for (int j = 0; j < w.required && ready; ++j) {
                std::size_t r = w.needs[std::size_t(j)];
                ready = mPool->resident(r) || mPool->failed(r);
            }
            if (ready) dispatch.push_back(w.ray);
            else still.push_back(w);
        }
        BC_CHECK(!dispatch.empty());
        waiting.swap(still);
        resume = true;
    }
    return scatterFromOrder(finishPass(pass), order);
}

std::vector<std::size_t> BrickedRaycaster::coarsestSlotRecords() const
{
    const LevelInfo& top = mStore.info().levels.back();
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < top.brickCount(); ++i)
        if (mPool->needsSlot(top.firstRecord + i)) out.push_back(top.firstRecord + i);
    return out;
}

void BrickedRaycaster::makeCoarsestResident()
{
    std::unordered_set<std::size_t> keep;
    std::vector<std::size_t> toLoad;
    for (std::size_t r : coarsestSlotRecords()) {
        keep.insert(r);
        if (!mPool->resident(r)) toLoad.push_back(r);
    }
    for (std::size_t r : keep) mPool->touch(r, mPass);
    load(toLoad, keep);
}

std::vector<RayOutput> BrickedRaycaster::castPointsPreview(const CameraFrame& frame, const std::vector<glm::vec2>& points,
                                                           std::vector<std::size_t>& requested, bool observe)
{
    requested.clear();
    if (points.empty()) return {};
    makeCoarsestResident();
    Pass::Lease lease(mSparePass);
    Pass& pass = *lease.pass;
    const std::vector<std::uint32_t> order = coherentOrder(points);
    beginPass(pass, frame, gatherInOrder(points, order), true);
    std::uint32_t count = runPass(pass, std::uint32_t(points.size()), false);
    std::vector<std::uint32_t> again;
    while (count) {  // decoding rays that spent their pass's loop iterations go on
        again.resize(count);
        pass.suspended.download(4, count * 4, again.data());
        pass.list.upload(0, count * 4, again.data());
        count = runPass(pass, count, true);
    }
    requested = setBits(pass.requested, pass.touchWords);
    if (observe) {
        const OutOfCoreStats kept = mStats;
        std::vector<RayOutput> out = scatterFromOrder(finishPass(pass), order);
        mStats.bricksUsed = kept.bricksUsed;  // the gauges describe the last loading pass
        mStats.constantBricks = kept.constantBricks;
        mStats.bricksSkipped = kept.bricksSkipped;
        return out;
    }
    for (std::size_t r : requested)
        if (!mRequested[r]) mRequested[r] = true, ++mStats.bricksRequested;
    // The bricks these rays read are the most recently used: loading what they missed evicts others first.
    for (std::size_t r : setBits(pass.used, pass.touchWords))
        if (mPool->resident(r)) mPool->touch(r, mPass);
    return scatterFromOrder(finishPass(pass), order);
}

std::size_t BrickedRaycaster::loadBricks(const std::vector<std::size_t>& records)
{
    ++mPass;
    const std::vector<std::size_t> coarsest = coarsestSlotRecords();
    std::unordered_set<std::size_t> keep(coarsest.begin(), coarsest.end());
    std::vector<std::size_t> toLoad;
    for (std::size_t r : records) {
        if (keep.size() >= std::size_t(mPool->slots())) break;
        if (!mPool->needsSlot(r) || !keep.insert(r).second || mPool->resident(r)) continue;
        toLoad.push_back(r);
    }
    for (std::size_t r : keep) mPool->touch(r, mPass);
    const std::uint64_t before = mStats.bricksLoaded;
    load(toLoad, keep);
    return std::size_t(mStats.bricksLoaded - before);
}

}  // namespace brickcast
