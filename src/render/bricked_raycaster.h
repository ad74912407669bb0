// SPDX-License-Identifier: MIT
// Out-of-core ray casting of a brick store (docs/out-of-core.md). The kernel is raycast_points.comp
// with BC_VOLUME_BRICKED: rays read bricks from a GPU pool through a page table; a ray whose next
// step needs a brick that is not resident suspends with its state and lists the bricks it needs.
// Between passes the host picks suspended rays in index order while the union of their needs fits
// the pool, loads the missing bricks through the host cache on loader threads, evicts the least
// recently used slots no picked ray needs, and resumes the suspended rays. Every pass lets at least
// the first suspended ray take a step, so the render always completes.
#pragma once

#include "store/brick_store.h"
#include "pool/brick_pool.h"
#include "pool/compressed_tier.h"
#include "cache/host_brick_cache.h"
#include "gl/objects.h"
#include "gl/shader.h"
#include "render/brick_decoder.h"
#include "render/camera.h"
#include "render/cpu_raycaster.h"
#include "render/error_bounds.h"
#include "render/kernel_cache.h"
#include "render/mesh_layer.h"
#include "render/render_settings.h"
#include "render/transfer_function.h"

#include <algorithm>
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

namespace brickcast {

enum class Lod { Full, Footprint };
/// "full" or "footprint". @throw ValueError listing the choices.
Lod parseLod(const std::string& name);

struct OutOfCoreStats {
    std::uint64_t bricksRequested = 0;  ///< distinct bricks rays asked for
    std::uint64_t bricksLoaded = 0;     ///< uploads into the GPU pool
    std::uint64_t bricksEvicted = 0;    ///< GPU slots reused
    std::uint64_t bricksEmpty = 0;      ///< bricks the transfer function makes transparent
    std::uint64_t bricksSkipped = 0;    ///< of those, bricks rays sampled without loading them (a leap over
                                        ///< empty bricks samples once, before its end; last render)
    std::uint64_t bricksUsed = 0;       ///< distinct bricks the last render's rays read (its working set)
    std::uint64_t passes = 0;           ///< kernel passes (1 + resume passes)
    std::uint64_t bytesRead = 0;        ///< bytes the process read from files while loading
    std::uint64_t bytesDecompressed = 0;
    std::uint64_t hostHits = 0, hostMisses = 0;
    std::uint64_t constantBricks = 0;   ///< of the bricks used, constant ones (last render): resident without a slot, never loaded
    std::uint64_t hostPeakBytes = 0;    ///< most bytes the host cache held (never above its budget)
    double readSeconds = 0;             ///< reading bricks' bytes and checking their hash, summed over loader threads
    double decompressSeconds = 0;       ///< decoding them into dense bricks, summed over loader threads
    double loadSeconds = 0;             ///< wall time of loading (threads in parallel)
    double uploadSeconds = 0;
    double raycastSeconds = 0;          ///< kernel passes
    int gpuSlots = 0;                   ///< slots of the decoded tier (the atlas)
    // GPU codecs (all 0 for raw):
    std::uint64_t bricksDecoded = 0;    ///< bricks decoded on the GPU from the compressed tier into slots
    std::uint64_t compressedHits = 0;   ///< of those, bricks the compressed tier already held (no store read, no upload)
    std::uint64_t compressedBytesUploaded = 0;  ///< payload bytes uploaded as stored
    double decodeSeconds = 0;           ///< decode passes, from dispatch to completion
    double decodeGpuSeconds = 0;        ///< the same by GL timer queries (llvmpipe reports about 0)
    std::uint64_t blocksDecoded = 0;    ///< direct: zfp blocks the kernel decoded (each ray keeps its last eight)
    int compressedSlots = 0;            ///< bricks the compressed tier holds

    /// Of the bricks used, those that need a slot (constant bricks take none).
    std::uint64_t slotBricksUsed() const { return bricksUsed - std::min(bricksUsed, constantBricks); }

    /// The counters gathered since @p earlier (the gauges bricksEmpty, bricksSkipped, bricksUsed,
    /// constantBricks and gpuSlots are kept as they are now).
    OutOfCoreStats since(const OutOfCoreStats& earlier) const;
};

/// A brick that could not be read, with the reader's message (--tolerate-missing).
struct FailedBrick {
    std::size_t record = 0;
    std::string message;
};

/// The finest and coarsest pyramid level a ray read (brick stores), or -1 for both when it took no
/// sample; from RayOutput::flags.
std::pair<int, int> rayLevels(std::uint32_t flags);

class BrickedRaycaster {
public:
    /// The default share of the GPU budget a GPU codec decoded cached gives its decoded tier (at
    /// least BrickPool::kMinSlots slots); the rest holds compressed bricks.
    static constexpr double kDecodedShare = kDefaultDecodedShare;

