// SPDX-License-Identifier: MIT
// TIFF stacks via libtiff: a multi-page file (one directory per slice) or a folder whose
// .tif/.tiff files, sorted by name, are the slices. Every page must have the size and sample
// format of the first; one sample per pixel, strips (not tiles). Slices are read one at a time.
#include "bricking/source_common.h"
#include "bricking/slice_source.h"

#include "core/error.h"

#include <tiffio.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

namespace brickcast {

namespace {

using detail::SampleType;

struct PageFormat {
    std::uint32_t width = 0, height = 0;
    SampleType type = SampleType::U8;
};

void quietTiff(const char*, const char*, va_list) {}

PageFormat pageFormat(TIFF* tif, const std::string& where)
{
    PageFormat f;
    std::uint16_t bits = 0, format = SAMPLEFORMAT_UINT, spp = 1;
    TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &f.width);
    TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &f.height);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bits);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &format);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    if (spp != 1) throw FormatError(where + ": expected one sample per pixel, got " + std::to_string(spp));
    if (TIFFIsTiled(tif)) throw FormatError(where + ": tiled TIFF pages are not supported (expected strips)");
    if (format == SAMPLEFORMAT_UINT && bits == 8) f.type = SampleType::U8;
    else if (format == SAMPLEFORMAT_INT && bits == 8) f.type = SampleType::I8;
    else if (format == SAMPLEFORMAT_UINT && bits == 16) f.type = SampleType::U16;
    else if (format == SAMPLEFORMAT_INT && bits == 16) f.type = SampleType::I16;
    else if (format == SAMPLEFORMAT_UINT && bits == 32) f.type = SampleType::U32;
    else if (format == SAMPLEFORMAT_INT && bits == 32) f.type = SampleType::I32;
    else if (format == SAMPLEFORMAT_IEEEFP && bits == 32) f.type = SampleType::F32;
    else if (format == SAMPLEFORMAT_IEEEFP && bits == 64) f.type = SampleType::F64;
    else
        throw FormatError(where + ": unsupported TIFF samples (" + std::to_string(bits) + "-bit, format " +
                          std::to_string(format) + ")");
    if (f.width == 0 || f.height == 0) throw FormatError(where + ": page has no pixels");
    return f;
}

class TiffSource final : public SliceSource {
public:
    explicit TiffSource(const std::string& path) : mPath(path)
    {
        TIFFSetWarningHandler(quietTiff);
        TIFFSetErrorHandler(quietTiff);
        namespace fs = std::filesystem;
        if (fs::is_directory(path)) {
            for (const auto& e : fs::directory_iterator(path)) {
                std::string ext = e.path().extension().string();
                std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
                if (ext == ".tif" || ext == ".tiff") mFiles.push_back(e.path().string());
            }
            // In the order of the numbers in their names (slice2 before slice10), as slices are
            // numbered; strverscmp compares runs of digits by value.
            std::sort(mFiles.begin(), mFiles.end(), [](const std::string& a, const std::string& b) {
                return strverscmp(a.c_str(), b.c_str()) < 0;
            });
            if (mFiles.empty()) throw FormatError(path + ": folder holds no .tif or .tiff slices");
            for (std::size_t i = 0; i < mFiles.size(); ++i)
                check(open(mFiles[i]).get(), mFiles[i], i);
            mDims.z = mFiles.size();
        } else {
            mMulti = open(path);
            std::size_t pages = 0;
            do {
                check(mMulti.get(), path + " page " + std::to_string(pages), pages);
                ++pages;
            } while (TIFFReadDirectory(mMulti.get()));
            mDims.z = pages;
            TIFFSetDirectory(mMulti.get(), 0);
        }
        mDims.x = mFormat.width;
        mDims.y = mFormat.height;
        checkedVoxelCount(mDims, detail::sampleSize(mFormat.type), path);
    }
    Dims dims() const override { return mDims; }
    ValueType type() const override { return detail::storeType(mFormat.type); }
    std::string description() const override { return "tiff " + mPath; }
    ConversionLoss loss() const override { return mLoss; }

    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        for (std::size_t z = z0; z < z0 + count; ++z) {
            TiffPtr slice;  // a folder's slice, closed when read
            std::string where = mMulti ? mPath + " page " + std::to_string(z) : mFiles[z];
            if (mMulti)
                TIFFSetDirectory(mMulti.get(), tdir_t(z));
            else
                slice = open(mFiles[z]);
            TIFF* tif = mMulti ? mMulti.get() : slice.get();
            mRow.resize(std::size_t(TIFFScanlineSize(tif)));
            for (std::uint32_t y = 0; y < mFormat.height; ++y) {
                if (TIFFReadScanline(tif, mRow.data(), y, 0) < 0)
                    throw FormatError(where + ": cannot read row " + std::to_string(y));
                detail::toFloat(mFormat.type, false, mRow.data(), mDims.x,
                                out + ((z - z0) * mDims.y + y) * mDims.x, mLoss);
            }
        }
    }

private:
    /// Closes a TIFF handle however its owner is left (a throw from a constructor included).
    struct TiffCloser {
        void operator()(TIFF* tif) const { TIFFClose(tif); }
    };
    using TiffPtr = std::unique_ptr<TIFF, TiffCloser>;

    static TiffPtr open(const std::string& file)
    {
        TiffPtr tif(TIFFOpen(file.c_str(), "r"));
        if (!tif) throw IoError(file + ": cannot open TIFF");
        return tif;
    }

    void check(TIFF* tif, const std::string& where, std::size_t index)
    {
        const PageFormat f = pageFormat(tif, where);
        if (index == 0) {
            mFormat = f;
        } else if (f.width != mFormat.width || f.height != mFormat.height || f.type != mFormat.type) {
            throw FormatError(where + ": page is " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                              " but the first is " + std::to_string(mFormat.width) + "x" +
                              std::to_string(mFormat.height) + (f.type != mFormat.type ? " (and its sample type differs)" : ""));
        }
    }

    std::string mPath;
    std::vector<std::string> mFiles;
    TiffPtr mMulti;  ///< a multi-page file, open for the source's life
    PageFormat mFormat;
    ConversionLoss mLoss;
    Dims mDims;
    std::vector<std::uint8_t> mRow;
};

}  // namespace

std::unique_ptr<SliceSource> openTiffSource(const std::string& path)
{
    return std::make_unique<TiffSource>(path);
}

}  // namespace brickcast
