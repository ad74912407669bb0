// SPDX-License-Identifier: MIT
// TIFF stacks via libtiff: a multi-page file (one directory per slice) or a folder whose
// .tif/.tiff files, in the order of the numbers in their names, are the slices. Every page must
// have the size, sample format and samples a pixel of the first, in strips or tiles. Of pixels of
// several samples (RGB), the one the chosen channel names is read. Slices are read one at a
// time, whole or (for a conversion in bands) some of their rows.
#include "sources/source_common.h"
#include "sources/slice_source.h"
#include "sources/tiff_stack.h"

#include "core/error.h"

#include <tiffio.h>

#include <sys/resource.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

namespace brickcast {

namespace {

using detail::imageJFields;
using detail::kOmeNamespace;
using detail::lowered;
using detail::metresPer;
using detail::OmeImage;
using detail::OmeInfo;
using detail::orderSlices;
using detail::parseOme;
using detail::SampleType;
using detail::wholeTextNumber;

/// The page of each slice of a multi-page file (of a stack ImageJ wrote in one directory, the
/// image): first + stride * z, or listed (an OME-TIFF's TiffData place planes on any page).
struct SliceMap {
    std::uint64_t slices = 0, first = 0, stride = 1;
    std::vector<std::uint64_t> listed;  ///< where not empty, the page of each slice
    /// Where not empty, the file of each slice: 0 this one, k the other file k of its OME set.
    std::vector<std::uint32_t> file;
    std::uint64_t operator[](std::uint64_t z) const
    {
        return listed.empty() ? first + stride * z : listed[z];
    }
    std::uint32_t fileOf(std::uint64_t z) const { return file.empty() ? 0 : file[z]; }
};

struct PageFormat {
    std::uint32_t width = 0, height = 0;
    SampleType type = SampleType::U8;
    std::uint16_t compression = COMPRESSION_NONE;
    std::uint32_t rowsPerStrip = 0;
    std::uint32_t tileHeight = 0;  ///< rows of a tile; 0 for pages in strips
    std::uint16_t samples = 1;     ///< a pixel's (RGB: 3)
    bool separate = false;         ///< each sample in a plane of its own (PlanarConfiguration 2)
};

/// The samples a pixel of the page @p tif is at.
std::uint16_t samplesOf(TIFF* tif)
{
    std::uint16_t spp = 1;
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    return spp;
}

/// Has libtiff give the page @p tif is at as RGB where it is JPEG-compressed YCbCr (whose chroma
/// JPEG subsamples): a setting of the page, so made each time a page is entered.
void asRgb(TIFF* tif)
{
    std::uint16_t photometric = 0, compression = COMPRESSION_NONE;
    TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photometric);
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
    if (photometric == PHOTOMETRIC_YCBCR && compression == COMPRESSION_JPEG)
        TIFFSetField(tif, TIFFTAG_JPEGCOLORMODE, JPEGCOLORMODE_RGB);
}

void quietTiff(const char*, const char*, va_list) {}

/// The most bytes a row or a tile of a page may hold (256 MiB: a row of 22 million RGB pixels
/// of 32-bit samples).
constexpr std::uint64_t kUnitBytes = std::uint64_t(1) << 28;

/// How many times its stored bytes a strip or tile compressed with @p compression decodes to at
/// most: once for uncompressed data, and the formats' own bounds for PackBits (a run of 128
/// bytes from 2), Deflate (1032:1, zlib's figure) and LZW (a code of at least 9 bits stands for
/// at most 4096 bytes); 0, no bound, for the others.
std::uint64_t mostExpansion(std::uint16_t compression)
{
    switch (compression) {
        case COMPRESSION_NONE:
            return 1;
        case COMPRESSION_PACKBITS:
            return 64;
        case COMPRESSION_ADOBE_DEFLATE:
        case COMPRESSION_DEFLATE:
            return 1032;
        case COMPRESSION_LZW:
            return 4096 * 8 / 9;
        default:
            return 0;
    }
}

/// Refuses strip or tile @p index (@p what) of @p tif before a buffer is made for the @p decoded
/// bytes it must hold, where it cannot be read: a few header bytes that claim a tile of hundreds
/// of megabytes. Its offset and byte count must be readable and its bytes in the file (as far
/// as the file reaches: libtiff cuts a count that runs past it), and, where its compression has
/// a known bound, able to decode to it; a compression this libtiff cannot decode is refused.
void checkStored(TIFF* tif, const std::string& where, const char* what, std::uint32_t index,
                 std::uint64_t decoded)
{
    std::uint16_t compression = COMPRESSION_NONE;
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
    const std::string unit = where + ": " + what + " " + std::to_string(index);
    if (!TIFFIsCODECConfigured(compression))
        throw FormatError(where + ": compression " + std::to_string(compression) +
                          ", which this libtiff cannot decode");
    int error = 0, offsetError = 0;
    const std::uint64_t stored = TIFFGetStrileByteCountWithErr(tif, index, &error);
    const std::uint64_t offset = TIFFGetStrileOffsetWithErr(tif, index, &offsetError);
    if (error || offsetError)
        throw FormatError(unit + ": its " + (offsetError ? "offset" : "byte count") +
                          " cannot be read (the file's table of them is damaged)");
    if (stored == 0) throw FormatError(unit + " has no stored bytes");
    std::uint64_t inFile = stored;
    struct stat st {};
    if (::fstat(TIFFFileno(tif), &st) == 0) {
        const std::uint64_t size = std::uint64_t(st.st_size);
        if (offset >= size)
            throw FormatError(unit + " starts at byte " + std::to_string(offset) +
                              ", beyond the file's " + std::to_string(size));
        inFile = std::min(stored, size - offset);
    }
    const std::uint64_t ratio = mostExpansion(compression);
    const std::uint64_t slack = compression == COMPRESSION_NONE ? 0 : 4096;  // a last run or code
    if (ratio == 0 || inFile * ratio + slack >= decoded) return;
    throw FormatError(
        unit + " has " + std::to_string(inFile) + " stored bytes in the file, too few for the " +
        std::to_string(decoded) + " bytes it holds" +
        (ratio == 1 ? std::string(" uncompressed")
                    : " (its compression, " + std::to_string(compression) +
                          ", expands them at most " + std::to_string(ratio) + " times)"));
}

/// Where the directory after the one at @p offset of @p tif (file @p path) lies, as the file
/// says (0: there is none); libtiff stops at one it cannot read, or has read before, and says
/// nothing of it.
std::uint64_t nextDirectory(TIFF* tif, const std::string& path, std::uint64_t offset)
{
    std::ifstream in(path, std::ios::binary);
    const bool big = TIFFIsBigTIFF(tif) != 0, bigEndian = TIFFIsBigEndian(tif) != 0;
    auto read = [&](std::uint64_t at, int bytes) -> std::uint64_t {
        unsigned char b[8] = {};
        in.seekg(std::streamoff(at));
        if (!in.read(reinterpret_cast<char*>(b), bytes)) return 0;
        std::uint64_t v = 0;
        for (int i = 0; i < bytes; ++i)
            v |= std::uint64_t(b[bigEndian ? bytes - 1 - i : i]) << (8 * i);
        return v;
    };
    const std::uint64_t entries = read(offset, big ? 8 : 2);
    return read(offset + (big ? 8 : 2) + entries * (big ? 20 : 12), big ? 8 : 4);
}

/// The first page's ImageDescription, or nullptr.
const char* descriptionOf(TIFF* tif)
{
    const char* text = nullptr;
    return TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &text) ? text : nullptr;
}