    /// Needs a current GL context. The kernel comes from @p kernels when given (it must outlive
    /// this driver), else from a cache of its own. With a GPU codec other than raw, the budget
    /// holds a compressed tier of the store's payloads of @p codec and a decoded tier of float
    /// slots that the GPU decodes them into (cached; @p decodedShare of the budget), or only
    /// payloads (zfp) or codes (q8/q16) that every lookup decodes (direct; docs/out-of-core.md,
    /// GPU codecs).
    /// @throw ValueError for budgets below the minimum (naming it), a codec the store has no
    /// payloads of (listing those it has), direct decoding of raw bricks or of a store with
    /// NaN/Inf bricks, or an effect the out-of-core path does not support; GlError.
    BrickedRaycaster(const BrickStore& store, const TransferFunction& tf, const RenderSettings& settings, Lod lod,
                     std::size_t gpuBudgetBytes, std::size_t hostBudgetBytes, KernelCache* kernels = nullptr,
                     const GpuCodec& codec = {}, GpuDecode decode = GpuDecode::Cached,
                     double decodedShare = kDecodedShare);
    /// Neither copied nor moved: mKernels may point to mOwnKernels.
    BrickedRaycaster(const BrickedRaycaster&) = delete;
    BrickedRaycaster& operator=(const BrickedRaycaster&) = delete;
    ~BrickedRaycaster();

    /// Casts one ray per point, exactly as the in-core kernel would on the store's level 0 (lod
    /// full). @throw FormatError naming a brick that cannot be read or a store changed on disk;
    /// Interrupted (core/interrupt.h) between passes.
    std::vector<RayOutput> castPoints(const CameraFrame& frame, const std::vector<glm::vec2>& points,
                                      const std::function<void(std::size_t done)>& progress = {});
    /// Dispatches the kernel once over no rays, bound as a pass binds it, so a driver that
    /// compiles a program at its first dispatch (llvmpipe: about 20 s for the direct zfp
    /// variant) does it now, outside any timed cast, and the decoding pass's program (cached
    /// decoding) too. Casts nothing, loads no brick, decodes nothing, counts nothing.
    void compileKernel(const CameraFrame& frame);

    /// One pass that never waits for loads: where a brick is missing, the finest coarser level that
    /// is resident stands in (the ray gets BC_FLAG_STAND_IN). The coarsest level is made resident
    /// first. The bricks the rays missed are returned in @p requested (record indices, ascending).
    /// With @p observe, a look that changes nothing the loading depends on: the bricks read keep
    /// their LRU age and the missed ones are not counted as requested (level-of-detail maps).
    std::vector<RayOutput> castPointsPreview(const CameraFrame& frame, const std::vector<glm::vec2>& points,
                                             std::vector<std::size_t>& requested, bool observe = false);
    /// Loads up to as many of @p records as the pool holds next to the coarsest level, evicting
    /// the least recently used others. Returns how many were loaded.
    std::size_t loadBricks(const std::vector<std::size_t>& records);
    /// Bricks of the coarsest level that take a slot (previews keep them resident).
    std::size_t coarsestBricks() const { return coarsestSlotRecords().size(); }

    /// With @p on, a brick that fails to read is marked failed instead of stopping the render: rays
    /// read its minimum and get BC_FLAG_MISSING (see failedBricks()).
    void setTolerateMissing(bool on) { mTolerateMissing = on; }
    const std::vector<FailedBrick>& failedBricks() const { return mFailed; }
    /// Every non-constant brick loaded since construction, once each, in load order.
    const std::vector<std::size_t>& loadedRecords() const { return mLoadedRecords; }

    /// Replaces the transfer function and re-evaluates which bricks are empty; a function of
    /// another size class takes its kernels as GpuRaycaster::setTransferFunction does.
    void setTransferFunction(const TransferFunction& tf);
    /// The largest error of the values the rays read (the store's and the codec's loss,
    /// valueErrorBound()); above 0 and with settings.estimates, rays bound the colour error it
    /// causes.
    double valueError() const { return mValueError; }
    /// Whether rays also bound how far the coarser levels footprint level of detail reads lie from
    /// level 0 (with settings.estimates, on a store that records it: BrickStore::lodErrors()).
    bool boundsLevelOfDetail() const { return mLodBound; }
    /// Meshes with the volume (the meshes effect): rasterised for each new camera frame, their
    /// surfaces end rays (render/mesh_layer.h). Kept (move it in where the caller needs no copy);
    /// needs this driver's context current.
    void setMeshes(MeshSet meshes);
    /// The uploaded meshes (nullptr before setMeshes): the viewer toggles them here.
    MeshLayer* meshLayer() { return mMeshLayer.get(); }
    /// Turns empty-space skipping off (every brick a ray crosses is loaded) or back on.
    void setEmptySkipping(bool on);
    const RenderSettings& settings() const { return mSettings; }
    /// Casts take the fixed step times @p scale (> 0; 1: the settings' own), as GpuRaycaster's.
    void setStepScale(double scale);

