// SPDX-License-Identifier: MIT
// TIFF files the source tests write with libtiff or byte by byte, of the pattern of
// source_files.h: stacks of grey pages (in strips or tiles), pages of several samples, ImageJ's
// one-directory stacks, and damaged files.
#pragma once

#include <tiffio.h>

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace brickcast::testing {

/// The tags of a page of w x h unsigned grey samples (16-bit, or @p bits), one a pixel.
void setGreyPage(TIFF* t, std::uint32_t w, std::uint32_t h, std::uint16_t compression,
                 std::uint16_t bits = 16);

/// 16-bit grey pages of @p sizes, page p holding the pattern's slice firstZ + p, in strips of
/// @p rowsPerStrip rows; page 0 described by @p description, and each of the resolution given
/// (of no unit) where @p xResolution is above 0.
void writeTiffPages(const std::string& file,
                    const std::vector<std::pair<std::uint32_t, std::uint32_t>>& sizes,
                    std::size_t firstZ = 0, std::uint16_t compression = COMPRESSION_NONE,
                    std::uint32_t rowsPerStrip = 1, const std::string& description = {},
                    float xResolution = 0, float yResolution = 0);

/// A 16-bit TIFF of one directory whose @p images images of w x h lie one after the other from
/// its first strip on (the pattern, slice after slice), as ImageJ writes stacks over 4 GiB: the
/// header, the directory, the description, then the data. Big-endian where @p big.
void writeOneDirectoryStack(const std::string& file, std::uint32_t w, std::uint32_t h,
                            std::uint32_t images, const std::string& description, bool big,
                            std::uint32_t samples = 1);

/// How writeSamplePages lays its pages out.
struct SampleLayout {
    bool separate = false;  ///< each sample in a plane of its own
    std::uint16_t compression = COMPRESSION_NONE;
    std::uint32_t rowsPerStrip = 1;
    std::uint32_t tile = 0;  ///< tiles of tile x tile, where not 0
    std::uint16_t bits = 16;
    std::string description;  ///< page 0's
    std::uint32_t first = 0;  ///< the pattern's first page
};

/// @p pages pages of w x h pixels of @p samples unsigned samples: sample s of page p holds the
/// pattern of slice (first + p) * samples + s, so that channel c's slices are c, samples + c, ...
void writeSamplePages(const std::string& file, std::uint32_t w, std::uint32_t h,
                      std::uint32_t pages, std::uint32_t samples, const SampleLayout& l);

/// An 8-bit page of @p w x @p h, compressed with @p compression, of raw strips (rows a strip, or
/// tiles of @p tile a side where not 0) of the bytes @p raw gives each: what a damaged file holds.
void writeRawUnits(const std::string& file, std::uint32_t w, std::uint32_t h, std::uint32_t rows,
                   std::uint32_t tile, std::uint16_t compression,
                   const std::function<std::vector<std::uint8_t>(std::uint32_t)>& raw);

/// Sets entry @p index of tag @p tag (SHORT or LONG values) of the first directory of the
/// classic little-endian TIFF @p file to @p value: what a damaged file holds.
void patchTiffTag(const std::string& file, std::uint16_t tag, std::uint32_t index,
                  std::uint32_t value);

/// A stack of 16-bit pages of w x h in tiles of @p tile x @p tile (the pattern, page after page);
/// the tiles at the right and bottom edges reach past the page, as TIFF's tiles do.
void writeTiledPages(const std::string& file, std::uint32_t w, std::uint32_t h, std::uint32_t pages,
                     std::uint32_t tile, std::uint16_t compression, std::uint32_t tileHeight = 0);

}  // namespace brickcast::testing
