// SPDX-License-Identifier: MIT
// Conversion, one level at a time: the level is read slice by slice into a ring of slices; each
// full row of bricks along z (B slices plus the apron) is cut into bricks, and every pair of
// slices is averaged into one slice of the next level, which waits in a temporary file for its
// own turn. Where whole slices exceed the memory budget, a level is cut in bands of brick rows
// along y, each read over all z in turn (with its apron rows). Bricks go to OpenVDB files of
// bricksPerFile grids, each written on a second thread while the next fills. This file checks the
// options and the output path and takes the steps (convert_steps.h) in order.
#include "store/brick_store.h"
#include "store/convert_steps.h"
#include "store/store_layout.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"

#include <openvdb/openvdb.h>

#include <chrono>
#include <cmath>
#include <filesystem>

namespace brickcast {

namespace fs = std::filesystem;

void ConvertOptions::validate(ValueType type) const
{
    if (brickSize < 4 || brickSize > 256 || (brickSize & (brickSize - 1)) != 0)
        throw OptionError("brick_size", "expected a power of two in [4, 256], got " + std::to_string(brickSize));
    if (apron != 1 && apron != 2) throw OptionError("apron", "expected 1 or 2, got " + std::to_string(apron));
    if (bricksPerFile < 1) throw OptionError("bricks_per_file", "expected at least 1");
    if (half && type != ValueType::F32) throw OptionError("half", "only f32 volumes can be stored as half floats");
    if (half && quantize > 0) throw OptionError("half", "half floats and quantize exclude each other");
    if (!(quantize >= 0) || !std::isfinite(quantize))
        throw OptionError("quantize", "expected an absolute error bound > 0");
    for (std::size_t i = 0; i < gpuCodecs.size(); ++i) {
        if (gpuCodecs[i].raw())
            throw OptionError("gpu_codec", "raw needs no payloads (every store renders raw); name zfp:RATE, q8 or q16");
        for (std::size_t j = 0; j < i; ++j)
            if (gpuCodecs[j] == gpuCodecs[i]) throw OptionError("gpu_codec", gpuCodecs[i].name() + " is named twice");
    }
}

namespace {

/// What the store will say of itself, but for its files, bricks and values: the source's and
/// the options' fields, and the bricks of each level of @p dims.
StoreInfo describeStore(SliceSource& source, const ConvertOptions& opt,
                        const std::vector<Dims>& dims)
{
    StoreInfo info;
    info.source = source.description();
    info.dims = source.dims();
    info.spacing = source.spacing();
    info.orientation = source.orientation();
    info.type = source.type();
    info.brickSize = opt.brickSize;
    info.apron = opt.apron;
    info.codec = opt.codec;
    info.half = opt.half;
    info.quantize = opt.quantize;
    std::size_t total = 0;
    for (const Dims& ld : dims) {
        LevelInfo li;
        li.dims = ld;
        li.bricks = {bricksAlong(ld.x, opt.brickSize), bricksAlong(ld.y, opt.brickSize),
                     bricksAlong(ld.z, opt.brickSize)};
        li.firstRecord = total;
        total += li.brickCount();
        info.levels.push_back(li);
    }
    return info;
}

/// Converts every level of @p plans into brick files in @p tmp (their names in @p info.files).
/// @return the @p total bricks' records, placed in their files.
std::vector<BrickRecord> writeBricks(SliceSource& source, const ConvertOptions& opt,
                                     const openvdb::MetaMap& meta,
                                     const std::vector<convert::Plan>& plans,
                                     const std::string& tmp, StoreInfo& info, std::size_t total)
{
    std::vector<BrickRecord> records;
    records.reserve(total);
    convert::BrickFileWriter writer(tmp, opt, meta);
    convert::ConvertState s{opt,    info.type, convert::BrickMaker(opt, info.type, info.spacing),
                            writer, records,   total,
                            nullptr};
    convert::streamLevels(source, s, plans, tmp, info);
    writer.finish();
    writer.placeRecords(records);
    s.progress->finish();
    info.files = writer.files();
    BC_CHECK_EQ(records.size(), total);
    return records;
}

ConvertReport reportOf(const StoreInfo& info, const std::vector<convert::Plan>& plans,
                       const std::string& path, SliceSource& source, std::string leftover,
                       std::chrono::steady_clock::time_point t0)
{
    const Dims& d = info.dims;
    ConvertReport rep;
    rep.info = info;
    for (const convert::Plan& p : plans) rep.bands.push_back(p.bands);
    rep.sourceCopied = plans[0].copied;
    rep.leftover = std::move(leftover);
    for (const auto& f : info.files) rep.storeBytes += fs::file_size(fs::path(path) / f);
    rep.storeBytes += fs::file_size(fs::path(path) / store::kIndex) +
                      fs::file_size(fs::path(path) / store::kManifest);
    if (info.lodError) rep.storeBytes += fs::file_size(fs::path(path) / info.lodError->file);
    for (const PayloadSetInfo& p : info.gpuCodecs)
        rep.storeBytes += fs::file_size(fs::path(path) / p.pack) + fs::file_size(fs::path(path) / p.index);
    rep.sourceBytes = d.x * d.y * d.z * valueTypeSize(info.type);
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rep.loss = source.loss();
    return rep;
}

}  // namespace

ConvertReport convertToStore(SliceSource& source, const std::string& output,
                             const ConvertOptions& opt)
{
    auto t0 = std::chrono::steady_clock::now();
    openvdb::initialize();
    const Dims d = source.dims();
    opt.validate(source.type());
    checkedVoxelCount(d, valueTypeSize(source.type()), source.description());
    const FolderTarget target = checkFolderTarget(
        output, opt.force, [](const std::string& p) { return convert::isBrickStore(p); }, "brick store",
        std::string("a folder with ") + store::kManifest + " and " + store::kIndex);
    const std::string& path = target.path;

    const std::vector<Dims> dims = pyramidDims(d, opt.brickSize);
    StoreInfo info = describeStore(source, opt, dims);
    std::size_t total = 0;
    for (const LevelInfo& l : info.levels) total += l.brickCount();
    convert::checkSpacing(info.spacing, dims.size(), opt, source.description());
    const std::vector<convert::Plan> plans =
        convert::planLevels(dims, info.type, opt, source.readsRows());
    convert::checkWorkingSet(plans, total, info.type, opt, source.description(),
                             target.parent);
    const std::string tmp = makeTempFolder(target);
    const openvdb::MetaMap meta = convert::brickFileMeta(info, opt);

    std::string leftover;
    std::error_code ec;
    try {
        std::vector<BrickRecord> records = writeBricks(source, opt, meta, plans, tmp, info, total);
        convert::writeIndexAndManifest(tmp, records, info);
        if (info.levels.size() > 1 || !opt.gpuCodecs.empty()) {
            // The levels' differences and the payloads are made from the finished store's
            // bricks, as a renderer reads them; the manifest is then written again.
            auto finished = BrickStore::open(tmp);
            if (info.levels.size() > 1) info.lodError = convert::writeLodErrors(*finished, tmp, opt.progress);
            for (const GpuCodec& c : opt.gpuCodecs)
                info.gpuCodecs.push_back(convert::writePayloads(*finished, tmp, c, opt.progress));
            finished.reset();
            convert::writeManifest(tmp, info);
        }
        checkInterrupt();  // a stop asked for now still leaves the path as it was
        leftover = moveFolderIntoPlace(tmp, path, target.replace, "store");
        syncToDisk(target.parent);
    } catch (const IoError& e) {
        fs::remove_all(tmp, ec);
        // Name the store the user asked for, not its temporary folder, which is gone now.
        const std::string what = e.what(), prefix = tmp + "/";
        if (what.compare(0, prefix.size(), prefix) != 0) throw;
        throw IoError(path + ": " + what.substr(prefix.size()));
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }
    return reportOf(info, plans, path, source, leftover, t0);
}

}  // namespace brickcast
