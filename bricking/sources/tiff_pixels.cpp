// SPDX-License-Identifier: MIT
// Reading a TIFF source's pixels (tiff_source.h): rows of a page in strips (a row at a time, or
// whole strips where compressed) or in tiles, or of the images of an ImageJ stack written in one
// directory; of pixels of several samples, the chosen one; each strip or tile checked before a
// buffer is made for it.
#include "sources/tiff_source.h"

#include "core/error.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace brickcast::detail {

namespace {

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

}  // namespace

bool TiffSource::readsRows() const
{
    if ((mScaled && !exactScaling()) || !detail::exactInFloat(mFormat.type)) return false;
    if (mContiguous) return mContiguous->seekable();
    if (mFormat.tileHeight > 0) return mFormat.tileHeight <= 16;
    return mFormat.compression == COMPRESSION_NONE || mFormat.rowsPerStrip <= 16;
}

void TiffSource::readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                          float* out)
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
        if (!mMulti) slice = openTiff(mFiles[z]);
        TIFF* tif = mMulti ? page(mPages[z], mPages.fileOf(z)) : slice.get();
        float* page = out + (z - z0) * (y1 - y0) * mDims.x;
        if (TIFFIsTiled(tif))
            readTiledRows(tif, where, y0, y1, page, scaling);
        else
            readStripRows(tif, where, y0, y1, page, scaling);
    }
}

void TiffSource::readStripRows(TIFF* tif, const std::string& where, std::size_t y0, std::size_t y1,
                               float* page, const detail::Scaling* scaling)
{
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
        return;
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
    checkStored(tif, where, "strip", TIFFComputeStrip(tif, std::uint32_t(y0 / rps * rps), plane),
                std::uint64_t(firstRows) * row);
    mRow.resize(std::size_t(rps) * row);
    for (std::size_t first = y0 / rps * rps; first < y1; first += rps) {
        const std::size_t rows = std::min<std::size_t>(rps, mDims.y - first);
        const tstrip_t strip = TIFFComputeStrip(tif, std::uint32_t(first), plane);
        if (TIFFReadEncodedStrip(tif, strip, mRow.data(), tmsize_t(rows * row)) < 0)
            throw FormatError(where + ": cannot read rows " + std::to_string(first) + " to " +
                              std::to_string(first + rows - 1));
        for (std::size_t y = std::max(first, y0); y < std::min(first + rows, y1); ++y)
            detail::toFloat(mFormat.type, false, chosen(mRow.data() + (y - first) * row, mDims.x),
                            mDims.x, page + (y - y0) * mDims.x, mLoss, scaling);
    }
}

bool TiffSource::exactScaling() const
{
    const double c0 = mScaling.intercept, c1 = mScaling.slope;
    return detail::sampleSize(mFormat.type) <= 2 && c0 == std::floor(c0) && c1 == std::floor(c1) &&
           std::fabs(c0) + std::fabs(c1) * 65535 < 16777216;
}

void TiffSource::readTiledRows(TIFF* tif, const std::string& where, std::size_t y0, std::size_t y1,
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
    if (__builtin_mul_overflow(tw, th, &cells) || __builtin_mul_overflow(cells, size, &tileBytes) ||
        TIFFTileSize(tif) != tmsize_t(tileBytes))
        throw FormatError(where + ": tiles of " + std::to_string(tw) + "x" + std::to_string(th) +
                          " of " + std::to_string(TIFFTileSize(tif)) + " bytes (expected " +
                          std::to_string(tileBytes) + ")");
    checkStored(tif, where, "tile", TIFFComputeTile(tif, 0, std::uint32_t(y0 / th * th), 0, plane),
                tileBytes);
    mTiles.resize(tileBytes);
    for (std::size_t top = y0 / th * th; top < y1; top += th)
        for (std::size_t left = 0; left < width; left += tw) {
            if (TIFFReadTile(tif, mTiles.data(), std::uint32_t(left), std::uint32_t(top), 0,
                             plane) < 0)
                throw FormatError(where + ": cannot read the tile at x " + std::to_string(left) +
                                  ", y " + std::to_string(top));
            const std::size_t n = std::min(tw, width - left);
            for (std::size_t y = std::max(top, y0); y < std::min(top + th, y1); ++y)
                detail::toFloat(mFormat.type, false,
                                chosen(mTiles.data() + (y - top) * tw * size, n), n,
                                page + (y - y0) * width + left, mLoss, scaling);
        }
}

std::uint8_t* TiffSource::chosen(std::uint8_t* pixels, std::size_t n)
{
    if (mFormat.samples == 1 || mFormat.separate) return pixels;
    const std::size_t size = sampleBytes(), stride = size * mFormat.samples;
    mPicked.resize(n * size);
    const std::uint8_t* from = pixels + mSample * size;
    for (std::size_t i = 0; i < n; ++i)
        std::memcpy(mPicked.data() + i * size, from + i * stride, size);
    return mPicked.data();
}

}  // namespace brickcast::detail
