// SPDX-License-Identifier: MIT
// Writing the brick files: bricks collected into OpenVDB files of bricksPerFile grids, each
// written (and its stream checked) on a second thread while the next fills, then read back for
// where each grid lies and the hash of its bytes.
#include "store/convert_steps.h"
#include "store/store_layout.h"

#include "core/atomic_file.h"
#include "core/error.h"

#include <cerrno>
#include <fstream>
#include <unordered_map>

namespace brickcast::convert {

namespace {

/// Writes grids as a seekable OpenVDB file, as io::File::write does, but checks the stream:
/// File::write does not, so a full disk (or a file size limit) would leave a short file and no
/// error.
class CheckedVdbFile : public openvdb::io::Archive {
public:
    void write(const std::string& path, const openvdb::GridPtrVec& grids,
               const openvdb::MetaMap& meta) const
    {
        errno = 0;
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        if (!out) throw IoError(path + ": cannot create brick file" + writeFailureReason(errno));
        Archive::write(out, grids, /*seekable=*/true, meta);
        out.close();
        if (!out) throw IoError(path + ": cannot write brick file" + writeFailureReason(errno));
    }
};

}  // namespace

openvdb::MetaMap brickFileMeta(const StoreInfo& info, const ConvertOptions& opt)
{
    openvdb::MetaMap meta;
    meta.insertMeta("bc:format_version", openvdb::Int32Metadata(kStoreFormatVersion));
    meta.insertMeta("bc:source", openvdb::StringMetadata(info.source));
    meta.insertMeta("bc:dims", openvdb::Vec3IMetadata(openvdb::Vec3i(
                                   int(info.dims.x), int(info.dims.y), int(info.dims.z))));
    meta.insertMeta("bc:spacing", openvdb::Vec3DMetadata(openvdb::Vec3d(
                                      info.spacing[0], info.spacing[1], info.spacing[2])));
    meta.insertMeta("bc:value_type", openvdb::StringMetadata(valueTypeName(info.type)));
    meta.insertMeta("bc:brick_size", openvdb::Int32Metadata(opt.brickSize));
    meta.insertMeta("bc:apron", openvdb::Int32Metadata(opt.apron));
    meta.insertMeta("bc:levels", openvdb::Int32Metadata(int(info.levels.size())));
    meta.insertMeta("bc:codec", openvdb::StringMetadata(codecName(opt.codec)));
    meta.insertMeta("bc:half", openvdb::BoolMetadata(opt.half));
    meta.insertMeta("bc:quantize", openvdb::DoubleMetadata(opt.quantize));
    return meta;
}

void BrickFileWriter::add(BrickRecord& rec, openvdb::GridBase::Ptr grid)
{
    rec.file = std::uint32_t(mFiles.size());
    mGrids.push_back(std::move(grid));
    if (mGrids.size() >= std::size_t(mOpt.bricksPerFile)) flush();
}

void BrickFileWriter::flush()
{
    if (mGrids.empty()) return;
    if (mPending.valid()) mPending.get();
    std::string name = store::fileName(mFiles.size());
    mFiles.push_back(name);
    openvdb::MetaMap meta = mMeta;
    meta.insertMeta("bc:file_index", openvdb::Int32Metadata(int(mFiles.size() - 1)));
    auto grids = std::make_shared<openvdb::GridPtrVec>(std::move(mGrids));
    mGrids.clear();
    std::string path = mDir + "/" + name;
    std::uint32_t flags =
        mOpt.codec == Codec::Blosc ? openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK
        : mOpt.codec == Codec::Zip ? openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK
                                   : openvdb::io::COMPRESS_NONE;
    auto located = std::make_shared<std::vector<Located>>();
    mLocated.push_back(located);
    mPending = std::async(std::launch::async, [grids, meta, path, flags, located] {
        try {
            CheckedVdbFile file;
            file.setCompression(flags);
            file.write(path, *grids, meta);
        } catch (const Error&) {
            throw;
        } catch (const std::exception& e) {
            throw IoError(path + ": cannot write brick file (" + e.what() + ")");
        }
        syncToDisk(path);
        locate(path, *located);
    });
}

void BrickFileWriter::finish()
{
    flush();
    if (mPending.valid()) mPending.get();
}

void BrickFileWriter::placeRecords(std::vector<BrickRecord>& records) const
{
    std::vector<std::unordered_map<std::string, const Located*>> byName(mLocated.size());
    for (std::size_t f = 0; f < mLocated.size(); ++f)
        for (const Located& l : *mLocated[f]) byName[f][l.span.name] = &l;
    for (BrickRecord& r : records) {
        auto it = byName.at(r.file).find(store::gridName(r));
        if (it == byName[r.file].end())
            throw IoError(mDir + "/" + mFiles.at(r.file) + ": brick " + brickName(r) +
                          " is missing from the written file");
        r.offset = it->second->span.offset;
        r.length = it->second->span.length;
        r.hash = it->second->hash;
    }
}

void BrickFileWriter::locate(const std::string& path, std::vector<Located>& out)
{
    std::ifstream in(path, std::ios::binary);
    std::vector<char> bytes;
    for (vdbfile::GridSpan& span : vdbfile::gridSpans(path)) {
        bytes.resize(span.length);
        in.seekg(std::streamoff(span.offset));
        in.read(bytes.data(), std::streamsize(span.length));
        if (!in) throw IoError(path + ": cannot read back grid " + span.name);
        out.push_back({std::move(span), store::hashOf(bytes.data(), bytes.size())});
    }
}

}  // namespace brickcast::convert
