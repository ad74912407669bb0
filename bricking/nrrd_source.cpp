// SPDX-License-Identifier: MIT
// NRRD via Teem: the header is parsed by nrrdLoad with skipData, which leaves the data file open
// at the first voxel; raw and gzip encodings are then streamed slab by slab.
#include "bricking/source_common.h"
#include "bricking/slice_source.h"

#include "core/error.h"

#include <teem/nrrd.h>

#include <cmath>

namespace brickcast {

namespace {

using detail::SampleType;

class NrrdSource final : public SliceSource {
public:
    explicit NrrdSource(const std::string& path) : mPath(path)
    {
        Nrrd* nrrd = nrrdNew();
        NrrdIoState* nio = nrrdIoStateNew();
        nio->skipData = 1;
        nio->keepNrrdDataFileOpen = 1;
        if (nrrdLoad(nrrd, path.c_str(), nio)) {
            char* err = biffGetDone(NRRD);
            std::string msg = err ? err : "unknown error";
            free(err);
            while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
            for (auto& c : msg)
                if (c == '\n') c = ' ';
            nrrdIoStateNix(nio);
            nrrdNix(nrrd);
            throw FormatError(path + ": not a readable NRRD (" + msg + ")");
        }
        try {
            parse(nrrd, nio);
        } catch (...) {
            if (nio->dataFile) std::fclose(nio->dataFile);
            nrrdIoStateNix(nio);
            nrrdNix(nrrd);
            throw;
        }
        std::FILE* data = nio->dataFile;
        nio->dataFile = nullptr;
        bool gzip = nio->encoding == nrrdEncodingGzip;
        mSwap = mSize > 1 && nio->endian != airEndianUnknown && nio->endian != airMyEndian();
        nrrdIoStateNix(nio);
        nrrdNix(nrrd);
        if (!data) throw IoError(path + ": the NRRD data file could not be opened");
        mStream = std::make_unique<detail::VoxelStream>(data, gzip, path);
    }

    Dims dims() const override { return mDims; }
    ValueType type() const override { return detail::storeType(mType); }
    std::array<double, 3> spacing() const override { return mSpacing; }
    Orientation orientation() const override { return mOrientation; }
    std::string description() const override { return "nrrd " + mPath; }
    ConversionLoss loss() const override { return mLoss; }

    void readSlab(std::size_t, std::size_t count, float* out) override
    {
        const std::size_t n = mDims.x * mDims.y * count;
        mBuf.resize(n * mSize);
        mStream->read(mBuf.data(), mBuf.size());
        detail::toFloat(mType, mSwap, mBuf.data(), n, out, mLoss);
    }

private:
    void parse(Nrrd* nrrd, NrrdIoState* nio)
    {
        const long files =
            nio->dataFNFormat ? (nio->dataFNStep != 0
                                     ? (long(nio->dataFNMax) - nio->dataFNMin) / nio->dataFNStep + 1
                                     : 1)
                              : long(nio->dataFNArr ? nio->dataFNArr->len : 0);
        if (files > 1)
            throw FormatError(
                mPath + ": the data are split over " + std::to_string(files) +
                " detached files; expected one data file (join them first, e.g. with unu join)");
        if (nio->encoding != nrrdEncodingRaw && nio->encoding != nrrdEncodingGzip)
            throw FormatError(mPath + ": unsupported NRRD encoding '" + std::string(nio->encoding->name) +
                              "' (expected raw or gzip)");
        switch (nrrd->type) {
        case nrrdTypeUChar: mType = SampleType::U8; break;
        case nrrdTypeChar: mType = SampleType::I8; break;
        case nrrdTypeUShort: mType = SampleType::U16; break;
        case nrrdTypeShort: mType = SampleType::I16; break;
        case nrrdTypeUInt: mType = SampleType::U32; break;
        case nrrdTypeInt: mType = SampleType::I32; break;
        case nrrdTypeFloat: mType = SampleType::F32; break;
        case nrrdTypeDouble: mType = SampleType::F64; break;
        default:
            throw FormatError(mPath + ": unsupported NRRD type '" + std::string(airEnumStr(nrrdType, nrrd->type)) +
                              "' (expected an 8/16/32-bit integer, float or double)");
        }
        mSize = detail::sampleSize(mType);
        if (nrrd->dim != 3)
            throw FormatError(mPath + ": expected a 3D NRRD, got dimension " + std::to_string(nrrd->dim));
        mDims = {nrrd->axis[0].size, nrrd->axis[1].size, nrrd->axis[2].size};
        checkedVoxelCount(mDims, mSize, mPath);
        for (int a = 0; a < 3; ++a) {
            const NrrdAxisInfo& ax = nrrd->axis[a];
            if (nrrd->spaceDim == 3) {
                double len = std::sqrt(ax.spaceDirection[0] * ax.spaceDirection[0] + ax.spaceDirection[1] * ax.spaceDirection[1] +
                                       ax.spaceDirection[2] * ax.spaceDirection[2]);
                if (len > 0 && std::isfinite(len)) {
                    mSpacing[a] = len;
                    for (int r = 0; r < 3; ++r) mOrientation.axes[std::size_t(r * 3 + a)] = ax.spaceDirection[r] / len;
                }
                if (a == 0)
                    for (int r = 0; r < 3; ++r)
                        if (std::isfinite(nrrd->spaceOrigin[r])) mOrientation.origin[std::size_t(r)] = nrrd->spaceOrigin[r];
            } else if (std::isfinite(ax.spacing) && ax.spacing > 0) {
                mSpacing[a] = ax.spacing;
            }
        }
        // The store's frame is NIfTI's, RAS (+x toward the patient's right, +y anterior, +z
        // superior): directions and an origin given in LPS (DICOM's) or LAS flip the world axes
        // that differ. Other spaces (scanner-xyz, 3D-right-handed, ...) name no anatomical frame
        // and are kept as they are.
        bool flip[3] = {false, false, false};
        switch (nrrd->spaceDim == 3 ? nrrd->space
                                    : nrrdSpaceUnknown) {  // only directions read above
            case nrrdSpaceLeftPosteriorSuperior:
            case nrrdSpaceLeftPosteriorSuperiorTime:
                flip[0] = flip[1] = true;
                break;
            case nrrdSpaceLeftAnteriorSuperior:
            case nrrdSpaceLeftAnteriorSuperiorTime:
                flip[0] = true;
                break;
            default:
                break;
        }
        for (int r = 0; r < 3; ++r) {
            if (!flip[r]) continue;
            mOrientation.origin[std::size_t(r)] = -mOrientation.origin[std::size_t(r)];
            for (int c = 0; c < 3; ++c)
                mOrientation.axes[std::size_t(r * 3 + c)] =
                    -mOrientation.axes[std::size_t(r * 3 + c)];
        }
    }

    std::string mPath;
    Dims mDims;
    SampleType mType = SampleType::U8;
    std::size_t mSize = 1;
    bool mSwap = false;
    ConversionLoss mLoss;
    std::array<double, 3> mSpacing{1, 1, 1};
    Orientation mOrientation;
    std::unique_ptr<detail::VoxelStream> mStream;
    std::vector<std::uint8_t> mBuf;
};

}  // namespace

std::unique_ptr<SliceSource> openNrrdSource(const std::string& path)
{
    return std::make_unique<NrrdSource>(path);
}

}  // namespace brickcast
