// SPDX-License-Identifier: MIT
#include "testing/tiff_writer.h"

#include "testing/source_files.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

namespace brickcast::testing {

void setGreyPage(TIFF* t, std::uint32_t w, std::uint32_t h, std::uint16_t compression,
                 std::uint16_t bits)
{
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, bits);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_UINT);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_COMPRESSION, compression);
}

void writeTiffPages(const std::string& file,
                    const std::vector<std::pair<std::uint32_t, std::uint32_t>>& sizes,
                    std::size_t firstZ, std::uint16_t compression, std::uint32_t rowsPerStrip,
                    const std::string& description, float xResolution, float yResolution)
{
    TIFF* t = TIFFOpen(file.c_str(), "w");
    ASSERT_NE(t, nullptr);
    for (std::size_t p = 0; p < sizes.size(); ++p) {
        auto [w, h] = sizes[p];
        if (p == 0 && !description.empty())
            TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, description.c_str());
        if (xResolution > 0) {
            TIFFSetField(t, TIFFTAG_XRESOLUTION, xResolution);
            TIFFSetField(t, TIFFTAG_YRESOLUTION, yResolution);
            TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_NONE);
        }
        setGreyPage(t, w, h, compression);
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, rowsPerStrip);
        std::vector<std::uint16_t> row(w);
        for (std::uint32_t y = 0; y < h; ++y) {
            for (std::uint32_t x = 0; x < w; ++x) row[x] = std::uint16_t(pattern(x, y, firstZ + p));
            TIFFWriteScanline(t, row.data(), y, 0);
        }
        TIFFWriteDirectory(t);
    }
    TIFFClose(t);
}

void writeOneDirectoryStack(const std::string& file, std::uint32_t w, std::uint32_t h,
                            std::uint32_t images, const std::string& description, bool big,
                            std::uint32_t samples)
{
    std::string out;
    auto put = [&](std::uint64_t v, int bytes) {
        for (int i = 0; i < bytes; ++i)
            out += char(big ? (v >> (8 * (bytes - 1 - i))) & 0xff : (v >> (8 * i)) & 0xff);
    };
    out += big ? "MM" : "II";
    put(42, 2);
    put(8, 4);
    const std::uint32_t entries = 10, text = 8 + 2 + entries * 12 + 4;
    // BitsPerSample, one a sample: of 3, after the description (more than a value holds).
    const std::uint32_t bitsAt = text + std::uint32_t(description.size()) + 1;
    const std::uint32_t data = bitsAt + (samples > 2 ? 2 * samples : 0);
    put(entries, 2);
    auto entry = [&](std::uint16_t tag, std::uint16_t type, std::uint32_t n, std::uint32_t v) {
        put(tag, 2);
        put(type, 2);
        put(n, 4);
        if (type == 3 && n == 1) {  // a SHORT sits in the first two bytes of the value
            put(v, 2);
            put(0, 2);
        } else {
            put(v, 4);
        }
    };
    entry(256, 4, 1, w);                                             // ImageWidth
    entry(257, 4, 1, h);                                             // ImageLength
    entry(258, 3, samples, samples > 2 ? bitsAt : 16 | (16 << 16));  // BitsPerSample
    entry(259, 3, 1, 1);                                             // Compression: none
    entry(262, 3, 1, samples > 1 ? 2 : 1);  // Photometric: min is black, or RGB
    entry(270, 2, std::uint32_t(description.size()) + 1, text);  // ImageDescription
    entry(273, 4, 1, data);                                      // StripOffsets
    entry(277, 3, 1, samples);                                   // SamplesPerPixel
    entry(278, 4, 1, h);                                         // RowsPerStrip
    entry(279, 4, 1, w * h * 2 * samples);                       // StripByteCounts
    put(0, 4);                                                   // no next directory
    out += description;
    out += '\0';
    if (samples > 2)
        for (std::uint32_t s = 0; s < samples; ++s) put(16, 2);
    // Sample s of image k: pattern k * samples + s.
    for (std::uint32_t k = 0; k < images; ++k)
        for (std::uint32_t j = 0; j < h; ++j)
            for (std::uint32_t i = 0; i < w; ++i)
                for (std::uint32_t s = 0; s < samples; ++s)
                    put(std::uint16_t(pattern(i, j, k * samples + s)), 2);
    std::ofstream(file, std::ios::binary) << out;
}

