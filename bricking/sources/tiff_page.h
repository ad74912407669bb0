// SPDX-License-Identifier: MIT
// One page of a TIFF as libtiff gives it, apart from its pixels: its tags (size, samples, sample
// format, compression, strips or tiles) checked into a PageFormat, its ImageDescription, and
// where the directory after it lies. Private to the TIFF source (tiff_source.h).
#pragma once

#include "sources/source_common.h"

#include <tiffio.h>

#include <cstdarg>
#include <cstdint>
#include <memory>
#include <string>

namespace brickcast::detail {

struct PageFormat {
    std::uint32_t width = 0, height = 0;
    SampleType type = SampleType::U8;
    std::uint16_t compression = COMPRESSION_NONE;
    std::uint32_t rowsPerStrip = 0;
    std::uint32_t tileHeight = 0;  ///< rows of a tile; 0 for pages in strips
    std::uint16_t samples = 1;     ///< a pixel's (RGB: 3)
    bool separate = false;         ///< each sample in a plane of its own (PlanarConfiguration 2)
};

/// Closes a TIFF handle however its owner is left (a throw from a constructor included).
struct TiffCloser {
    void operator()(TIFF* tif) const { TIFFClose(tif); }
};
using TiffPtr = std::unique_ptr<TIFF, TiffCloser>;

/// @p file, its strip and tile offsets read only where a page is read ("D": otherwise each
/// directory entered reads them all, though most are entered only to check their format).
/// @throw IoError where it cannot be opened.
TiffPtr openTiff(const std::string& file);

/// A libtiff warning or error handler that says nothing (the reader throws its own errors).
void quietTiff(const char*, const char*, va_list);

/// The most bytes a row or a tile of a page may hold (256 MiB: a row of 22 million RGB pixels
/// of 32-bit samples).
constexpr std::uint64_t kUnitBytes = std::uint64_t(1) << 28;

/// The samples a pixel of the page @p tif is at.
std::uint16_t samplesOf(TIFF* tif);

/// Has libtiff give the page @p tif is at as RGB where it is JPEG-compressed YCbCr (whose chroma
/// JPEG subsamples): a setting of the page, so made each time a page is entered.
void asRgb(TIFF* tif);

/// Where the directory after the one at @p offset of @p tif (file @p path) lies, as the file
/// says (0: there is none); libtiff stops at one it cannot read, or has read before, and says
/// nothing of it.
std::uint64_t nextDirectory(TIFF* tif, const std::string& path, std::uint64_t offset);

/// The first page's ImageDescription, or nullptr.
const char* descriptionOf(TIFF* tif);

/// Refuses tiles of no size, or larger than both the page rounded up to TIFF's multiple of 16
/// and 4096 (writers tile small pages with their usual 256 or 512; libtiff takes any size, and a
/// few bytes of header could ask for gigabytes of tile buffer).
void checkTileSize(std::uint64_t tw, std::uint64_t th, std::uint64_t width, std::uint64_t height,
                   const std::string& where);

/// The format of the page @p tif is at (@p where names it). @throw FormatError for samples,
/// subsampled chroma, tiles or rows this reader does not take, and a page of no pixels.
PageFormat pageFormat(TIFF* tif, const std::string& where);

}  // namespace brickcast::detail
