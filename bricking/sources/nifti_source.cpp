// SPDX-License-Identifier: MIT
// NIfTI-1 and NIfTI-2 (.nii, .nii.gz, .hdr/.img) via nifti2_io: the library reads the header
// (the image file, its data offset and byte order), and the voxels are streamed from the image
// file slab by slab (zlib for .gz), so the volume is never held whole and a short file gets one
// error naming the slice. A scaling slope/intercept, when present, is applied (the store is then
// f32). Of a 4D or 5D file, the volume of one time point (dim[4]) and vector component (dim[5]) is
// read, the others passed over.
#include "sources/source_common.h"
#include "sources/slice_source.h"

#include "core/error.h"

#include <nifti/nifti2_io.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>

namespace brickcast {

namespace {

using detail::SampleType;

/// @throw FormatError where the uncompressed image file @p file cannot hold @p volumes volumes
/// of @p d voxels of @p size bytes from byte @p offset on (whose product the header check has
/// bounded below 2^64); a file whose size cannot be read is not judged.
void checkHolds(const std::string& file, std::uint64_t offset, std::uint64_t volumes, const Dims& d,
                std::size_t size)
{
    const std::uint64_t all = volumes * d.x * d.y * d.z * size;
    const int64_t have = nifti_get_filesize(file.c_str());
    if (have >= 0 &&
        std::uint64_t(have) - std::min<std::uint64_t>(std::uint64_t(have), offset) < all)
        throw FormatError(file + ": expected " +
                          (all <= std::numeric_limits<std::uint64_t>::max() - offset
                               ? std::to_string(offset + all)
                               : std::string("more than 2^64")) +
                          " bytes (vox_offset " + std::to_string(offset) + " + " +
                          (volumes > 1 ? std::to_string(volumes) + " volumes of " : std::string()) +
                          dimsText(d) + " voxels of " + std::to_string(size) +
                          (size == 1 ? " byte" : " bytes") + "), file has " + std::to_string(have));
}

class NiftiSource final : public SliceSource {
public:
    NiftiSource(const std::string& path, const VolumeChoice& choice) : mPath(path), mChoice(choice)
    {
        nifti_set_debug_level(0);
        checkHeader();
        mImage = nifti_image_read(path.c_str(), 0);
        if (!mImage) throw FormatError(path + ": not a readable NIfTI file");
        try {
            parse();
            openData();
        } catch (...) {
            nifti_image_free(mImage);
            throw;
        }
    }
    ~NiftiSource() override { nifti_image_free(mImage); }

    Dims dims() const override { return mDims; }
    ValueType type() const override { return mScaled ? ValueType::F32 : detail::storeType(mType); }
    std::array<double, 3> spacing() const override { return mSpacing; }
    Orientation orientation() const override { return mOrientation; }
    std::string description() const override { return "nifti " + mPath + mChosen; }
    ConversionLoss loss() const override { return mLoss; }
    std::vector<SourceWarning> warnings() const override { return mWarnings; }

    /// Rows are read where they lie in an uncompressed image file whose samples are exact floats
    /// and not scaled (a band's apron rows are read twice, so no loss may be counted twice).
    bool readsRows() const override
    {
        return mStream->seekable() && !mScaled && detail::exactInFloat(mType);
    }
    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        detail::readRowsAt(*mStream, mType, mSwap, mDims, z0, count, y0, y1, mBuf, out, mLoss);
    }