void writeSamplePages(const std::string& file, std::uint32_t w, std::uint32_t h,
                      std::uint32_t pages, std::uint32_t samples, const SampleLayout& l)
{
    TIFF* t = TIFFOpen(file.c_str(), "w");
    ASSERT_NE(t, nullptr);
    const std::size_t size = l.bits / 8;
    auto put = [&](std::uint8_t* at, std::uint32_t i, std::uint32_t j, std::uint32_t p,
                   std::uint32_t s) {
        const auto v = std::uint16_t(pattern(i, j, (l.first + p) * samples + s));
        if (size == 1)
            *at = std::uint8_t(v);
        else
            std::memcpy(at, &v, 2);
    };
    for (std::uint32_t p = 0; p < pages; ++p) {
        if (p == 0 && !l.description.empty())
            TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, l.description.c_str());
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, l.bits);
        TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, samples);
        TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_UINT);
        TIFFSetField(t, TIFFTAG_PHOTOMETRIC,
                     samples >= 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
        if (samples == 4) {
            const std::uint16_t alpha[1] = {EXTRASAMPLE_UNASSALPHA};
            TIFFSetField(t, TIFFTAG_EXTRASAMPLES, 1, alpha);
        }
        TIFFSetField(t, TIFFTAG_PLANARCONFIG,
                     l.separate ? PLANARCONFIG_SEPARATE : PLANARCONFIG_CONTIG);
        TIFFSetField(t, TIFFTAG_COMPRESSION, l.compression);
        // Samples a unit (a row or a tile) holds: a pixel's all, or one plane's.
        const std::uint32_t each = l.separate ? 1 : samples, planes = l.separate ? samples : 1;
        if (l.tile > 0) {
            TIFFSetField(t, TIFFTAG_TILEWIDTH, l.tile);
            TIFFSetField(t, TIFFTAG_TILELENGTH, l.tile);
            std::vector<std::uint8_t> buf(std::size_t(l.tile) * l.tile * each * size);
            for (std::uint32_t plane = 0; plane < planes; ++plane)
                for (std::uint32_t ty = 0; ty < h; ty += l.tile)
                    for (std::uint32_t tx = 0; tx < w; tx += l.tile) {
                        for (std::uint32_t j = 0; j < l.tile; ++j)
                            for (std::uint32_t i = 0; i < l.tile; ++i)
                                for (std::uint32_t s = 0; s < each; ++s)
                                    put(&buf[((j * l.tile + i) * each + s) * size], tx + i, ty + j,
                                        p, plane + s);
                        ASSERT_GE(TIFFWriteTile(t, buf.data(), tx, ty, 0, std::uint16_t(plane)), 0);
                    }
        } else {
            TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, l.rowsPerStrip);
            std::vector<std::uint8_t> row(std::size_t(w) * each * size);
            for (std::uint32_t plane = 0; plane < planes; ++plane)
                for (std::uint32_t y = 0; y < h; ++y) {
                    for (std::uint32_t x = 0; x < w; ++x)
                        for (std::uint32_t s = 0; s < each; ++s)
                            put(&row[(x * each + s) * size], x, y, p, plane + s);
                    ASSERT_GE(TIFFWriteScanline(t, row.data(), y, std::uint16_t(plane)), 0);
                }
        }
        TIFFWriteDirectory(t);
    }
    TIFFClose(t);
}

void writeRawUnits(const std::string& file, std::uint32_t w, std::uint32_t h, std::uint32_t rows,
                   std::uint32_t tile, std::uint16_t compression,
                   const std::function<std::vector<std::uint8_t>(std::uint32_t)>& raw)
{
    TIFF* t = TIFFOpen(file.c_str(), "w");
    ASSERT_NE(t, nullptr);
    setGreyPage(t, w, h, compression, 8);
    if (tile) {
        TIFFSetField(t, TIFFTAG_TILEWIDTH, tile);
        TIFFSetField(t, TIFFTAG_TILELENGTH, tile);
    } else {
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, rows);
    }
    const std::uint32_t units = tile ? TIFFNumberOfTiles(t) : TIFFNumberOfStrips(t);
    for (std::uint32_t u = 0; u < units; ++u) {
        std::vector<std::uint8_t> bytes = raw(u);
        if (tile)
            TIFFWriteRawTile(t, u, bytes.data(), tmsize_t(bytes.size()));
        else
            TIFFWriteRawStrip(t, u, bytes.data(), tmsize_t(bytes.size()));
    }
    TIFFWriteDirectory(t);
    TIFFClose(t);
}

void patchTiffTag(const std::string& file, std::uint16_t tag, std::uint32_t index,
                  std::uint32_t value)
{
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    std::uint32_t ifd = 0;
    std::uint16_t entries = 0;
    f.seekg(4).read(reinterpret_cast<char*>(&ifd), 4);
    f.seekg(ifd).read(reinterpret_cast<char*>(&entries), 2);
    for (std::uint16_t e = 0; e < entries; ++e) {
        const std::uint32_t at = ifd + 2 + 12 * e;
        std::uint16_t t = 0, type = 0;
        std::uint32_t count = 0, where = at + 8;
        f.seekg(at).read(reinterpret_cast<char*>(&t), 2).read(reinterpret_cast<char*>(&type), 2);
        f.read(reinterpret_cast<char*>(&count), 4);
        if (t != tag) continue;
        const std::uint32_t size = type == TIFF_SHORT ? 2 : 4;
        if (count * size > 4) f.seekg(at + 8).read(reinterpret_cast<char*>(&where), 4);
        f.seekp(where + index * size).write(reinterpret_cast<const char*>(&value), size);
        return;
    }
    FAIL() << file << " has no tag " << tag;
}

void writeTiledPages(const std::string& file, std::uint32_t w, std::uint32_t h, std::uint32_t pages,
                     std::uint32_t tile, std::uint16_t compression, std::uint32_t tileHeight)
{
    TIFF* t = TIFFOpen(file.c_str(), "w");
    ASSERT_NE(t, nullptr);
    const std::uint32_t tw = tile, th = tileHeight ? tileHeight : tile;
    std::vector<std::uint16_t> buf(tw * th);
    for (std::uint32_t p = 0; p < pages; ++p) {
        setGreyPage(t, w, h, compression);
        TIFFSetField(t, TIFFTAG_TILEWIDTH, tw);
        TIFFSetField(t, TIFFTAG_TILELENGTH, th);
        for (std::uint32_t ty = 0; ty < h; ty += th)
            for (std::uint32_t tx = 0; tx < w; tx += tw) {
                for (std::uint32_t j = 0; j < th; ++j)
                    for (std::uint32_t i = 0; i < tw; ++i)
                        buf[j * tw + i] = std::uint16_t(pattern(tx + i, ty + j, p));
                ASSERT_GE(TIFFWriteTile(t, buf.data(), tx, ty, 0, 0), 0);
            }
        TIFFWriteDirectory(t);
    }
    TIFFClose(t);
}

}  // namespace brickcast::testing