    /// Counters since construction.
    const OutOfCoreStats& stats() const { return mStats; }
    const BrickPool& pool() const { return *mPool; }

private:
    struct Pass;
    /// The buffers of the last call's pass, which the next one uses where they are large enough.
    std::unique_ptr<Pass> mSparePass;
    /// Readies @p pass for @p points, keeping its buffers where they serve (Pass::Lease lends them).
    void beginPass(Pass& pass, const CameraFrame& frame, const std::vector<glm::vec2>& points, bool preview);
    /// Binds @p pass, the page table and the pass's uniforms for a run of the kernel.
    void bindRun(Pass& pass, bool resume);
    /// Runs the kernel on @p active rays (all rays when @p resume is false); returns how many suspended.
    /// The loop iterations one ray may spend in a direct-decoding pass on this GL driver.
    static std::uint32_t directWorkBudget();
    std::uint32_t runPass(Pass& pass, std::uint32_t active, bool resume);
    std::vector<RayOutput> finishPass(Pass& pass);
    /// Binds the kernel and @p pass's buffers (a decode pass in between binds its own).
    void bindPass(const Pass& pass);
    /// Loads @p toLoad through the host cache on loader threads and uploads them, evicting LRU slots
    /// outside @p keep. A brick that fails to read throws, or with tolerate-missing is marked failed.
    void load(const std::vector<std::size_t>& toLoad, const std::unordered_set<std::size_t>& keep);
    /// load() of bricks read from their grids (raw, or bricks whose payload is the grid).
    void loadGrids(const std::vector<std::size_t>& toLoad, const std::unordered_set<std::size_t>& keep);
    /// load() of coded bricks: payloads from the compressed tier, or read from the store and
    /// uploaded as stored, then decoded on the GPU into their slots.
    void loadCoded(const std::vector<std::size_t>& toLoad, const std::unordered_set<std::size_t>& keep);
    /// A failed read: stops the render, or with tolerate-missing marks the brick failed.
    void readFailed(std::size_t record, const std::string& message);
    void makeCoarsestResident();
    /// The records of the coarsest level that take a slot (not constant, not failed).
    std::vector<std::size_t> coarsestSlotRecords() const;
    /// A pool slot for @p record (evicting the least recently used outside @p keep), counted.
    int slotFor(std::size_t record, const std::unordered_set<std::size_t>& keep);

    const BrickStore& mStore;
    RenderSettings mSettings;
    double mStepScale = 1;
    Lod mLod;
    KernelCache mOwnKernels;
    KernelCache* mKernels = nullptr;         ///< the given cache, or mOwnKernels
    const gl::Program* mProgram = nullptr;   ///< the kernel: every step's first samples with fast lookups
    std::optional<ShaderVariant> mVariant;         ///< mProgram's
    std::optional<ShaderVariant> mStandInVariant;  ///< the kernel's, with general ones (BC_STAND_INS)
    /// Whether @p pass's lookups may read stand-ins: a preview pass, or a pool with failed bricks
    /// (from the first failure on, every pass).
    bool readsStandIns(const Pass& pass) const;
    /// The kernel of @p pass: where it reads stand-ins, the variant with general first samples,
    /// compiled on first use (and run once with no rays by bindRun()).
    const gl::Program& programFor(const Pass& pass);
    bool mStandInsCompiled = false;
    std::unique_ptr<BrickPool> mPool;
    std::unique_ptr<HostBrickCache> mCache;
    GpuCodec mCodec;
    const BrickStore::Payloads* mPayloads = nullptr;  ///< the codec's, or null for raw
    std::unique_ptr<CompressedTier> mTier;
    std::unique_ptr<BrickDecoder> mDecoder;
    std::uint64_t mDecodeBatch = 0;
    bool mDirect = false;          ///< the pool's slots hold payloads (or q codes) the kernel decodes
    bool zfpDirect() const { return mDirect && mCodec.kind == GpuCodec::Kind::Zfp; }
    gl::Buffer mDecodeCount;       ///< direct: blocks the kernel decoded in a pass
    static constexpr std::uint32_t kDispatchRays = 1u << 14;  ///< rays per dispatch of a pass
    static constexpr std::uint32_t kCachedBlocks = 8;         ///< direct: decoded blocks a ray keeps
    gl::Buffer mBlockCache;        ///< direct: kCachedBlocks decoded 4^3 blocks per ray of a dispatch
    std::uint32_t mWorkBudget = 0; ///< direct: loop iterations a ray may spend in a pass (directWorkBudget())
    gl::Buffer mParams, mBrickParams, mTf, mBrickCells, mSlackBuf;
    double mValueError = 0;
    bool mDataBound = false;  ///< rays bound their data error (settings.estimates on lossy values)
    bool mLodBound = false;   ///< and footprint level of detail's, brick by brick (BC_DATA_LOD)
    LodLadder mLadder;        ///< the slack table's rows (one without mLodBound)
    gl::Buffer mDataRows;     ///< each record's row (DataRowBlock)
    DataSlack mSlack;
    int mTfCount = 0;
    double mGradientReference = 0;
    std::vector<bool> mEmpty;
    bool mSkipEmpty = true;
    std::unique_ptr<MeshLayer> mMeshLayer;
    TransferFunction mTfCopy;
    std::uint64_t mPass = 0;
    OutOfCoreStats mStats;
    std::vector<bool> mRequested;
    bool mTolerateMissing = false;
    std::vector<FailedBrick> mFailed;
    std::vector<std::size_t> mLoadedRecords;
    std::vector<bool> mEverLoaded;
};

}  // namespace brickcast