    void readSlab(std::size_t, std::size_t count, float* out) override
    {
        const std::size_t n = mDims.x * mDims.y * count;
        mBuf.resize(n * detail::sampleSize(mType));
        mStream->read(mBuf.data(), mBuf.size());
        const detail::Scaling scaling{mSlope, mIntercept};
        detail::toFloat(mType, mSwap, mBuf.data(), n, out, mLoss, mScaled ? &scaling : nullptr);
    }

private:
    /// Checks what nifti_image_read would reject with a message of its own on stderr (or accept
    /// and fail on later): the header is read raw by the library (nifti_read_header, which
    /// neither checks, swaps nor prints; a header of the other byte order is swapped here by the
    /// library's own nifti_swap_as_nifti1/2), and its datatype, sizes and vox_offset, and a single
    /// .nii file's length, are checked here with messages that name the field and the value. As
    /// in the library, a size of 0 counts as 1 and bitpix is not trusted (datatype decides).
    void checkHeader()
    {
        int version = 0;
        void* raw = nifti_read_header(mPath.c_str(), &version, 0);
        if (!raw)
            throw FormatError(mPath + ": not a readable NIfTI file (no NIfTI-1 or NIfTI-2 header)");
        int datatype = 0, sizeofHdr = 0;
        int64_t dim[8] = {};
        double voxOffset = 0;
        bool single = false;
        if (version == 2) {
            auto* h = static_cast<nifti_2_header*>(raw);
            if (h->sizeof_hdr == int(__builtin_bswap32(540))) nifti_swap_as_nifti2(h);
            datatype = h->datatype, voxOffset = double(h->vox_offset), sizeofHdr = h->sizeof_hdr;
            for (int i = 0; i < 8; ++i) dim[i] = h->dim[i];
            for (int a = 0; a < 3; ++a) mPixdim[std::size_t(a)] = h->pixdim[a + 1];
            single = std::string(h->magic, 3) == "n+2";
        } else {
            auto* h = static_cast<nifti_1_header*>(raw);  // NIfTI-1 or ANALYZE 7.5: the same fields
            if (h->sizeof_hdr == int(__builtin_bswap32(348))) nifti_swap_as_nifti1(h);
            datatype = h->datatype, voxOffset = h->vox_offset, sizeofHdr = h->sizeof_hdr;
            for (int i = 0; i < 8; ++i) dim[i] = h->dim[i];
            for (int a = 0; a < 3; ++a) mPixdim[std::size_t(a)] = h->pixdim[a + 1];
            single = std::string(h->magic, 3) == "n+1";
        }
        std::free(raw);
        if (sizeofHdr != (version == 2 ? 540 : 348))
            throw FormatError(mPath + ": not a readable NIfTI file (sizeof_hdr is " +
                              std::to_string(sizeofHdr) + ", expected 348 or 540)");
        const int bits = int(detail::sampleSize(sampleTypeOf(datatype))) * 8;
        if (dim[0] < 1 || dim[0] > 7)
            throw FormatError(mPath + ": dim[0] is " + std::to_string(dim[0]) +
                              " (expected 1 to 7 dimensions)");
        mDimCount = int(dim[0]);
        // The library refuses a first size of 0 (printing its own message) and takes the others
        // as 1.
        if (dim[1] == 0) throw FormatError(mPath + ": dim[1] is 0 (expected a size of at least 1)");
        for (int i = 1; i <= dim[0]; ++i) {
            if (dim[i] == 0) {
                dim[i] = 1;
                mWarnings.push_back({mPath + ": dim[" + std::to_string(i) +
                                     "] is 0 (a size is at least 1); taken as 1, as the NIfTI "
                                     "library takes it"});
            }
            if (dim[i] < 1)
                throw FormatError(mPath + ": dim[" + std::to_string(i) + "] is " +
                                  std::to_string(dim[i]) + " (expected a size of at least 1)");
        }
        // Sizes beyond dim[0] are not the file's (the library takes them as 1): said where set.
        for (int i = int(dim[0]) + 1; i <= 7; ++i)
            if (dim[i] > 1)
                mWarnings.push_back({mPath + ": dim[" + std::to_string(i) + "] is " +
                                     std::to_string(dim[i]) + ", beyond dim[0] " +
                                     std::to_string(dim[0]) +
                                     "; not read, as the NIfTI library does not read it"});
        if (dim[0] >= 6 && (dim[6] > 1 || (dim[0] == 7 && dim[7] > 1)))
            throw FormatError(mPath + ": has " + std::to_string(dim[0]) + " dimensions, of sizes " +
                              std::to_string(dim[6]) + " and " +
                              std::to_string(dim[0] == 7 ? dim[7] : 1) +
                              " beyond the fifth (expected a 3D volume, or time points (dim[4]) "
                              "and vector components (dim[5]) of one)");
        const Dims d{std::size_t(dim[1]), std::size_t(dim[0] >= 2 ? dim[2] : 1),
                     std::size_t(dim[0] >= 3 ? dim[3] : 1)};
        const std::size_t bytes =
            checkedVoxelCount(d, std::size_t(bits / 8), mPath) * std::size_t(bits / 8);
        // The data start at vox_offset bytes (NIfTI-1 keeps it as a float; the library truncates).
        if (!(voxOffset >= 0) || voxOffset > 1e18)
            throw FormatError(mPath + ": vox_offset " + std::to_string(voxOffset) +
                              " is not a byte offset in the file");
        // In a single file the header and its 4-byte extension flag come first: an offset inside
        // them (0, which the library would take as the header's end) reads header bytes as voxels.
        const double firstData = version == 2 ? 544 : 352;
        if (single && voxOffset < firstData)
            throw FormatError(mPath + ": vox_offset " + std::to_string(std::int64_t(voxOffset)) +
                              " lies inside the header (the voxels of a single-file NIfTI-" +
                              (version == 2 ? "2" : "1") + " start at " +
                              std::to_string(std::int64_t(firstData)) + " or later)");
        // A single uncompressed file must hold its data; a compressed one is checked as it is read.
        const bool gz = mPath.size() > 3 && mPath.compare(mPath.size() - 3, 3, ".gz") == 0;
        // Of a 4D or 5D file, all its volumes (dim[4] and on).
        std::uint64_t volumes = 1, all = 0;
        bool overflow = false;
        for (int i = 4; i <= dim[0]; ++i)
            overflow = overflow || __builtin_mul_overflow(volumes, std::uint64_t(dim[i]), &volumes);
        overflow = overflow || __builtin_mul_overflow(std::uint64_t(bytes), volumes, &all);
        if (overflow)
            throw FormatError(mPath + ": its dim[1] to dim[" + std::to_string(dim[0]) +
                              "] give 2^64 bytes of voxels or more");
        // (the image file of a pair is checked when it is opened, openData)
        mSingle = single;
        if (single && !gz)
            checkHolds(mPath, std::uint64_t(std::floor(voxOffset)), volumes, d,
                       std::size_t(bits / 8));
    }