/// Refuses tiles of no size, or larger than both the page rounded up to TIFF's multiple of 16
/// and 4096 (writers tile small pages with their usual 256 or 512; libtiff takes any size, and a
/// few bytes of header could ask for gigabytes of tile buffer).
void checkTileSize(std::uint64_t tw, std::uint64_t th, std::uint64_t width, std::uint64_t height,
                   const std::string& where)
{
    auto bound = [](std::uint64_t v) { return std::max<std::uint64_t>((v + 15) / 16 * 16, 4096); };
    if (tw == 0 || th == 0 || tw > bound(width) || th > bound(height))
        throw FormatError(where + ": tiles of " + std::to_string(tw) + "x" + std::to_string(th) +
                          " on a page of " + std::to_string(width) + "x" + std::to_string(height) +
                          " (expected tiles of at least 1x1, and no larger than 4096 or the page "
                          "rounded up to a multiple of 16)");
}

PageFormat pageFormat(TIFF* tif, const std::string& where)
{
    PageFormat f;
    std::uint16_t bits = 0, format = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG;
    TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &f.width);
    TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &f.height);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bits);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &format);
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &f.compression);
    TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &f.rowsPerStrip);
    TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &planar);
    f.samples = samplesOf(tif);
    f.separate = planar == PLANARCONFIG_SEPARATE && f.samples > 1;
    // YCbCr of subsampled chroma (other than JPEG's, which asRgb has libtiff give as RGB) packs
    // the samples of several pixels together.
    std::uint16_t photometric = 0, subX = 1, subY = 1;
    TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photometric);
    if (photometric == PHOTOMETRIC_YCBCR && f.compression != COMPRESSION_JPEG &&
        TIFFGetFieldDefaulted(tif, TIFFTAG_YCBCRSUBSAMPLING, &subX, &subY) &&
        (subX != 1 || subY != 1))
        throw FormatError(where + ": YCbCr pixels with chroma subsampled " + std::to_string(subX) +
                          "x" + std::to_string(subY) +
                          " (expected full-resolution samples, or JPEG compression)");
    // libtiff gives YCbCr as RGB only where a pixel's samples are together.
    if (photometric == PHOTOMETRIC_YCBCR && f.compression == COMPRESSION_JPEG && f.separate)
        throw FormatError(where +
                          ": JPEG YCbCr in planes of its own (expected its samples "
                          "together, which libtiff converts to RGB)");
    if (TIFFIsTiled(tif)) {
        std::uint32_t tileWidth = 0;
        TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tileWidth);
        TIFFGetField(tif, TIFFTAG_TILELENGTH, &f.tileHeight);
        checkTileSize(tileWidth, f.tileHeight, f.width, f.height, where);
    }
    // A row, or a tile, is read whole into memory: a few header bytes (many samples a pixel)
    // could ask for gigabytes. (A page may be one tile: 16384^2 of 32-bit samples is 1 GiB.)
    const bool tiled = TIFFIsTiled(tif) != 0;
    const std::uint64_t unit =
        tiled ? std::uint64_t(TIFFTileSize64(tif)) : std::uint64_t(TIFFScanlineSize64(tif));
    const std::uint64_t most = tiled ? 4 * kUnitBytes : kUnitBytes;
    if (unit > most)
        throw FormatError(where + ": " + (tiled ? "a tile" : "a row") + " of " +
                          std::to_string(unit) + " bytes (" + detail::counted(f.samples, "sample") +
                          " a pixel; expected at most " + std::to_string(most) + ")");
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
    TiffSource(const std::string& path, const VolumeChoice& planes) : mPath(path), mPlanes(planes)
    {
        TIFFSetWarningHandler(quietTiff);
        TIFFSetErrorHandler(quietTiff);
        namespace fs = std::filesystem;
        if (fs::is_directory(path)) {
            // Hidden files are no slices (macOS writes "._name.tif" beside each file it copies).
            std::vector<std::string> names;
            for (const auto& e : fs::directory_iterator(path)) {
                const std::string name = e.path().filename().string();
                const std::string ext = lowered(e.path().extension().string());
                if ((ext == ".tif" || ext == ".tiff") && name[0] != '.') names.push_back(name);
            }
            if (names.empty()) throw FormatError(path + ": folder holds no .tif or .tiff slices");
            mFiles = orderSlices(path, names, mWarnings);
            for (std::size_t i = 0; i < mFiles.size(); ++i) {
                TiffPtr slice = open(mFiles[i]);
                check(slice.get(), mFiles[i], i);
                // A folder holds one slice a file: the later pages of a stack would be lost,
                // and so would the images of a stack ImageJ wrote with one directory.
                const auto ij = imageJFields(descriptionOf(slice.get()));
                const auto images = ij.find("images");
                const bool stack = TIFFReadDirectory(slice.get());
                if (stack ||
                    (images != ij.end() && std::strtod(images->second.c_str(), nullptr) > 1))
                    throw FormatError(mFiles[i] +
                                      (stack
                                           ? ": holds more than one page"
                                           : ": an ImageJ stack of " + images->second + " images") +
                                      ", but a folder of TIFF slices takes one page a file "
                                      "(convert each stack file on its own)");
            }
            // Of slices of several samples a pixel (RGB), a channel is one of them.
            if (planes.series || planes.frame ||
                (planes.channel.value_or(0) > 0 && mFormat.samples == 1))
                throw ValueError(path +
                                 ": is a folder of TIFF slices, one a file; a series, channel or "
                                 "frame is chosen in one TIFF file (--series, --channel, "
                                 "--frame), and a channel also among the samples of a pixel of "
                                 "slices of several (RGB)");
            mSamples = mFormat.samples;
            mDims.z = mFiles.size();
            applyDescription(open(mFiles[0]).get(), mFiles[0], mFiles.size(), true);
            // (a folder's slices are its files)
        } else {
            // Where each page's directory lies, so that a page is read from there: libtiff finds
            // page k by walking the k directories before it.
            mMulti = open(path);
            mDirectories = directoriesOf(mMulti.get(), path);
            const std::size_t pages = mDirectories.size();
            mSamples = samplesOf(page(0));
            mPages = applyDescription(mMulti.get(), path, pages, false);
            // The pages of the slices must match the first (those of other series, channels
            // or frames may differ).
            if (!mContiguous)
                for (std::uint64_t z = 0; z < mPages.slices; ++z)
                    check(page(mPages[z], mPages.fileOf(z)), pageName(z), z);
            // The XML's size of a plane is said where the pages (of another file of its set,
            // it may be) differ from it; the pages' is taken, as they hold the data.
            if (mOmeSize[0] && mOmeSize[1] &&
                (mFormat.width != mOmeSize[0] || mFormat.height != mOmeSize[1]))
                mWarnings.push_back({pageName(0) + ": is " + std::to_string(mFormat.width) + "x" +
                                     std::to_string(mFormat.height) +
                                     ", but its OME-XML gives SizeX " +
                                     std::to_string(mOmeSize[0]) + " and SizeY " +
                                     std::to_string(mOmeSize[1]) + "; the pages' size is taken"});
            // The channel was chosen for pixels of mSamples samples.
            if (mFormat.samples != mSamples)
                throw FormatError(pageName(0) + ": holds " +
                                  detail::counted(mFormat.samples, "sample") + " a pixel, where " +
                                  mSamplesFrom + " gives " + std::to_string(mSamples));
            mDims.z = std::size_t(mPages.slices);
        }
        if (!mChosen.empty()) mChosen += ")";
        mDims.x = mFormat.width;
        mDims.y = mFormat.height;
        checkedVoxelCount(mDims, detail::sampleSize(mFormat.type), path);
    }
    Dims dims() const override { return mDims; }
    ValueType type() const override
    {
        return mScaled ? ValueType::F32 : detail::storeType(mFormat.type);
    }
    std::array<double, 3> spacing() const override { return mSpacing; }
    std::string description() const override
    {
        return "tiff " + mPath + mChosen +
               (mOthers.empty()
                    ? ""
                    : " and " + detail::counted(mOthers.size(), "other file") + " of its set");
    }
    ConversionLoss loss() const override { return mLoss; }
    std::vector<SourceWarning> warnings() const override { return mWarnings; }

    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        readRows(z0, count, 0, mDims.y, out);
    }

    /// Rows of a page are read on their own where the page is uncompressed in strips (libtiff
    /// seeks to a row), or in strips or tiles of at most 16 rows (each strip or row of tiles a
    /// band touches is decoded); only for samples that are exact floats (a band's apron rows are
    /// read twice, so no loss may be counted twice). Judged by the first page; any page reads its
    /// rows either way.
    bool readsRows() const override
    {
        if ((mScaled && !exactScaling()) || !detail::exactInFloat(mFormat.type)) return false;
        if (mContiguous) return mContiguous->seekable();
        if (mFormat.tileHeight > 0) return mFormat.tileHeight <= 16;
        return mFormat.compression == COMPRESSION_NONE || mFormat.rowsPerStrip <= 16;
    }

    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        const detail::Scaling* scaling = mScaled ? &mScaling : nullptr;
        if (mContiguous) {
            const std::size_t n = mDims.x * (y1 - y0), pixel = mFormat.samples * sampleBytes();
            mRow.resize(n * pixel);
            for (std::size_t k = 0; k < count; ++k) {
                mContiguous->readAt((mPages[z0 + k] * mDims.y + y0) * mDims.x * pixel, mRow.data(),
                                    mRow.size());
                detail::toFloat(mFormat.type, mSwap, chosen(mRow.data(), n), n, out + k * n, mLoss,
                                scaling);
            }
            return;
        }
        for (std::size_t z = z0; z < z0 + count; ++z) {
            TiffPtr slice;  // a folder's slice, closed when read
            std::string where = mMulti ? pageName(z) : mFiles[z];
            if (!mMulti) slice = open(mFiles[z]);
            TIFF* tif = mMulti ? page(mPages[z], mPages.fileOf(z)) : slice.get();
            float* page = out + (z - z0) * (y1 - y0) * mDims.x;
            if (TIFFIsTiled(tif)) {
                readTiledRows(tif, where, y0, y1, page, scaling);
                continue;
            }
            std::uint16_t compression = COMPRESSION_NONE;
            TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
            const std::uint16_t plane = chosenPlane();
            if (compression == COMPRESSION_NONE || (y0 == 0 && y1 == mDims.y)) {
                mRow.resize(std::size_t(TIFFScanlineSize(tif)));
                for (std::size_t y = y0; y < y1; ++y) {
                    if (TIFFReadScanline(tif, mRow.data(), std::uint32_t(y), plane) < 0)
                        throw FormatError(where + ": cannot read row " + std::to_string(y));
                    detail::toFloat(mFormat.type, false, chosen(mRow.data(), mDims.x), mDims.x,
                                    page + (y - y0) * mDims.x, mLoss, scaling);
                }
                continue;
            }
            // Compressed: libtiff cannot start a strip's decoding mid-strip, so whole strips.
            std::uint32_t rps = 0;
            TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &rps);
            rps = std::max<std::uint32_t>(1, std::min<std::uint32_t>(rps, mFormat.height));
            const std::size_t row = std::size_t(TIFFScanlineSize(tif));
            if (std::uint64_t(rps) * row > 4 * kUnitBytes)
                throw FormatError(where + ": strips of " + std::to_string(rps) + " rows of " +
                                  std::to_string(row) +
                                  " bytes, decoded whole for a band of "
                                  "its rows (expected at most " +
                                  std::to_string(4 * kUnitBytes) + " bytes a strip)");
            const std::size_t firstRows = std::min<std::size_t>(rps, mDims.y - y0 / rps * rps);
            checkStored(tif, where, "strip",
                        TIFFComputeStrip(tif, std::uint32_t(y0 / rps * rps), plane),
                        std::uint64_t(firstRows) * row);
            mRow.resize(std::size_t(rps) * row);
            for (std::size_t first = y0 / rps * rps; first < y1; first += rps) {
                const std::size_t rows = std::min<std::size_t>(rps, mDims.y - first);
                const tstrip_t strip = TIFFComputeStrip(tif, std::uint32_t(first), plane);
                if (TIFFReadEncodedStrip(tif, strip, mRow.data(), tmsize_t(rows * row)) < 0)
                    throw FormatError(where + ": cannot read rows " + std::to_string(first) +
                                      " to " + std::to_string(first + rows - 1));
                for (std::size_t y = std::max(first, y0); y < std::min(first + rows, y1); ++y)
                    detail::toFloat(mFormat.type, false,
                                    chosen(mRow.data() + (y - first) * row, mDims.x), mDims.x,
                                    page + (y - y0) * mDims.x, mLoss, scaling);
            }
        }
    }

