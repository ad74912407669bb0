// SPDX-License-Identifier: MIT
// Brick stores (docs/brick-store.md): a folder holding manifest.json, a binary brick index and one
// or more OpenVDB files whose grids are the bricks. Every brick covers B^3 voxels of one pyramid
// level plus an apron of A voxels on each side, stored as (B + 2A)^3 values with edge-replicated
// voxels beyond the volume, so trilinear interpolation inside a brick equals interpolation in the
// dense volume (clamp-to-edge) everywhere, seams and borders included.
#pragma once

#include "sources/slice_source.h"
#include "store/gpu_codec.h"
#include "store/vdb_grid_decoder.h"
#include "sources/volume.h"

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace brickcast {

enum class Codec { Blosc, Zip, None };
/// "blosc", "zip", "none". @throw ValueError listing the choices.
Codec parseCodec(const std::string& name);
const char* codecName(Codec c);

constexpr int kStoreFormatVersion = 2;

struct ConvertOptions {
    int brickSize = 32;          ///< B: a power of two in [4, 256]
    int apron = 1;               ///< A: 1 (trilinear) or 2 (gradients)
    Codec codec = Codec::Blosc;
    bool half = false;           ///< f32 stores only: keep values as 16-bit floats
    double quantize = 0;         ///< > 0: lossy, |error| <= quantize (absolute, data units)
    int bricksPerFile = 256;     ///< bricks per OpenVDB file (bounds the memory of one write)
    bool force = false;          ///< replace an existing store
    bool progress = true;
    /// Bytes for the slices being cut into bricks (0: a quarter of this machine's memory, at
    /// most 2 GiB). A level that needs more is cut in bands of brick rows (docs/brick-store.md,
    /// Memory).
    std::size_t memoryBudget = 0;
    /// GPU codecs whose payloads the store carries beside its grids (store/gpu_codec.h); raw is
    /// always there and not listed.
    std::vector<GpuCodec> gpuCodecs;

    /// @throw ValueError naming the option and what is allowed.
    void validate(ValueType type) const;
};

struct LevelInfo {
    Dims dims;                           ///< voxels at this level
    std::array<std::uint32_t, 3> bricks{};  ///< bricks per axis
    std::size_t firstRecord = 0;         ///< index of brick (0,0,0) in the index
    std::size_t brickCount() const { return std::size_t(bricks[0]) * bricks[1] * bricks[2]; }
};

/// One index record (72 bytes on disk, docs/brick-store.md).
struct BrickRecord {
    std::uint32_t level = 0, flags = 0;
    std::array<std::uint32_t, 3> coord{};
    std::uint32_t file = 0;
    double min = 0, max = 0;  ///< over the brick's finite values, apron included
    std::uint32_t crc = 0;    ///< CRC-32 of the (B+2A)^3 float values as read back
    std::uint64_t offset = 0, length = 0;  ///< the brick's grid in its file: descriptor to end of data
    std::uint64_t hash = 0;   ///< XXH3-64 of those bytes
    static constexpr std::uint32_t kConstant = 1;  ///< no voxel data: every value is min
    static constexpr std::uint32_t kNonFinite = 2; ///< holds NaN or Inf values
    bool constant() const { return flags & kConstant; }
};

/// The levels' differences from level 0 (manifest lod_error, docs/brick-store.md): for every brick
/// a bound of |value read at its level - value of level 0| at any point a renderer samples in it,
/// one float per record (0 at level 0) in a file beside the index, measured at conversion.
struct LodErrorInfo {
    std::string file;                ///< "lod-error.f32"
    std::uint64_t hash = 0;          ///< XXH3-64 of its bytes
    std::vector<double> levelMax;    ///< the largest bound of each level
};

struct StoreInfo {
    int formatVersion = kStoreFormatVersion;
    std::string source;
    Dims dims;
    std::array<double, 3> spacing{1, 1, 1};
    Orientation orientation;
    ValueType type = ValueType::F32;
    double valueMin = 0, valueMax = 0;
    std::uint64_t nonFinite = 0;
    int brickSize = 32, apron = 1;
    Codec codec = Codec::Blosc;
    bool half = false;
    double quantize = 0;
    std::vector<LevelInfo> levels;
    std::vector<std::string> files;
    std::uint64_t bricks = 0, constantBricks = 0;
    std::vector<PayloadSetInfo> gpuCodecs;  ///< the GPU payloads the store carries (manifest gpu_codecs)
    std::optional<LodErrorInfo> lodError;   ///< absent in stores written before it was measured
    int edge() const { return brickSize + 2 * apron; }
};

/// A brick's values, (B+2A)^3 floats, x fastest; voxel (0,0,0) is level voxel coord*B - A.
struct BrickData {
    int edge = 0;
    std::vector<float> values;
    bool constant = false;
};

/// Level k+1 dims from level k: each halved, rounded up.
Dims nextLevelDims(const Dims& d);
/// Levels of a volume of @p dims: down to the first level that fits in one brick.
std::vector<Dims> pyramidDims(const Dims& d, int brickSize);
/// Bricks of @p brickSize along an axis of @p n voxels (the last one partial).
std::uint32_t bricksAlong(std::size_t n, int brickSize);

struct ConvertReport {
    StoreInfo info;
    std::uint64_t storeBytes = 0, sourceBytes = 0;
    double seconds = 0;
    ConversionLoss loss;  ///< source voxels the store's type does not hold exactly
    std::vector<std::uint32_t> bands;  ///< per level: the bands of brick rows it was cut in
    bool sourceCopied = false;  ///< the source was copied to a temporary file to be read in bands
    /// Empty, or: the store replaced (--force) could not be removed, where its rest lies and why.
    std::string leftover;
};

/// Streams @p source into a brick store at @p path: the store is built under a temporary name
/// and renamed into place when complete. Memory: one level at a time, about B + 2A + 2 slices of
/// it, or of a band of its brick rows where whole slices exceed the budget, plus two files' worth
/// of bricks; never the whole volume.
/// @throw ValueError for bad options or an existing store without force; IoError / FormatError.
ConvertReport convertToStore(SliceSource& source, const std::string& path, const ConvertOptions& options);

/// An open brick store. Reads are thread-safe, and a read touches only its brick's bytes.
class BrickStore {
public:
    /// Reads manifest.json and the brick index (not the brick files).
    /// @throw IoError / FormatError naming the file and what is wrong.
    static std::unique_ptr<BrickStore> open(const std::string& path);
    ~BrickStore();

    const StoreInfo& info() const { return mInfo; }
    const std::string& path() const { return mPath; }
    const std::vector<BrickRecord>& records() const { return mRecords; }

    /// The record of brick @p coord at @p level, or nullopt outside the level's brick grid.
    std::optional<BrickRecord> record(int level, const std::array<std::uint32_t, 3>& coord) const;

    /// Seconds a read spent in each stage, summed over reads (benchmarks).
    struct ReadTiming {
        double read = 0;    ///< the grid's bytes from the file (one pread)
        double hash = 0;    ///< their XXH3 against the index
        double decode = 0;  ///< descriptor, metadata, tree walk, decompression into the dense (B+2A)^3 array
    };
    /// Reads one brick: its grid's bytes in one positioned read, checked against the index's
    /// hash, decoded straight into the dense brick (vdbfile::decodeGrid). The decoded values'
    /// CRC is checked for the first brick read from each file (readVerified checks it always).
    /// Adds the time of each stage to @p timing when given.
    /// @throw FormatError naming the brick and its file when it is missing, corrupt or truncated.
    BrickData read(const BrickRecord& record, ReadTiming* timing = nullptr) const;
    /// The same into @p values, which holds (B+2A)^3 floats (a loader reusing its buffers).
    void readInto(const BrickRecord& record, float* values, ReadTiming* timing = nullptr) const;

    /// A brick's grid as stored and where its leaf value buffers lie in it: what timing raw
    /// decompression of exactly those bytes needs (benchmarks). Read and checked as read() does.
    struct StoredGrid {
        std::vector<std::uint8_t> bytes;
        std::vector<vdbfile::ValueBlock> blocks;
    };
    StoredGrid readStored(const BrickRecord& record) const;

    /// The same brick through OpenVDB's own reader (io::File::readGrid, copyToDense): the reference.
    BrickData readWithOpenVdb(const BrickRecord& record) const;

    /// read(), then the values' CRC against the index, then readWithOpenVdb() compared bit for
    /// bit (info --verify).
    BrickData readVerified(const BrickRecord& record) const;

    /// A GPU codec's payloads: what the manifest says of them and one record per brick (in the
    /// index's order).
    struct Payloads {
        PayloadSetInfo info;
        std::vector<PayloadRecord> records;
    };
    /// Whether the store carries payloads of @p codec (raw: always).
    bool hasPayloads(const GpuCodec& codec) const;
    /// @throw ValueError naming the codec and listing those the store has (raw has no payloads).
    const Payloads& payloads(const GpuCodec& codec) const;
    /// Brick @p record's payload of @p codec as stored, checked against its hash, into @p out
    /// (empty for a constant brick or one that keeps its grid).
    /// @throw FormatError naming the brick and the pack file when it is short or corrupt.
    void readPayload(const GpuCodec& codec, std::size_t record, std::vector<std::uint8_t>& out) const;
    /// Brick @p record's values as a renderer using @p codec sees them ((B+2A)^3 floats): the
    /// payload decoded on the CPU (libzfp, the q formula), a constant brick's value, or the grid
    /// where the brick keeps it (raw: always). The CPU reference of the GPU decoders.
    void readDecoded(const GpuCodec& codec, std::size_t record, float* values) const;

    /// Per record, a bound of how far a value read at the brick's level lies from level 0's at the
    /// same point (LodErrorInfo; 0 at level 0). Empty when the store does not record it.
    const std::vector<float>& lodErrors() const { return mLodErrors; }

    /// Bytes of all the store's files.
    std::uint64_t bytesOnDisk() const;

    /// Checks that the manifest, the index and every brick file still have the size and
    /// modification time they had when the store was opened (renderers call it before they load).
    /// @throw FormatError naming the file that changed and how.
    void checkUnchanged() const;

private:
    BrickStore() = default;
    struct FilePool;
    struct Stamp {
        std::string path;
        std::uint64_t size = 0;
        std::int64_t mtimeNs = 0;
    };
    static Stamp stampOf(const std::string& path);
    /// Raises this process's soft limit of open files where a store of @p files needs more.
    static void raiseOpenFileLimit(std::size_t files);
    std::string where(const BrickRecord& r) const;  ///< "brick L0 (1, 2, 3) in PATH"
    /// read()'s work; with @p stored, the grid's bytes and value buffers are kept there.
    void readGrid(const BrickRecord& r, float* values, ReadTiming* timing, StoredGrid* stored) const;
    FilePool& pool(const BrickRecord& r) const { return *mPools.at(r.file); }
    void checkStamp(const Stamp& opened) const;
    std::vector<Stamp> mStamps;  ///< manifest, index, then the brick files
    std::string mPath;
    StoreInfo mInfo;
    std::vector<BrickRecord> mRecords;
    std::vector<std::unique_ptr<FilePool>> mPools;
    /// One codec's payloads: the index read at open, the pack file opened on first read.
    struct PayloadFiles {
        Payloads payloads;
        std::string packPath;
        std::size_t packStamp = 0;  ///< its entry in mStamps
        std::once_flag opened;
        int fd = -1;
        ~PayloadFiles();
    };
    std::vector<std::unique_ptr<PayloadFiles>> mPayloads;  ///< one per manifest gpu_codecs entry
    void openPayloads();
    std::vector<float> mLodErrors;
    void openLodErrors();
    /// @throw ValueError as payloads() does.
    PayloadFiles& payloadFiles(const GpuCodec& codec) const;
};

/// Level @p level of @p store as a dense volume (the store's value type; f32 for half or quantised
/// stores). For small stores: tests, the CPU reference and in-core comparisons.
/// @throw ValueError when the level has more than @p maxVoxels voxels.
Volume readStoreLevel(const BrickStore& store, int level, std::size_t maxVoxels = std::size_t(1) << 30);

/// Level @p level of @p store as the renderer sees it through @p codec, brick by brick: each
/// brick's values decoded (BrickStore::readDecoded). Where a codec is lossy, a brick's apron holds
/// its own decoded values, not its neighbour's, so the level is not one dense volume: sample(p)
/// reads the brick that owns p (the one holding p's nearest voxel), as the bricked GLSL kernel
/// does. For small stores: the CPU reference of lossy GPU codecs.
class DecodedLevel {
public:
    DecodedLevel(const BrickStore& store, int level, const GpuCodec& codec);
    const Dims& dims() const { return mDims; }
    /// Trilinear reconstruction at level voxel coordinate @p u (voxel centres at integers, clamped
    /// to [0, dims - 1]) in the brick that owns u.
    double sample(const double u[3]) const;

private:
    Dims mDims;
    int mBrick = 32, mApron = 1, mEdge = 34;
    std::array<std::uint32_t, 3> mBricks{};
    std::vector<std::vector<float>> mValues;  ///< per brick of the level
};

/// "L0 (3, 5, 2)".
std::string brickName(const BrickRecord& r);

}  // namespace brickcast