    /// The sample type of a NIfTI datatype code. @throw FormatError naming the code and its name
    /// for the types not read.
    SampleType sampleTypeOf(int datatype) const
    {
        switch (datatype) {
            case DT_UINT8:
                return SampleType::U8;
            case DT_INT8:
                return SampleType::I8;
            case DT_UINT16:
                return SampleType::U16;
            case DT_INT16:
                return SampleType::I16;
            case DT_UINT32:
                return SampleType::U32;
            case DT_INT32:
                return SampleType::I32;
            case DT_FLOAT32:
                return SampleType::F32;
            case DT_FLOAT64:
                return SampleType::F64;
            default:
                throw FormatError(mPath + ": unsupported NIfTI datatype " +
                                  std::to_string(datatype) + " (" +
                                  nifti_datatype_string(datatype) +
                                  "; expected an 8/16/32-bit integer, FLOAT32 or FLOAT64 scalar)");
        }
    }

    void parse()
    {
        mType = sampleTypeOf(mImage->datatype);
        // (sizes beyond dim[5] checkHeader refused.) A 4D file's volumes are its time points, a 5D
        // file's its vector components of each.
        const std::uint64_t frames = std::uint64_t(std::max<int64_t>(1, mImage->nt));
        const std::uint64_t components = std::uint64_t(std::max<int64_t>(1, mImage->nu));
        const std::vector<std::uint64_t> picked =
            detail::chooseVolume(mPath + ": the file",
                                 {{mChoice.series, 1, "series", "--series"},
                                  {mChoice.channel, components, "vector component", "--channel"},
                                  {mChoice.frame, frames, "time point", "--frame"}},
                                 mChosen);
        if (!mChosen.empty()) mChosen += ")";
        mVolume = picked[1] * frames + picked[2];
        mDims = {std::size_t(std::max<int64_t>(1, mImage->nx)), std::size_t(std::max<int64_t>(1, mImage->ny)),
                 std::size_t(std::max<int64_t>(1, mImage->nz))};
        checkedVoxelCount(mDims, detail::sampleSize(mType), mPath);
        mSlope = mImage->scl_slope;
        mIntercept = mImage->scl_inter;
        mScaled = std::isfinite(mSlope) && mSlope != 0 && (mSlope != 1 || mIntercept != 0);
        // The voxel size is |pixdim| as the header holds it (its sign carries no meaning; qfac is
        // pixdim[0]), 1 where it is 0, NaN or Inf, as the library takes it.
        bool fromPixdim[3] = {true, true, true};
        for (std::size_t a = 0; a < 3; ++a) {
            const double p = mPixdim[a];
            mSpacing[a] = std::isfinite(p) && p != 0 ? std::fabs(p) : 1.0;
        }
        // sform when set, else qform (both map indices to RAS millimetres). An sform's columns are
        // its axes times their spacing; a qform's are its axes times pixdim, which the library
        // makes 1 where pixdim is not positive, so a qform gives the directions only.
        const bool sform = mImage->sform_code > 0;
        const nifti_dmat44& m = sform ? mImage->sto_xyz : mImage->qto_xyz;
        if (sform || mImage->qform_code > 0) {
            auto length = [](const nifti_dmat44& t, int c) {
                return std::sqrt(t.m[0][c] * t.m[0][c] + t.m[1][c] * t.m[1][c] +
                                 t.m[2][c] * t.m[2][c]);
            };
            std::array<bool, 3> usable{};
            for (int c = 0; c < 3; ++c) {
                const double len = length(m, c);
                usable[std::size_t(c)] = len > 0 && std::isfinite(len);
                if (!usable[std::size_t(c)]) {
                    // An sform's missing axis is the qform's where that is set and has it.
                    const nifti_dmat44& q = mImage->qto_xyz;
                    const double qLen = length(q, c);
                    const bool fromQform =
                        sform && mImage->qform_code > 0 && qLen > 0 && std::isfinite(qLen);
                    if (fromQform) {
                        for (int r = 0; r < 3; ++r)
                            mOrientation.axes[std::size_t(r * 3 + c)] = q.m[r][c] / qLen;
                        usable[std::size_t(c)] = true;
                    }
                    if (c >= mDimCount) continue;  // an axis of one voxel, beyond dim[0]
                    mWarnings.push_back(
                        {mPath + ": the " + (sform ? "sform" : "qform") + "'s column " +
                         std::to_string(c) + " has length " + numberText(len) +
                         " (expected an axis of positive length); axis " + std::to_string(c) +
                         (fromQform ? " is taken from the qform"
                                    : " is made perpendicular to the others") +
                         ", with the spacing of pixdim[" + std::to_string(c + 1) + "]"});
                    continue;
                }
                for (int r = 0; r < 3; ++r)
                    mOrientation.axes[std::size_t(r * 3 + c)] = m.m[r][c] / len;
                if (sform) {
                    mSpacing[std::size_t(c)] = len;
                    fromPixdim[c] = false;
                }
            }
            detail::completeAxes(mOrientation.axes, usable);
            for (int r = 0; r < 3; ++r) mOrientation.origin[std::size_t(r)] = m.m[r][3];
        }
        // Axes beyond dim[0] hold one voxel, and their pixdim is not read.
        for (int a = 0; a < std::min(3, mDimCount); ++a) {
            const double p = mPixdim[std::size_t(a)];
            if (fromPixdim[a] && !(std::isfinite(p) && p != 0))
                mWarnings.push_back({mPath + ": pixdim[" + std::to_string(a + 1) + "] is " +
                                         numberText(p) +
                                         " (expected a voxel size); spacing 1 taken along axis " +
                                         std::to_string(a) + ", as the NIfTI library takes it",
                                     true});
        }
    }