private:
    /// Whether the calibration maps every 8- or 16-bit sample to a float exactly (ImageJ's
    /// signed 16-bit: c0 = -32768, c1 = 1), so that a band's rows read twice count no loss.
    bool exactScaling() const
    {
        const double c0 = mScaling.intercept, c1 = mScaling.slope;
        return detail::sampleSize(mFormat.type) <= 2 && c0 == std::floor(c0) &&
               c1 == std::floor(c1) && std::fabs(c0) + std::fabs(c1) * 65535 < 16777216;
    }

    /// Rows [y0, y1) of a tiled page into @p page: each tile of the rows of tiles they touch is
    /// decoded whole (libtiff decodes a tile at once), one at a time, and its part of the rows
    /// put in place. pageFormat bounds a tile (by the page, or 4096 a side).
    void readTiledRows(TIFF* tif, const std::string& where, std::size_t y0, std::size_t y1,
                       float* page, const detail::Scaling* scaling)
    {
        std::uint32_t tileWidth = 0, tileHeight = 0;
        TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tileWidth);
        TIFFGetField(tif, TIFFTAG_TILELENGTH, &tileHeight);
        // A pixel's samples together, or (separate planes) only the chosen one's in its tiles.
        const std::size_t size = (mFormat.separate ? 1 : mFormat.samples) * sampleBytes();
        const std::size_t width = mDims.x, tw = tileWidth, th = tileHeight;
        const std::uint16_t plane = chosenPlane();
        checkTileSize(tw, th, mFormat.width, mFormat.height, where);
        std::size_t cells = 0, tileBytes = 0;
        if (__builtin_mul_overflow(tw, th, &cells) ||
            __builtin_mul_overflow(cells, size, &tileBytes) ||
            TIFFTileSize(tif) != tmsize_t(tileBytes))
            throw FormatError(where + ": tiles of " + std::to_string(tw) + "x" +
                              std::to_string(th) + " of " + std::to_string(TIFFTileSize(tif)) +
                              " bytes (expected " + std::to_string(tileBytes) + ")");
        checkStored(tif, where, "tile",
                    TIFFComputeTile(tif, 0, std::uint32_t(y0 / th * th), 0, plane), tileBytes);
        mTiles.resize(tileBytes);
        for (std::size_t top = y0 / th * th; top < y1; top += th)
            for (std::size_t left = 0; left < width; left += tw) {
                if (TIFFReadTile(tif, mTiles.data(), std::uint32_t(left), std::uint32_t(top), 0,
                                 plane) < 0)
                    throw FormatError(where + ": cannot read the tile at x " +
                                      std::to_string(left) + ", y " + std::to_string(top));
                const std::size_t n = std::min(tw, width - left);
                for (std::size_t y = std::max(top, y0); y < std::min(top + th, y1); ++y)
                    detail::toFloat(mFormat.type, false,
                                    chosen(mTiles.data() + (y - top) * tw * size, n), n,
                                    page + (y - y0) * width + left, mLoss, scaling);
            }
    }

    std::size_t sampleBytes() const { return detail::sampleSize(mFormat.type); }

    /// The plane libtiff reads a page's rows, strips or tiles from: the chosen sample's where
    /// each sample has a plane of its own, else the one plane.
    std::uint16_t chosenPlane() const { return mFormat.separate ? std::uint16_t(mSample) : 0; }

    /// The chosen sample of each of @p n pixels from @p pixels: @p pixels itself where a pixel
    /// is one sample (or a plane holds one sample of each), else copied out, one after another.
    std::uint8_t* chosen(std::uint8_t* pixels, std::size_t n)
    {
        if (mFormat.samples == 1 || mFormat.separate) return pixels;
        const std::size_t size = sampleBytes(), stride = size * mFormat.samples;
        mPicked.resize(n * size);
        const std::uint8_t* from = pixels + mSample * size;
        for (std::size_t i = 0; i < n; ++i)
            std::memcpy(mPicked.data() + i * size, from + i * stride, size);
        return mPicked.data();
    }

    /// Closes a TIFF handle however its owner is left (a throw from a constructor included).
    struct TiffCloser {
        void operator()(TIFF* tif) const { TIFFClose(tif); }
    };
    using TiffPtr = std::unique_ptr<TIFF, TiffCloser>;

    /// Where each page's directory of @p tif (file @p path) lies, so that a page is read from
    /// there (libtiff finds page k by walking the k directories before it). libtiff ends the
    /// pages where a directory cannot be read, or one repeats: said.
    std::vector<std::uint64_t> directoriesOf(TIFF* tif, const std::string& path)
    {
        std::vector<std::uint64_t> directories;
        do directories.push_back(TIFFCurrentDirOffset(tif));
        while (TIFFReadDirectory(tif));
        if (nextDirectory(tif, path, directories.back()) != 0)
            mWarnings.push_back({path + ": the directory after page " +
                                 std::to_string(directories.size() - 1) +
                                 " cannot be read (or is one read before); the file is taken to "
                                 "end with that page"});
        return directories;
    }

    /// The multi-page file (@p file 0), or the other file @p file of its OME set, at page @p p.
    /// @throw FormatError where that directory cannot be read or is beyond the file's pages.
    TIFF* page(std::uint64_t p, std::uint32_t file = 0)
    {
        TIFF* tif = mMulti.get();
        const std::vector<std::uint64_t>* directories = &mDirectories;
        const std::string* path = &mPath;
        if (file > 0) {
            OtherFile& o = other(file);
            tif = o.tif.get();
            directories = &o.directories;
            path = &o.path;
            if (p >= directories->size())
                throw FormatError(o.path + " page " + std::to_string(p) + ": is beyond its " +
                                  detail::counted(directories->size(), "page") +
                                  " (the OME-XML of " + mPath + " places a plane there)");
        }
        if (p >= directories->size() || !TIFFSetSubDirectory(tif, (*directories)[p]))
            throw FormatError(*path + " page " + std::to_string(p) + ": cannot be read");
        asRgb(tif);
        return tif;
    }

    /// "FILE page P" of slice @p z of a multi-page file (FILE: this one or the other of its set
    /// that holds it).
    std::string pageName(std::uint64_t z) const
    {
        const std::uint32_t file = mPages.fileOf(z);
        return (file ? mOthers[file - 1].path : mPath) + " page " + std::to_string(mPages[z]);
    }

    /// A file of a multi-file OME-TIFF set that holds chosen planes.
    struct OtherFile {
        std::string path;  ///< beside mPath
        std::string uuid;  ///< the UUID the TiffData give it ("" where none)
        TiffPtr tif;       ///< open while planes are read from it (see other())
        std::vector<std::uint64_t> directories;  ///< found the first time it is opened
        std::uint64_t used = 0;                  ///< when it was last read (mUses)
    };
    /// Other files open at once, at most: half the descriptors the process may open, and 64 at
    /// least.
    const std::size_t mOpenOthers = [] {
        rlimit limit{};
        const bool known = getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY;
        return std::max<std::size_t>(64, known ? std::size_t(limit.rlim_cur / 2) : 512);
    }();

    /// Other file @p file (from 1), opened the first time. @throw IoError where it cannot be
    /// opened, FormatError where its own OME-XML gives it another UUID than the TiffData do.
    OtherFile& other(std::uint32_t file)
    {
        OtherFile& o = mOthers.at(file - 1);
        o.used = ++mUses;
        if (o.tif) return o;
        // A set may hold a file a plane: of the files open, the one least recently read is
        // closed, so that no more than mOpenOthers are (it is opened again where read again).
        std::size_t open = 0;
        OtherFile* oldest = nullptr;
        for (OtherFile& k : mOthers)
            if (k.tif) {
                ++open;
                if (!oldest || k.used < oldest->used) oldest = &k;
            }
        if (open >= mOpenOthers) oldest->tif.reset();
        // Opened again: its header only ("h"; its pages' directories are known).
        const bool again = !o.directories.empty();
        errno = 0;
        TiffPtr tif(TIFFOpen(o.path.c_str(), again ? "rDh" : "rD"));  // as open() does
        if (!tif) {
            // (libtiff sets errno of its own for a file that is no TIFF)
            const int cause = errno;
            std::error_code ec;
            const bool system = cause == EMFILE || cause == ENFILE || cause == EACCES ||
                                cause == EIO || cause == ENOMEM;
            throw IoError(mPath + ": its OME-XML puts planes in " + o.path +
                          ", which cannot be opened as a TIFF (" +
                          (!std::filesystem::exists(o.path, ec) ? "no such file"
                           : system                             ? std::strerror(cause)
                                                                : "not a TIFF libtiff reads") +
                          "; expected the files of the set side by side)");
        }
        if (again) {
            o.tif = std::move(tif);
            return o;  // checked when first opened
        }
        if (!o.uuid.empty()) {
            const char* text = descriptionOf(tif.get());
            const std::string own =
                text && std::strstr(text, kOmeNamespace) ? detail::omeRootUuid(text) : "";
            if (!own.empty() && lowered(own) != lowered(o.uuid))
                throw FormatError(o.path + ": its OME-XML gives it UUID " + own + ", but " + mPath +
                                  "'s puts planes in it as " + o.uuid +
                                  " (expected the files of one set)");
        }
        o.directories = directoriesOf(tif.get(), o.path);
        o.tif = std::move(tif);
        return o;
    }

    using Pick = detail::VolumePick;
    std::vector<std::uint64_t> choose(const std::string& subject, std::initializer_list<Pick> picks)
    {
        return detail::chooseVolume(subject, picks, mChosen);
    }

    /// A file whose description says nothing of series, channels or frames holds one of each,
    /// or, of pixels of several samples, a channel a sample (as do the slices of a folder).
    SliceMap onlyOne(const std::string& where, std::uint64_t pages, bool folder)
    {
        const std::string subject =
            (folder ? mPath + ": a folder of slices" : where + ": the file") +
            (mSamples > 1 ? " (of " + std::to_string(mSamples) + " samples a pixel)" : "");
        mSample = choose(subject, {{mPlanes.series, 1, "series", "--series"},
                                   {mPlanes.channel, mSamples, "channel", "--channel"},
                                   {mPlanes.frame, 1, "frame", "--frame"}})[1];
        SliceMap all;
        all.slices = pages;
        return all;
    }

    /// @p file, its strip and tile offsets read only where a page is read ("D": otherwise each
    /// directory entered reads them all, though most are entered only to check their format).
    static TiffPtr open(const std::string& file)
    {
        TiffPtr tif(TIFFOpen(file.c_str(), "rD"));
        if (!tif) throw IoError(file + ": cannot open TIFF");
        asRgb(tif.get());
        return tif;
    }

    void check(TIFF* tif, const std::string& where, std::size_t index)
    {
        const PageFormat f = pageFormat(tif, where);
        if (index == 0) {
            mFormat = f;
        } else if (f.width != mFormat.width || f.height != mFormat.height ||
                   f.type != mFormat.type || f.samples != mFormat.samples ||
                   f.separate != mFormat.separate) {
            const std::string other = f.type != mFormat.type           ? "sample type"
                                      : f.samples != mFormat.samples   ? "samples a pixel"
                                      : f.separate != mFormat.separate ? "planar configuration"
                                                                       : "";
            throw FormatError(where + ": page is " + std::to_string(f.width) + "x" +
                              std::to_string(f.height) + " but the first is " +
                              std::to_string(mFormat.width) + "x" + std::to_string(mFormat.height) +
                              (other.empty() ? "" : " (and its " + other + " differs)"));
        }
    }

    /// Takes what the first page's description says of the stack, where it is ImageJ's or
    /// OME-XML: any other description (and any other TIFF's resolution, a print size) says
    /// nothing of the voxel size, nor of channels. @p pages: those of the file, or the files of
    /// folder @p folder. @return the page (of a stack ImageJ wrote in one directory, the image)
    /// of each slice: the pages in order, or the z planes mPlanes chooses.
    SliceMap applyDescription(TIFF* tif, const std::string& where, std::size_t pages, bool folder)
    {
        const char* text = descriptionOf(tif);
        if (text && std::strncmp(text, "ImageJ=", 7) == 0)
            return applyImageJ(tif, text, where, pages, folder);
        if (text && std::strstr(text, kOmeNamespace)) return applyOme(text, where, pages, folder);
        return onlyOne(where, pages, folder);
    }

    /// Takes what an ImageJ description states (ImageJ and Fiji write it, and tifffile for
    /// ImageJ): the voxel size (XResolution and YResolution are pixels per unit, spacing= the z
    /// step, in the same unit), a straight-line value calibration (cf=0: c0 + c1 * value, as
    /// ImageJ keeps signed 16-bit data), and the counts: of a hyperstack's channels and frames
    /// (its pages interleave them with the slices; mPlanes chooses one of each), and of the
    /// images, which finds those of a stack ImageJ wrote with one directory only (over 4 GiB:
    /// the images follow the first one).
    SliceMap applyImageJ(TIFF* tif, const char* text, const std::string& where, std::size_t pages,
                         bool folder)
    {
        if (!folder) check(tif, where + " page 0", 0);  // the pages of a hyperstack are alike
        std::map<std::string, std::string> field = imageJFields(text);
        auto number = [&](const std::string& key, double& v) {
            const auto it = field.find(key);
            return it != field.end() && wholeTextNumber(it->second, v);
        };
        // A count ImageJ cannot use it ignores (taking 1); so does this reader, and says so.
        auto count = [&](const char* key, std::uint64_t fallback) -> std::uint64_t {
            double v = double(fallback);
            if (!field.count(key)) return fallback;
            if (number(key, v) && v >= 1 && v <= 1e15 && v == std::floor(v))
                return std::uint64_t(v);
            mWarnings.push_back({where + ": its ImageJ description gives " + key + "=" +
                                 field[key] + " (expected a whole number of at least 1); " +
                                 std::to_string(fallback) + " taken"});
            return fallback;
        };
        const std::uint64_t channels = count("channels", 1), frames = count("frames", 1);
        if (folder && (channels > 1 || frames > 1))
            throw FormatError(where + ": an ImageJ hyperstack of " + std::to_string(channels) +
                              (channels == 1 ? " channel" : " channels") + " and " +
                              std::to_string(frames) + (frames == 1 ? " frame" : " frames") +
                              ", but a folder of TIFF slices takes one image a file");
        const std::uint64_t images = folder ? 1 : count("images", pages);
        if (images > pages) {
            if (pages != 1)
                throw FormatError(where + ": its ImageJ description says " +
                                  std::to_string(images) + " images, but it has " +
                                  std::to_string(pages) + " pages");
            openContiguous(tif, where, images);
        }
        // A stack's images are its slices. A hyperstack's interleave its channels and frames
        // with them, channels fastest, then slices, then frames (ImageJ's only order, "xyczt").
        SliceMap slices;
        if (folder || (channels == 1 && frames == 1)) {
            slices = onlyOne(where, std::max<std::uint64_t>(images, pages), folder);
        } else {
            const std::string subject = where + ": an ImageJ hyperstack";
            choose(subject, {{mPlanes.series, 1, "series", "--series"}});
            std::uint64_t z = 0, each = 0, planes = 0;  // each: the images of one slice
            const bool sized = field.count("slices") != 0;
            const bool overflow = __builtin_mul_overflow(channels, frames, &each);
            if (sized)
                z = count("slices", 1);
            else if (!overflow && images % each == 0)
                z = images / each;
            if (z == 0 || overflow || __builtin_mul_overflow(each, z, &planes) || planes != images)
                throw FormatError(
                    subject + " of " + detail::counted(channels, "channel") + ", " +
                    (sized ? detail::counted(z, "slice") : std::string("some slices")) + " and " +
                    detail::counted(frames, "frame") + " in " + detail::counted(images, "image") +
                    " (expected channels x slices x frames images)");
            // Of pixels of several samples (RGB), a channel is a sample of a page's pixels.
            const std::vector<std::uint64_t> ct =
                choose(subject, {{mPlanes.channel, channels * mSamples, "channel", "--channel"},
                                 {mPlanes.frame, frames, "frame", "--frame"}});
            const std::uint64_t c = ct[0] / mSamples, t = ct[1];
            mSample = ct[0] % mSamples;
            slices.slices = z;
            slices.first = c + channels * z * t;
            slices.stride = channels;
        }
        // Pixels per unit. A resolution in pixels per centimetre of a stack whose unit is "um"
        // ImageJ converts to microns (FileOpener.decodeDescriptionString: 1e4 um a cm); so does
        // this reader, for that unit only, as ImageJ does.
        std::uint16_t resolutionUnit = RESUNIT_INCH;
        TIFFGetFieldDefaulted(tif, TIFFTAG_RESOLUTIONUNIT, &resolutionUnit);
        const bool micronsInCm =
            resolutionUnit == RESUNIT_CENTIMETER && field.count("unit") && field["unit"] == "um";
        bool sized = false;
        auto resolution = [&](ttag_t tag, const char* name, std::size_t axis) {
            float r = 0;
            if (!TIFFGetField(tif, tag, &r)) return;
            if (std::isfinite(r) && r > 0) {
                mSpacing[axis] = (micronsInCm ? 1e4 : 1.0) / double(r);
                sized = true;
            } else {
                mWarnings.push_back({where + ": " + name + " is " + numberText(r) +
                                         " (expected pixels per unit); spacing 1 taken along "
                                         "axis " +
                                         std::to_string(axis),
                                     true});
            }
        };
        resolution(TIFFTAG_XRESOLUTION, "XResolution", 0);
        resolution(TIFFTAG_YRESOLUTION, "YResolution", 1);
        double z = 1;
        if (field.count("spacing")) {
            if (number("spacing", z) && std::isfinite(z) && z != 0)
                mSpacing[2] = std::fabs(z);
            else
                mWarnings.push_back(
                    {where + ": its ImageJ description gives spacing=" + field["spacing"] +
                         " (expected the z step); spacing 1 taken along axis 2",
                     true});
        } else if (folder && sized) {
            // ImageJ writes spacing= for stacks only: a slice of its own gives x and y alone.
            mWarnings.push_back({where + ": its ImageJ description gives the pixel size but no "
                                         "z step (ImageJ writes one in stacks only); spacing 1 "
                                         "taken along axis 2 (give it with --spacing)",
                                 true});
        }
        // ImageJ applies a calibration function only with a value unit and to 8- and 16-bit
        // images (FileOpener.setCalibration); this reader applies the straight line, cf=0.
        const std::string cf = field.count("cf") ? field["cf"] : "20";  // 20: none
        const bool applies = field.count("vunit") && detail::sampleSize(mFormat.type) <= 2;
        double c0 = 0, c1 = 1;
        if (cf == "20" || (!applies && cf == "0")) {
            // none, or one ImageJ itself does not apply
        } else if (cf == "0" && number("c0", c0) && number("c1", c1) && std::isfinite(c0) &&
                   std::isfinite(c1) && c1 != 0) {
            // zeroclip=true: calibrated values below 0 are 0, as ImageJ reports a pixel's value
            // (Calibration.getCValue).
            const bool clip = field.count("zeroclip") && field["zeroclip"] == "true";
            mScaling = {c1, c0, clip};
            mScaled = c1 != 1 || c0 != 0;
        } else {
            mWarnings.push_back({where + ": its ImageJ value calibration (cf=" + cf +
                                 ") is not applied (only a straight line, cf=0 with c0 and c1, "
                                 "is); the store keeps the file's values"});
        }
        return slices;
    }

    /// Takes what an OME-TIFF's OME-XML says: for a file, the z planes of the series, channel
    /// and time point mPlanes chooses (a file of several is refused without a choice), on the
    /// pages its TiffData give, and the voxel size (PhysicalSizeX/Y/Z, in one unit: the x unit
    /// where they differ). A folder's files each describe the whole set: there channels or
    /// time points are a warning. XML that does not parse is a warning too.
    SliceMap applyOme(const char* text, const std::string& where, std::size_t pages, bool folder)
    {
        // The planes wanted (a choice not given is the first; choose refuses it where there are
        // more), so that the parse keeps what places them only.
        detail::OmeChoice want;
        want.series = std::size_t(mPlanes.series.value_or(0));
        want.channel = mPlanes.channel.value_or(0);
        want.timePoint = mPlanes.frame.value_or(0);
        want.pages = pages;
        const OmeInfo info = parseOme(text, std::filesystem::path(where).filename().string(), want);
        const std::string plain = "; its pages are taken as the slices, at spacing 1";
        // Where the XML cannot say which planes are which, a choice given cannot be honoured
        // (its pages might be channels and frames): refused, where without one it is a warning.
        // (A channel of pages of several samples is one of those samples, as in any TIFF.)
        auto unreadable = [&](const std::string& why) {
            if (mPlanes.series || mPlanes.frame || (mPlanes.channel && mSamples == 1))
                throw FormatError(
                    where + ": its OME-XML " + why +
                    ", so no series, channel or frame can be chosen in it" +
                    (mSamples > 1 ? " (only a sample of its pixels, --channel)" : ""));
            mWarnings.push_back({where + ": its OME-XML " + why + plain});
            return onlyOne(where, pages, folder);
        };
        if (!info.error.empty()) return unreadable("cannot be read (" + info.error + ")");
        if (!info.ome) return onlyOne(where, pages, folder);  // in OME's namespace, not OME's
        if (info.images == 0)
            return unreadable(info.binaryOnly.empty() ? std::string("describes no image")
                                                      : "keeps its metadata in " + info.binaryOnly +
                                                            " (BinaryOnly), which is not read");
        const OmeImage& o = info.image;
        SliceMap slices;
        if (folder) {
            if (o.sizeC > 1 || o.sizeT > 1)
                mWarnings.push_back({where + ": its OME-XML describes " +
                                     detail::counted(o.sizeC, "channel") + " and " +
                                     detail::counted(o.sizeT, "time point") +
                                     "; the folder's files are stacked in the order of their "
                                     "names, as slices of one volume"});
            slices = onlyOne(where, pages, folder);
        } else {
            const std::string subject = where + ": an OME-TIFF";
            choose(subject, {{mPlanes.series, info.images, "series", "--series"}});
            // SizeC counts samples: of RGB planes, a channel is a sample of their pixels.
            choose(info.images > 1 ? subject + "'s series " + std::to_string(want.series) : subject,
                   {{mPlanes.channel, o.sizeC * o.samplesPerPixel, "channel", "--channel"},
                    {mPlanes.frame, o.sizeT, "time point", "--frame"}});
            mSamples = o.samplesPerPixel;
            mSample = o.sample;
            mOmeSize = {o.sizeX, o.sizeY};
            mSamplesFrom = "its OME-XML (SamplesPerPixel, where it divides SizeC " +
                           std::to_string(o.sizeC * o.samplesPerPixel) + ")";
            detail::OmePlanes planes;
            try {
                planes = detail::omePlanePages(info, want);
            } catch (const FormatError& e) {
                throw FormatError(where + ": " + e.what());
            }
            slices.listed = std::move(planes.pages);
            slices.file = std::move(planes.file);
            slices.slices = slices.listed.size();
            // The other files of a set lie beside this one, named by their FileName.
            for (const detail::OmePlanes::Other& file : planes.others) {
                if (file.name.find_first_of("/\\") != std::string::npos || file.name == "." ||
                    file.name == "..")
                    throw FormatError(where + ": its OME-XML puts planes in \"" + file.name +
                                      "\" (expected the name of a file beside it)");
                // Beside the path as given, or, where it is a link and the file is not beside
                // it, beside the file it links to.
                namespace fs = std::filesystem;
                fs::path beside = fs::path(mPath).parent_path() / file.name;
                std::error_code ec;
                if (!fs::exists(beside, ec) && fs::is_symlink(mPath, ec)) {
                    const fs::path target = fs::canonical(mPath, ec);
                    if (!ec) beside = target.parent_path() / file.name;
                }
                mOthers.push_back({beside.string(), file.uuid, {}, {}, 0});
            }
        }
        // The sizes given, in the unit of the first of them where their units differ; an axis
        // of no size among axes of one (z of a stack, for a folder every z) is said.
        const char* axes[3] = {"X", "Y", "Z"};
        std::string base;
        const bool anySize =
            !o.physical[0].empty() || !o.physical[1].empty() || !o.physical[2].empty();
        for (std::size_t a = 0; a < 3; ++a) {
            if (o.physical[a].empty()) {
                if (anySize && (a < 2 || o.sizeZ > 1 || folder))
                    mWarnings.push_back({where + ": its OME-XML gives no PhysicalSize" + axes[a] +
                                             "; spacing 1 taken along axis " + std::to_string(a),
                                         true});
                continue;
            }
            double v = 0;
            const double metres = metresPer(o.unit[a]);
            if (!wholeTextNumber(o.physical[a], v) || !(v > 0) || !std::isfinite(v) ||
                !(metres > 0)) {
                mWarnings.push_back({where + ": its OME-XML gives PhysicalSize" + axes[a] + " " +
                                         o.physical[a] + " " + o.unit[a] +
                                         " (expected a positive length in a unit of length); "
                                         "spacing 1 taken along axis " +
                                         std::to_string(a),
                                     true});
                continue;
            }
            const double spacing = v * (metres / metresPer(base.empty() ? o.unit[a] : base));
            if (!(spacing > 0) || !std::isfinite(spacing)) {
                mWarnings.push_back({where + ": its OME-XML gives PhysicalSize" + axes[a] + " " +
                                         o.physical[a] + " " + o.unit[a] + ", which is " +
                                         numberText(spacing) + " " + base +
                                         " (expected a positive finite length); spacing 1 taken "
                                         "along axis " +
                                         std::to_string(a),
                                     true});
                continue;
            }
            if (base.empty()) base = o.unit[a];
            mSpacing[a] = spacing;
        }
        return slices;
    }

    /// The images of a stack ImageJ wrote with one directory: uncompressed, each right after
    /// the one before, from the first page's data on. @throw FormatError where the first page's
    /// data are compressed or not one block, as no other layout says where the rest lie.
    void openContiguous(TIFF* tif, const std::string& where, std::uint64_t images)
    {
        const std::string says = where + ": its ImageJ description says " + std::to_string(images) +
                                 " images, but it has one page";
        std::uint64_t imageBytes = 0;
        if (__builtin_mul_overflow(std::uint64_t(mFormat.width), mFormat.height, &imageBytes) ||
            __builtin_mul_overflow(imageBytes, mFormat.samples * sampleBytes(), &imageBytes))
            throw FormatError(says + " of " + std::to_string(mFormat.width) + "x" +
                              std::to_string(mFormat.height) + " pixels of " +
                              std::to_string(mFormat.samples * sampleBytes()) +
                              " bytes, 2^64 bytes or more an image");
        std::uint64_t *offsets = nullptr, *counts = nullptr;
        const tstrip_t strips = TIFFNumberOfStrips(tif);
        if (mFormat.compression != COMPRESSION_NONE || mFormat.tileHeight > 0 || mFormat.separate)
            throw FormatError(says +
                              (mFormat.tileHeight > 0 ? ", in tiles"
                               : mFormat.separate     ? ", its samples in planes of their own"
                                                      : ", compressed") +
                              " (ImageJ writes the images after it only uncompressed, in "
                              "strips, a pixel's samples together)");
        if (!TIFFGetField(tif, TIFFTAG_STRIPOFFSETS, &offsets) ||
            !TIFFGetField(tif, TIFFTAG_STRIPBYTECOUNTS, &counts) || strips == 0)
            throw FormatError(says + " without strip offsets");
        std::uint64_t total = 0;
        for (tstrip_t i = 0; i < strips; ++i) {
            if (offsets[i] != offsets[0] + total)
                throw FormatError(says +
                                  " whose strips are not one block, so where the other "
                                  "images lie is not known");
            total += counts[i];
        }
        if (total != imageBytes)
            throw FormatError(says + " whose strips hold " + std::to_string(total) +
                              " bytes (expected " + std::to_string(imageBytes) + ")");
        checkedVoxelCount({mFormat.width, mFormat.height, std::size_t(images)},
                          mFormat.samples * sampleBytes(), where);
        // Said now rather than when a conversion reaches the slice where the data end.
        std::error_code ec;
        const std::uint64_t fileBytes = std::filesystem::file_size(mPath, ec);
        if (!ec && (fileBytes < offsets[0] || (fileBytes - offsets[0]) / imageBytes < images))
            throw FormatError(
                where + ": its ImageJ description says " + std::to_string(images) + " images of " +
                std::to_string(imageBytes) + " bytes from byte " + std::to_string(offsets[0]) +
                " on, but the file ends early: its " + std::to_string(fileBytes) + " bytes hold " +
                std::to_string(fileBytes < offsets[0] ? 0 : (fileBytes - offsets[0]) / imageBytes));
        std::FILE* file = std::fopen(mPath.c_str(), "rb");
        if (!file) throw IoError(mPath + ": cannot open: " + std::strerror(errno));
        if (fseeko(file, off_t(offsets[0]), SEEK_SET) != 0) {
            std::fclose(file);
            throw IoError(mPath + ": cannot seek to its image data");
        }
        mContiguous = std::make_unique<detail::VoxelStream>(
            file, false, mPath, detail::VoxelStream::Layout{imageBytes * images, imageBytes, 0});
        mSwap = TIFFIsByteSwapped(tif) != 0;
    }

    std::string mPath;
    VolumeChoice mPlanes;
    std::uint64_t mSamples = 1;  ///< of a pixel of the slices, as the channel was chosen for
    std::string mSamplesFrom = "page 0";  ///< what says mSamples
    std::array<std::uint64_t, 2> mOmeSize{};  ///< SizeX and SizeY of an OME-TIFF's (0: none)
    std::uint64_t mSample = 0;            ///< the chosen channel's sample of a pixel
    std::string mChosen;  ///< for description(): " (channel 1 of 3, ...)", as chosen
    SliceMap mPages;      ///< a multi-page file's
    std::vector<std::string> mFiles;
    std::vector<SourceWarning> mWarnings;
    TiffPtr mMulti;  ///< a multi-page file, open for the source's life
    std::vector<std::uint64_t> mDirectories;  ///< where its pages' directories lie
    std::vector<OtherFile> mOthers;           ///< of its OME set, that hold chosen planes
    std::uint64_t mUses = 0;                  ///< reads of other files, for OtherFile::used
    /// The images of an ImageJ stack written with one directory (openContiguous).
    std::unique_ptr<detail::VoxelStream> mContiguous;
    bool mSwap = false;  ///< mContiguous's samples are of the other byte order
    std::array<double, 3> mSpacing{1, 1, 1};
    detail::Scaling mScaling;
    bool mScaled = false;
    PageFormat mFormat;
    ConversionLoss mLoss;
    Dims mDims;
    std::vector<std::uint8_t> mRow;
    std::vector<std::uint8_t> mTiles;   ///< one tile of a tiled page
    std::vector<std::uint8_t> mPicked;  ///< the chosen samples of a row's pixels
};

}  // namespace

std::unique_ptr<SliceSource> openTiffSource(const std::string& path, const VolumeChoice& planes)
{
    return std::make_unique<TiffSource>(path, planes);
}

}  // namespace brickcast
