// SPDX-License-Identifier: MIT
// The steps of convertToStore (store_writer.cpp), private to bricking/store: planning the levels
// (convert_plan.cpp), making a brick's grid (brick_maker.cpp), writing the brick files
// (brick_file_writer.cpp), streaming a level's bands into bricks (band_stream.cpp), and
// finishing the store: its index, its manifest and the rename into place (store_commit.cpp).
#pragma once

#include "store/brick_store.h"
#include "store/vdb_grid_decoder.h"

#include "core/progress.h"

#include <openvdb/openvdb.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <future>
#include <memory>
#include <string>
#include <vector>

namespace brickcast::convert {

// Planning (convert_plan.cpp) ---------------------------------------------------------------

/// How one level is cut: in bands of bandRows rows of bricks (all its rows in one band where the
/// memory allows), each read over every z-slice in turn.
struct Plan {
    Dims dims;
    std::uint32_t bandRows = 1, bands = 1;
    bool copied = false;  ///< level 0: the source reads whole slices only and is copied first
};

/// Each level in as few bands as the memory budget allows (the bands of a level as even as can
/// be); level 0 of a source that reads whole slices only is copied to a temporary file when it
/// takes more than one band.
std::vector<Plan> planLevels(const std::vector<Dims>& dims, ValueType type,
                             const ConvertOptions& opt, bool readsRows);

/// Refuses, before anything is written, a conversion whose working set this machine cannot hold
/// or whose temporary level files its disk cannot. The converter cuts one level at a time, band
/// by band: it keeps one band's ring of slices, two files' worth of bricks in flight, and every
/// brick's index record until the index is written; the next level, averaged from this one, and
/// a copy of level 0 for a source that reads whole slices only, wait in temporary files.
void checkWorkingSet(const std::vector<Plan>& plans, std::size_t bricks, ValueType type,
                     const ConvertOptions& opt, const std::string& what, const std::string& folder);

/// Refuses, before anything is written, a spacing that is not finite and positive, or that
/// OpenVDB cannot make a transform of at some level (it refuses nearly singular matrices: a
/// voxel volume below about 1e-15, as for spacing given in metres at 1e-5).
void checkSpacing(const std::array<double, 3>& spacing, std::size_t levels,
                  const ConvertOptions& opt, const std::string& what);

// Brick making (brick_maker.cpp) ------------------------------------------------------------

/// A brick's transform: its index space -> the volume's physical space at its level.
openvdb::math::Transform::Ptr brickTransform(const std::array<double, 3>& spacing,
                                             std::uint32_t level,
                                             const std::array<std::uint32_t, 3>& coord,
                                             const ConvertOptions& opt);

/// Turns gathered brick values into what the store keeps: the stored values (after half or
/// quantisation), the record and the grid.
class BrickMaker {
public:
    BrickMaker(const ConvertOptions& opt, ValueType type, const std::array<double, 3>& spacing)
        : mOpt(opt), mType(type), mSpacing(spacing)
    {
    }

    openvdb::GridBase::Ptr make(BrickRecord& rec, std::vector<float>& v) const;

    static float dequantize(std::int32_t q, double offset, double step);

private:
    const ConvertOptions& mOpt;
    ValueType mType;
    std::array<double, 3> mSpacing;
};

// Brick files (brick_file_writer.cpp) -------------------------------------------------------

/// The metadata every brick file of the store @p info describes carries.
openvdb::MetaMap brickFileMeta(const StoreInfo& info, const ConvertOptions& opt);

/// Collects bricks into OpenVDB files; a full file is written on a second thread (one at a time).
class BrickFileWriter {
public:
    BrickFileWriter(std::string dir, const ConvertOptions& opt, openvdb::MetaMap meta)
        : mDir(std::move(dir)), mOpt(opt), mMeta(std::move(meta))
    {
    }
    ~BrickFileWriter()
    {
        if (mPending.valid()) mPending.wait();
    }

    /// Sets @p rec.file; @p grid may be null (constant bricks carry no voxel data but still get a
    /// grid).
    void add(BrickRecord& rec, openvdb::GridBase::Ptr grid);

    void flush();

    void finish();

    const std::vector<std::string>& files() const { return mFiles; }

    /// Sets each record's offset, length and hash from the file it went to (after finish()).
    void placeRecords(std::vector<BrickRecord>& records) const;

private:
    /// Where a written grid lies, and the hash of its bytes.
    struct Located {
        vdbfile::GridSpan span;
        std::uint64_t hash = 0;
    };

    /// Reads back the written file's grid descriptors and hashes each grid's bytes (the file was
    /// just written, so this reads from the page cache).
    static void locate(const std::string& path, std::vector<Located>& out);

    std::string mDir;
    const ConvertOptions& mOpt;
    openvdb::MetaMap mMeta;
    openvdb::GridPtrVec mGrids;
    std::vector<std::string> mFiles;
    std::vector<std::shared_ptr<std::vector<Located>>>
        mLocated;  ///< per file, filled by its writing thread
    std::future<void> mPending;
};

// Band streaming (band_stream.cpp) ----------------------------------------------------------

/// Everything the levels share while converting.
struct ConvertState {
    const ConvertOptions& opt;
    ValueType type;
    BrickMaker maker;
    BrickFileWriter& writer;
    std::vector<BrickRecord>& records;
    std::uint64_t bricksTotal = 0;
    std::unique_ptr<Progress> progress;  ///< made once the source is read (or copied)
    std::uint64_t bricksDone = 0;
};

/// Streams every level of @p plans from @p src into bricks, band by band, in the store's type
/// (@p s.type); the levels after the first, and a copy of the first where it is copied, wait in
/// temporary files in @p dir. Notes the source's value range and non-finite voxels in @p info.
void streamLevels(SliceSource& src, ConvertState& s, const std::vector<Plan>& plans,
                  const std::string& dir, StoreInfo& info);

// Finishing the store (store_commit.cpp) ----------------------------------------------------

/// A folder that a finished conversion wrote: the only kind of path --force replaces.
bool isBrickStore(const std::filesystem::path& p);

/// Writes, into the store folder @p tmp, the index of @p records (sorted into the index's order
/// first) and then the manifest of @p info (its brick counts set), which marks the store complete,
/// and syncs them to disk.
void writeIndexAndManifest(const std::string& tmp, std::vector<BrickRecord>& records,
                           StoreInfo& info);

/// Rewrites the manifest of the finished store @p tmp from @p info (after its GPU payloads).
void writeManifest(const std::string& tmp, const StoreInfo& info);

/// Writes the payloads of @p codec for every brick of @p store (a finished store in @p folder):
/// its pack and index files, as store/gpu_codec.h describes. Returns what the manifest lists.
PayloadSetInfo writePayloads(const BrickStore& store, const std::string& folder, const GpuCodec& codec, bool progress);

// The levels' differences from level 0 (lod_error.cpp) -----------------------------------------

/// Measures, for every brick of a finished store, how far its level's values lie from level 0's
/// where a renderer samples it (LodErrorInfo), and writes them to @p folder.
LodErrorInfo writeLodErrors(const BrickStore& store, const std::string& folder, bool progress);

}  // namespace brickcast::convert