    /// Opens the image file the header names (the .nii itself, or the .img of a pair) at its
    /// first voxel: vox_offset bytes in, within the decompressed data for .gz.
    void openData()
    {
        // The file the library names; where it does not exist (a .hdr whose image is .img.gz,
        // while iname keeps .img), the library's own search, as when it loads. Not the search
        // first: for a .nii.gz it prefers a .nii beside it, another file.
        std::string file = mImage->iname ? mImage->iname : mPath;
        if (!std::filesystem::exists(file)) {
            char* found = nifti_findimgname(mPath.c_str(), mImage->nifti_type);
            if (found) file = found;
            std::free(found);
        }
        const bool gz = nifti_is_gzfile(file.c_str()) != 0;
        const auto offset = std::uint64_t(std::max<int64_t>(0, mImage->iname_offset));
        // The .img of a pair must hold every volume, as a single file is checked to
        // (checkHeader).
        if (!gz && !mSingle)
            checkHolds(file, offset,
                       std::uint64_t(std::max<int64_t>(1, mImage->nt)) *
                           std::uint64_t(std::max<int64_t>(1, mImage->nu)),
                       mDims, detail::sampleSize(mType));
        std::FILE* f = std::fopen(file.c_str(), "rb");
        if (!f) throw IoError(file + ": cannot open the NIfTI image data: " + std::strerror(errno));
        // The chosen volume's voxels follow those of the volumes before it.
        const std::uint64_t slice = std::uint64_t(mDims.x) * mDims.y * detail::sampleSize(mType);
        const std::uint64_t before = mVolume * slice * mDims.z, at = offset + before;
        if (!gz && fseeko(f, off_t(at), SEEK_SET) != 0) {
            std::fclose(f);
            throw IoError(file + ": cannot seek to byte " + std::to_string(at) + " (vox_offset " +
                          std::to_string(offset) + ", then " + std::to_string(mVolume) +
                          " volumes)");
        }
        // Its messages name the volume chosen ("FILE (time point 4 of 5): the data end ...").
        mStream = std::make_unique<detail::VoxelStream>(
            f, gz, file + mChosen, detail::VoxelStream::Layout{slice * mDims.z, slice, 0});
        if (gz) mStream->skip(at);
        mSwap = detail::sampleSize(mType) > 1 && mImage->byteorder != nifti_short_order();
    }

    std::string mPath;
    VolumeChoice mChoice;
    std::string mChosen;        ///< for description(): " (time point 2 of 5)", as chosen
    std::uint64_t mVolume = 0;  ///< the chosen volume's place among the file's volumes
    nifti_image* mImage = nullptr;
    std::unique_ptr<detail::VoxelStream> mStream;
    std::vector<std::uint8_t> mBuf;
    bool mSwap = false;
    Dims mDims;
    SampleType mType = SampleType::U8;
    std::array<double, 3> mPixdim{};  ///< pixdim[1..3] as the header holds them
    int mDimCount = 3;                ///< dim[0]
    bool mSingle = false;             ///< a .nii (.nii.gz), not a .hdr/.img pair
    std::vector<SourceWarning> mWarnings;
    std::array<double, 3> mSpacing{1, 1, 1};
    Orientation mOrientation;
    double mSlope = 1, mIntercept = 0;
    ConversionLoss mLoss;
    bool mScaled = false;
};

}  // namespace

std::unique_ptr<SliceSource> openNiftiSource(const std::string& path, const VolumeChoice& choice)
{
    return std::make_unique<NiftiSource>(path, choice);
}

}  // namespace brickcast
