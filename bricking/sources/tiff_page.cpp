// SPDX-License-Identifier: MIT
// A TIFF page's tags, apart from its pixels (tiff_page.h).
#include "sources/tiff_page.h"

#include "core/error.h"

#include <algorithm>
#include <fstream>

namespace brickcast::detail {

TiffPtr openTiff(const std::string& file)
{
    TiffPtr tif(TIFFOpen(file.c_str(), "rD"));
    if (!tif) throw IoError(file + ": cannot open TIFF");
    asRgb(tif.get());
    return tif;
}

void quietTiff(const char*, const char*, va_list) {}

std::uint16_t samplesOf(TIFF* tif)
{
    std::uint16_t spp = 1;
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
    return spp;
}

void asRgb(TIFF* tif)
{
    std::uint16_t photometric = 0, compression = COMPRESSION_NONE;
    TIFFGetField(tif, TIFFTAG_PHOTOMETRIC, &photometric);
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &compression);
    if (photometric == PHOTOMETRIC_YCBCR && compression == COMPRESSION_JPEG)
        TIFFSetField(tif, TIFFTAG_JPEGCOLORMODE, JPEGCOLORMODE_RGB);
}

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

const char* descriptionOf(TIFF* tif)
{
    const char* text = nullptr;
    return TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &text) ? text : nullptr;
}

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
                          std::to_string(unit) + " bytes (" + counted(f.samples, "sample") +
                          " a pixel; expected at most " + std::to_string(most) + ")");
    if (format == SAMPLEFORMAT_UINT && bits == 8)
        f.type = SampleType::U8;
    else if (format == SAMPLEFORMAT_INT && bits == 8)
        f.type = SampleType::I8;
    else if (format == SAMPLEFORMAT_UINT && bits == 16)
        f.type = SampleType::U16;
    else if (format == SAMPLEFORMAT_INT && bits == 16)
        f.type = SampleType::I16;
    else if (format == SAMPLEFORMAT_UINT && bits == 32)
        f.type = SampleType::U32;
    else if (format == SAMPLEFORMAT_INT && bits == 32)
        f.type = SampleType::I32;
    else if (format == SAMPLEFORMAT_IEEEFP && bits == 32)
        f.type = SampleType::F32;
    else if (format == SAMPLEFORMAT_IEEEFP && bits == 64)
        f.type = SampleType::F64;
    else
        throw FormatError(where + ": unsupported TIFF samples (" + std::to_string(bits) +
                          "-bit, format " + std::to_string(format) + ")");
    if (f.width == 0 || f.height == 0) throw FormatError(where + ": page has no pixels");
    return f;
}

}  // namespace brickcast::detail
