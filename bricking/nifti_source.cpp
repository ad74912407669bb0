// SPDX-License-Identifier: MIT
// NIfTI-1 and NIfTI-2 (.nii, .nii.gz, .hdr/.img) via nifti2_io: the header is read alone and
// slabs are read with nifti_read_subregion_image, so the volume is never held whole. A scaling
// slope/intercept, when present, is applied (the store is then f32).
#include "bricking/source_common.h"
#include "bricking/slice_source.h"

#include "core/error.h"

#include <nifti/nifti2_io.h>

#include <cmath>
#include <cstdlib>

namespace brickcast {

namespace {

using detail::SampleType;

class NiftiSource final : public SliceSource {
public:
    explicit NiftiSource(const std::string& path) : mPath(path)
    {
        nifti_set_debug_level(0);
        mImage = nifti_image_read(path.c_str(), 0);
        if (!mImage) throw FormatError(path + ": not a readable NIfTI file");
        try {
            parse();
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
    std::string description() const override { return "nifti " + mPath; }

    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        int64_t start[7] = {0, 0, int64_t(z0), 0, 0, 0, 0};
        int64_t size[7] = {int64_t(mDims.x), int64_t(mDims.y), int64_t(count), 1, 1, 1, 1};
        void* data = nullptr;
        int64_t got = nifti_read_subregion_image(mImage, start, size, &data);
        const std::size_t n = mDims.x * mDims.y * count;
        if (got != int64_t(n * detail::sampleSize(mType))) {
            std::free(data);
            throw FormatError(mPath + ": data ends early at slice " + std::to_string(z0) + " (read " +
                              std::to_string(got) + " of " + std::to_string(n * detail::sampleSize(mType)) + " bytes)");
        }
        // nifti_read_subregion_image already swaps to the machine's byte order.
        detail::toFloat(mType, false, static_cast<std::uint8_t*>(data), n, out);
        std::free(data);
        if (mScaled)
            for (std::size_t i = 0; i < n; ++i) out[i] = float(mSlope * out[i] + mIntercept);
    }

private:
    void parse()
    {
        switch (mImage->datatype) {
        case DT_UINT8: mType = SampleType::U8; break;
        case DT_INT8: mType = SampleType::I8; break;
        case DT_UINT16: mType = SampleType::U16; break;
        case DT_INT16: mType = SampleType::I16; break;
        case DT_UINT32: mType = SampleType::U32; break;
        case DT_INT32: mType = SampleType::I32; break;
        case DT_FLOAT32: mType = SampleType::F32; break;
        case DT_FLOAT64: mType = SampleType::F64; break;
        default:
            throw FormatError(mPath + ": unsupported NIfTI datatype " + nifti_datatype_string(mImage->datatype) +
                              " (expected an 8/16/32-bit integer, FLOAT32 or FLOAT64 scalar)");
        }
        if (mImage->nt > 1 || mImage->nu > 1 || mImage->nv > 1 || mImage->nw > 1)
            throw FormatError(mPath + ": expected a single 3D volume, got " + std::to_string(mImage->ndim) + " dimensions");
        mDims = {std::size_t(std::max<int64_t>(1, mImage->nx)), std::size_t(std::max<int64_t>(1, mImage->ny)),
                 std::size_t(std::max<int64_t>(1, mImage->nz))};
        checkedVoxelCount(mDims, detail::sampleSize(mType), mPath);
        // pixdim's sign carries no meaning (qfac is pixdim[0]); its magnitude is the spacing.
        double d[3] = {mImage->dx, mImage->dy, mImage->dz};
        for (int a = 0; a < 3; ++a)
            mSpacing[std::size_t(a)] = std::isfinite(d[a]) && d[a] != 0 ? std::fabs(d[a]) : 1.0;
        mSlope = mImage->scl_slope;
        mIntercept = mImage->scl_inter;
        mScaled = std::isfinite(mSlope) && mSlope != 0 && (mSlope != 1 || mIntercept != 0);
        // sform when set, else qform (both map indices to RAS millimetres): each column of the
        // 3x3 part is an axis times its spacing, so the columns' lengths are the spacing the
        // transform states (for the qform, |pixdim|; an sform may state its own).
        const nifti_dmat44& m = mImage->sform_code > 0 ? mImage->sto_xyz : mImage->qto_xyz;
        if (mImage->sform_code > 0 || mImage->qform_code > 0) {
            for (int c = 0; c < 3; ++c) {
                double len = std::sqrt(m.m[0][c] * m.m[0][c] + m.m[1][c] * m.m[1][c] + m.m[2][c] * m.m[2][c]);
                const bool usable = len > 0 && std::isfinite(len);
                if (usable) mSpacing[std::size_t(c)] = len;
                for (int r = 0; r < 3; ++r)
                    mOrientation.axes[std::size_t(r * 3 + c)] =
                        usable ? m.m[r][c] / len : (r == c ? 1 : 0);
            }
            for (int r = 0; r < 3; ++r) mOrientation.origin[std::size_t(r)] = m.m[r][3];
        }
    }

    std::string mPath;
    nifti_image* mImage = nullptr;
    Dims mDims;
    SampleType mType = SampleType::U8;
    std::array<double, 3> mSpacing{1, 1, 1};
    Orientation mOrientation;
    double mSlope = 1, mIntercept = 0;
    bool mScaled = false;
};

}  // namespace

std::unique_ptr<SliceSource> openNiftiSource(const std::string& path)
{
    return std::make_unique<NiftiSource>(path);
}

}  // namespace brickcast
