// SPDX-License-Identifier: MIT
// The TIFF reader (libtiff) on plain stacks and folders of slices written here: page order and
// slice numbers, strips and tiles read whole and by rows, pixels of several samples, JPEG, and
// damaged files. ImageJ's and OME-TIFF's metadata: imagej_tiff_test.cpp, ome_tiff_test.cpp.
#include "sources/slice_source.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"
#include "testing/source_checks.h"
#include "testing/source_files.h"
#include "testing/tiff_writer.h"

#include <tiffio.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

using testing::errorOf;
using testing::expectError;
using testing::expectOneWarning;
using testing::expectPages;
using testing::expectPattern;
using testing::expectPatternRows;
using testing::expectTiffRefused;
using testing::patchTiffTag;
using testing::pattern;
using testing::SampleLayout;
using testing::setGreyPage;
using testing::writeRawUnits;
using testing::writeSamplePages;
using testing::writeTiffPages;
using testing::writeTiledPages;

using Pages = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

class TiffSource : public testing::ScratchDirTest {};

TEST_F(TiffSource, MultiPageAndFolderOfSlices)
{
    Dims d{9, 4, 3};
    writeTiffPages(path("stack.tif"), {{9, 4}, {9, 4}, {9, 4}});
    auto s = openTiffSource(path("stack.tif"));
    EXPECT_EQ(s->type(), ValueType::U16);
    expectPattern(*s, d);
    fs::create_directories(path("slices"));
    // Slices numbered 8, 9, 10: in number order, not in the names' character order.
    const int number[3] = {8, 9, 10};
    for (std::size_t z = 0; z < 3; ++z)
        writeTiffPages(path("slices/s" + std::to_string(number[z]) + ".tiff"), {{9, 4}}, z);
    expectPattern(*openTiffSource(path("slices")), d);
    // A directory that cannot be read (here, page 1's next one lies beyond the file) ends the
    // pages before it, and is said.
    writeTiffPages(path("cut.tif"), {{9, 4}, {9, 4}, {9, 4}});
    {
        TIFF* t = TIFFOpen(path("cut.tif").c_str(), "r");
        ASSERT_NE(t, nullptr);
        TIFFSetDirectory(t, 1);
        const std::uint64_t at = TIFFCurrentDirOffset(t);
        ASSERT_FALSE(TIFFIsByteSwapped(t));  // written in this machine's (little-endian) order
        TIFFClose(t);
        std::fstream f(path("cut.tif"), std::ios::in | std::ios::out | std::ios::binary);
        std::uint16_t entries = 0;
        f.seekg(std::streamoff(at));
        f.read(reinterpret_cast<char*>(&entries), 2);
        const std::uint32_t beyond = std::uint32_t(fs::file_size(path("cut.tif")) + 1000);
        f.seekp(std::streamoff(at + 2 + 12 * entries));
        f.write(reinterpret_cast<const char*>(&beyond), 4);
    }
    auto cut = openTiffSource(path("cut.tif"));
    expectPattern(*cut, {9, 4, 2});
    expectOneWarning(*cut, "cut.tif: the directory after page 1 cannot be read");
    writeTiffPages(path("mixed.tif"), {{9, 4}, {8, 4}});
    std::string e = errorOf([&] { openTiffSource(path("mixed.tif")); });
    EXPECT_NE(e.find("mixed.tif page 1: page is 8x4 but the first is 9x4"), std::string::npos) << e;
    // A folder takes one page a file: a stack among the slices would lose its later pages.
    fs::create_directories(path("stacks"));
    writeTiffPages(path("stacks/a1.tif"), {{9, 4}, {9, 4}});
    writeTiffPages(path("stacks/a2.tif"), {{9, 4}});
    expectError([&] { openTiffSource(path("stacks")); },
                "a1.tif: holds more than one page, but a folder of TIFF slices takes one page");
    // So is a stack ImageJ wrote with one directory, whose other images follow the first.
    fs::create_directories(path("ijstacks"));
    writeTiffPages(path("ijstacks/b1.tif"), {{9, 4}}, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=5\nslices=5\n");
    writeTiffPages(path("ijstacks/b2.tif"), {{9, 4}});
    expectError([&] { openTiffSource(path("ijstacks")); },
                "b1.tif: an ImageJ stack of 5 images, but a folder of TIFF slices takes one "
                "page a file");
}

TEST_F(TiffSource, FolderSlicesGoByTheirNumbers)
{
    const Dims d{5, 3, 3};
    // One pattern, whatever the case and the zero padding: 9 before 010 (a character or version
    // order puts "010" first); a hidden "._" file macOS leaves beside a copy is no slice.
    fs::create_directories(path("pad"));
    const char* padded[3] = {"img_9.tif", "IMG_010.TIF", "Img_11.tiff"};
    for (std::size_t z = 0; z < 3; ++z) writeTiffPages(path("pad/") + padded[z], {{5, 3}}, z);
    std::ofstream(path("pad/._img_9.tif")) << "AppleDouble";
    auto pad = openTiffSource(path("pad"));
    {
        SCOPED_TRACE("pad");
        expectPattern(*pad, d);
    }
    EXPECT_TRUE(pad->warnings().empty());
    // Numbers that skip: the slices stack as they are, and the warning names what is missing.
    auto folder = [&](const std::string& name, std::vector<std::string> files) {
        fs::create_directories(path(name));
        for (std::size_t z = 0; z < files.size(); ++z)
            writeTiffPages(path(name + "/" + files[z]), {{5, 3}}, z);
        return path(name);
    };
    auto gap = openTiffSource(folder("gap", {"s1.tif", "s2.tif", "s4.tif", "s5.tif", "s9.tif"}));
    EXPECT_EQ(gap->dims(), (Dims{5, 3, 5}));
    expectPattern(*gap, {5, 3, 5});
    std::vector<SourceWarning> w = gap->warnings();
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].text, path("gap") +
                             ": 4 slice numbers are missing between s1.tif and s9.tif "
                             "(3, 6-8); the slices are stacked as they are, so each "
                             "one after a gap lies nearer the first than its number "
                             "says");
    // Five gaps: the first four are listed.
    w = openTiffSource(
            folder("gaps", {"a0.tif", "a2.tif", "a4.tif", "a6.tif", "a8.tif", "a9.tif", "a11.tif"}))
            ->warnings();
    ASSERT_EQ(w.size(), 1u);
    EXPECT_NE(w[0].text.find("5 slice numbers are missing between a0.tif and a11.tif (1, 3, 5, 7, "
                             "...)"),
              std::string::npos)
        << w[0].text;
    // Steps of one size: every fifth slice, perhaps, whose spacing the files cannot give.
    w = openTiffSource(folder("step", {"z000.tif", "z005.tif", "z010.tif"}))->warnings();
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].text, path("step") +
                             ": the slices are numbered in steps of 5 (z000.tif, "
                             "z005.tif, ...); they are stacked one z spacing apart, so "
                             "where slices were left out between them, give the z "
                             "spacing with --spacing");
    EXPECT_TRUE(w[0].spacing) << "--spacing answers it";
    // Two files of one number cannot both be that slice.
    const std::string e = errorOf([&] {
        openTiffSource(folder("dup", {"s1.tif", "s01.tif", "s2.tif"}));
    });
    EXPECT_NE(e.find(": slices s01.tif and s1.tif have the same number, 1 (expected one file a "
                     "slice)"),
              std::string::npos)
        << e;
    // Names of more than one pattern follow their text (case aside), digits by value; nothing
    // is said of their numbers.
    auto mixed = openTiffSource(folder("mixed", {"a10.tif", "B2.tif", "b10.tif"}));
    {
        SCOPED_TRACE("mixed");
        expectPattern(*mixed, d);
    }
    EXPECT_TRUE(mixed->warnings().empty());
}

TEST_F(TiffSource, HoldsOneChannelWhereItSaysNothingOfChannels)
{
    // A TIFF that says nothing of channels holds one; a folder's files are its slices.
    writeTiffPages(path("plain.tif"), Pages(2, {6, 4}));
    expectPages(*openTiffSource(path("plain.tif"), VolumeChoice{{}, 0, {}}), {6, 4, 2}, {0, 1});
    expectTiffRefused(path("plain.tif"), VolumeChoice{{}, 1, {}},
                      "plain.tif: the file holds 1 channel, so no channel 1");
    fs::create_directories(path("folder"));
    writeTiffPages(path("folder/s0.tif"), Pages(1, {6, 4}));
    expectTiffRefused(path("folder"), VolumeChoice{{}, 1, {}},
                      "is a folder of TIFF slices, one a file");
    // A folder of grey slices holds one channel: 0 may be named, as for a file.
    fs::create_directories(path("grey"));
    for (std::size_t z = 0; z < 2; ++z)
        writeTiffPages(path("grey/g" + std::to_string(z) + ".tif"), Pages(1, {6, 4}), z);
    expectPages(*openTiffSource(path("grey"), VolumeChoice{{}, 0, {}}), {6, 4, 2}, {0, 1});
}

TEST_F(TiffSource, PixelsOfSeveralSamplesGiveAChannelEach)
{
    const Dims d{6, 4, 3};
    // Interleaved 16-bit RGB in strips of a row: each channel is a sample of the pixels.
    writeSamplePages(path("rgb.tif"), 6, 4, 3, 3, {});
    for (std::size_t c = 0; c < 3; ++c) {
        auto s = openTiffSource(path("rgb.tif"), VolumeChoice{{}, c, {}});
        expectPages(*s, d, {c, 3 + c, 6 + c});
        EXPECT_EQ(s->description(),
                  "tiff " + path("rgb.tif") + " (channel " + std::to_string(c) + " of 3)");
    }
    expectTiffRefused(path("rgb.tif"), {},
                      "rgb.tif: the file (of 3 samples a pixel) holds 3 channels; choose one "
                      "with --channel (0 to 2)");
    expectTiffRefused(path("rgb.tif"), VolumeChoice{{}, 3, {}},
                      "rgb.tif: the file (of 3 samples a pixel) holds 3 channels, so no channel "
                      "3 (--channel counts from 0)");
}

TEST_F(TiffSource, ReadsAChannelOfEveryLayoutOfSamples)
{
    // Every layout: separate planes and interleaved samples, in strips (read by rows where they
    // are short) and in tiles, compressed or not, 8-bit, and RGBA.
    struct Case {
        const char* name;
        std::uint32_t samples;
        SampleLayout layout;
    };
    SampleLayout separate, lzw, longStrips, tiles, separateTiles, bytes;
    separate.separate = true;
    separate.compression = COMPRESSION_ADOBE_DEFLATE;
    separate.rowsPerStrip = 2;
    lzw.compression = COMPRESSION_LZW;
    lzw.rowsPerStrip = 3;
    longStrips.compression = COMPRESSION_ADOBE_DEFLATE;
    longStrips.rowsPerStrip = 20;
    tiles.tile = 16;
    tiles.compression = COMPRESSION_ADOBE_DEFLATE;
    separateTiles = tiles;
    separateTiles.separate = true;
    separateTiles.compression = COMPRESSION_LZW;
    bytes.bits = 8;
    SampleLayout separateRows;
    separateRows.separate = true;
    for (const Case& k :
         {Case{"separate.tif", 3, separate}, Case{"separate-rows.tif", 3, separateRows},
          Case{"lzw.tif", 3, lzw}, Case{"long-strips.tif", 3, longStrips},
          Case{"tiles.tif", 3, tiles}, Case{"separate-tiles.tif", 3, separateTiles},
          Case{"bytes.tif", 3, bytes}, Case{"rgba.tif", 4, {}}}) {
        SCOPED_TRACE(k.name);
        writeSamplePages(path(k.name), 40, 20, 2, k.samples, k.layout);
        for (const std::size_t c : {std::size_t(0), std::size_t(k.samples - 1)})
            expectPages(*openTiffSource(path(k.name), VolumeChoice{{}, c, {}}), {40, 20, 2},
                        {c, k.samples + c});
    }
}

TEST_F(TiffSource, ChoosesAChannelOfFoldersOfRgbSlices)
{
    const Dims d{6, 4, 3};
    // A folder of RGB slices: the channel is chosen among the samples of each.
    fs::create_directories(path("rgbslices"));
    for (std::uint32_t z = 0; z < 3; ++z) {
        SampleLayout slice;
        slice.first = z;
        writeSamplePages(path("rgbslices/s" + std::to_string(z) + ".tif"), 6, 4, 1, 3, slice);
    }
    expectPages(*openTiffSource(path("rgbslices"), VolumeChoice{{}, 1, {}}), d, {1, 4, 7});
    expectTiffRefused(path("rgbslices"), {},
                      "rgbslices: a folder of slices (of 3 samples a pixel) holds 3 channels; "
                      "choose one with --channel (0 to 2)");
    expectTiffRefused(path("rgbslices"), VolumeChoice{{}, 1, 0},
                      "rgbslices: is a folder of TIFF slices, one a file; a series, channel or "
                      "frame is chosen in one TIFF file");
}

TEST_F(TiffSource, RefusesPagesOfOtherSamplesThanTheFirst)
{
    // Pages of other samples than the first are refused, as pages of another size are.
    writeSamplePages(path("mixed.tif"), 6, 4, 1, 3, {});
    {
        TIFF* t = TIFFOpen(path("mixed.tif").c_str(), "a");
        ASSERT_NE(t, nullptr);
        setGreyPage(t, 6, 4, COMPRESSION_NONE);
        std::vector<std::uint16_t> row(6);
        for (std::uint32_t y = 0; y < 4; ++y) ASSERT_GE(TIFFWriteScanline(t, row.data(), y, 0), 0);
        TIFFWriteDirectory(t);
        TIFFClose(t);
    }
    expectTiffRefused(path("mixed.tif"), VolumeChoice{{}, 0, {}},
                      "mixed.tif page 1: page is 6x4 but the first is 6x4 (and its samples a "
                      "pixel differs)");
}

TEST_F(TiffSource, ReadsJpegCompressedYCbCrAsRgb)
{
    // JPEG-compressed YCbCr (chroma subsampled) is read as the RGB it encodes. A page of one
    // colour: quality 100 quantises each block's DC, 8 times its mean, in steps of 1 (1/16 of
    // a level in each of Y, Cb, Cr); Y, Cb and Cr are rounded to half a level; B = Y + 1.772 Cb
    // takes the most of both, (0.5 + 1/16) * 2.772 = 1.56 levels, and its own rounding 0.5:
    // each sample within 2.1 levels, here 2.5.
    ASSERT_TRUE(TIFFIsCODECConfigured(COMPRESSION_JPEG)) << "Debian's libtiff reads JPEG";
    const std::uint8_t colours[2][3] = {{200, 100, 50}, {10, 250, 128}};
    {
        TIFF* t = TIFFOpen(path("jpeg.tif").c_str(), "w");
        ASSERT_NE(t, nullptr);
        for (const auto& colour : colours) {
            TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 16);
            TIFFSetField(t, TIFFTAG_IMAGELENGTH, 16);
            TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
            TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 3);
            TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
            TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_JPEG);
            TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_YCBCR);
            TIFFSetField(t, TIFFTAG_JPEGCOLORMODE, JPEGCOLORMODE_RGB);
            TIFFSetField(t, TIFFTAG_JPEGQUALITY, 100);
            TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 16);
            std::vector<std::uint8_t> row(16 * 3);
            for (std::size_t x = 0; x < 16; ++x) std::memcpy(&row[3 * x], colour, 3);
            for (std::uint32_t y = 0; y < 16; ++y)
                ASSERT_GE(TIFFWriteScanline(t, row.data(), y, 0), 0);
            TIFFWriteDirectory(t);
        }
        TIFFClose(t);
    }
    for (std::size_t c = 0; c < 3; ++c) {
        auto s = openTiffSource(path("jpeg.tif"), VolumeChoice{{}, c, {}});
        ASSERT_EQ(s->dims(), (Dims{16, 16, 2}));
        const Volume v = readWholeSource(*s);
        for (std::size_t k = 0; k < 2; ++k)
            for (std::size_t j = 0; j < 16; ++j)
                for (std::size_t i = 0; i < 16; ++i)
                    ASSERT_NEAR(v.value(i, j, k), colours[k][c], 2.5)
                        << c << " " << i << "," << j << "," << k;
    }
}

TEST_F(TiffSource, RefusesYCbCrOfSubsampledChromaWithoutJpeg)
{
    // Other YCbCr of subsampled chroma packs several pixels' samples together: refused.
    {
        TIFF* t = TIFFOpen(path("ycc.tif").c_str(), "w");
        ASSERT_NE(t, nullptr);
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 4);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, 4);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
        TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 3);
        TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_YCBCR);
        TIFFSetField(t, TIFFTAG_YCBCRSUBSAMPLING, 2, 2);
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 4);
        std::uint8_t blocks[4 * 6] = {};  // 2x2 blocks of four Y, one Cb and one Cr
        ASSERT_GE(TIFFWriteRawStrip(t, 0, blocks, sizeof blocks), 0);
        TIFFWriteDirectory(t);
        TIFFClose(t);
    }
    expectTiffRefused(path("ycc.tif"), VolumeChoice{{}, 0, {}},
                      "ycc.tif page 0: YCbCr pixels with chroma subsampled 2x2 (expected "
                      "full-resolution samples, or JPEG compression)");
}

TEST_F(TiffSource, UnitsLargerThanTheirStoredBytesAreRefused)
{
    // Before a buffer is made for a tile or a strip, its stored bytes must lie in the file and
    // be able to decode to it: a damaged file of 180 bytes claimed tiles of 845 MB (found by the
    // TIFF fuzzer).
    auto filled = [](std::size_t n) {
        return [n](std::uint32_t) { return std::vector<std::uint8_t>(n, 7); };
    };
    auto readAll = [&](const std::string& f) { return readWholeSource(*openTiffSource(path(f))); };
    auto tiles = [&](const std::string& f) {
        writeRawUnits(path(f), 32, 32, 0, 16, COMPRESSION_NONE, filled(256));
    };
    tiles("tiles.tif");
    EXPECT_EQ(readAll("tiles.tif").value(31, 31, 0), 7.0f);
    writeRawUnits(path("short.tif"), 32, 32, 0, 16, COMPRESSION_NONE,
                  [](std::uint32_t u) { return std::vector<std::uint8_t>(u == 0 ? 10 : 256, 7); });
    expectError([&] { readAll("short.tif"); },
                "short.tif page 0: tile 0 has 10 stored bytes in the file, too few for the 256 "
                "bytes it holds uncompressed");
    // A count beyond the end of the file is cut at it (libtiff cuts a count over 1 MiB to ten
    // tiles and 4096 bytes, and reads the tile);
    // an offset beyond it, a count of 0, and a compression libtiff lacks are refused.
    // (Tiles of 64 KiB, so that the counts are LONGs and the file holds ten tiles.)
    writeRawUnits(path("long.tif"), 1024, 1024, 0, 256, COMPRESSION_NONE, filled(65536));
    patchTiffTag(path("long.tif"), TIFFTAG_TILEBYTECOUNTS, 0, 2000000);
    EXPECT_EQ(readAll("long.tif").value(0, 0, 0), 7.0f);
    tiles("far.tif");
    patchTiffTag(path("far.tif"), TIFFTAG_TILEOFFSETS, 0, 1u << 30);
    expectError([&] { readAll("far.tif"); },
                "far.tif page 0: tile 0 starts at byte 1073741824, beyond the file's " +
                    std::to_string(fs::file_size(path("far.tif"))));
    tiles("none.tif");
    patchTiffTag(path("none.tif"), TIFFTAG_TILEBYTECOUNTS, 0, 0);
    expectError([&] { readAll("none.tif"); }, "none.tif page 0: tile 0 has no stored bytes");
    tiles("codec.tif");
    patchTiffTag(path("codec.tif"), TIFFTAG_COMPRESSION, 0, 12345);
    expectError([&] { readAll("codec.tif"); },
                "codec.tif page 0: compression 12345, which this libtiff cannot decode");
    // Deflate: a strip of 16 rows of 4096 bytes decoded whole for a band, from 4 bytes (at most
    // 4128, and a last code's 4096), is refused; from zlib's own 64 KiB of zeros (some 80 bytes),
    // read.
    writeRawUnits(path("deflate.tif"), 4096, 32, 16, 0, COMPRESSION_ADOBE_DEFLATE, filled(4));
    std::vector<float> rows(4096 * 8);
    expectError([&] { openTiffSource(path("deflate.tif"))->readRows(0, 1, 16, 24, rows.data()); },
                "deflate.tif page 0: strip 1 has 4 stored bytes in the file, too few for the "
                "65536 bytes it holds (its compression, 8, expands them at most 1032 times)");
    writeRawUnits(path("zeros.tif"), 4096, 32, 16, 0, COMPRESSION_ADOBE_DEFLATE, [](std::uint32_t) {
        std::vector<std::uint8_t> zeros(65536, 0), out(compressBound(65536));
        uLongf n = uLongf(out.size());
        compress2(out.data(), &n, zeros.data(), uLong(zeros.size()), 9);
        out.resize(n);
        return out;
    });
    auto zeros = openTiffSource(path("zeros.tif"));
    ASSERT_TRUE(zeros->readsRows());
    zeros->readRows(0, 1, 16, 24, rows.data());
    EXPECT_EQ(*std::max_element(rows.begin(), rows.end()), 0.0f);
}

TEST_F(TiffSource, BoundsRowsOfManySamplesBeforeAllocatingThem)
{
    // A row or a tile of many samples is bounded before anything is allocated for it: 60000
    // pixels of 60000 16-bit samples are a row of 7.2 GB (a header of a few bytes).
    {
        TIFF* t = TIFFOpen(path("wide.tif").c_str(), "w");
        ASSERT_NE(t, nullptr);
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 60000);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, 1);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 16);
        TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 60000);
        TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
        TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 1);
        std::uint8_t two[2] = {};
        ASSERT_GE(TIFFWriteRawStrip(t, 0, two, 2), 0);
        TIFFWriteDirectory(t);
        TIFFClose(t);
    }
    expectTiffRefused(path("wide.tif"), VolumeChoice{{}, 0, {}},
                      "wide.tif page 0: a row of 7200000000 bytes (60000 samples a pixel; "
                      "expected at most 268435456)");
}

TEST_F(TiffSource, TiledPagesReadWholeAndByRows)
{
    // 40x40 pages in 16x16 tiles: three tiles across and down, the last ones cut by the page's
    // edge (the pattern goes on beyond it in the file, so a tile read past the edge would show).
    const Dims d{40, 40, 3};
    for (const std::uint16_t compression : {COMPRESSION_NONE, COMPRESSION_ADOBE_DEFLATE}) {
        SCOPED_TRACE(compression);
        writeTiledPages(path("tiled.tif"), 40, 40, 3, 16, compression);
        auto s = openTiffSource(path("tiled.tif"));
        EXPECT_TRUE(s->readsRows()) << "tiles of 16 rows: a band decodes little it does not use";
        expectPattern(*s, d);
        expectPatternRows(*s, 1, 2, 15, 17);  // across a row of tiles
        expectPatternRows(*s, 0, 3, 33, 40);  // in the last, cut row of tiles
        expectPatternRows(*s, 2, 1, 0, 40);
    }
    // Tiles wider than tall (a width and height mixed up would misplace every row).
    writeTiledPages(path("wide.tif"), 40, 40, 2, 32, COMPRESSION_LZW, 16);
    auto wide = openTiffSource(path("wide.tif"));
    expectPattern(*wide, {40, 40, 2});
    expectPatternRows(*wide, 0, 2, 10, 35);
    // Taller tiles are decoded whole for each band: such stacks are read in whole slices.
    writeTiledPages(path("tall.tif"), 40, 40, 2, 16, COMPRESSION_ADOBE_DEFLATE, 32);
    auto tall = openTiffSource(path("tall.tif"));
    EXPECT_FALSE(tall->readsRows());
    expectPattern(*tall, {40, 40, 2});
    // Writers tile small pages with their usual tile size (GDAL's 256 on a 100x100 raster):
    // read as any other.
    writeTiledPages(path("small.tif"), 20, 20, 1, 256, COMPRESSION_ADOBE_DEFLATE, 256);
    expectPattern(*openTiffSource(path("small.tif")), {20, 20, 1});
    // Beyond 4096 and the page (libtiff takes any size; a few header bytes could ask for
    // gigabytes of buffer), a tile is refused.
    writeTiledPages(path("big.tif"), 20, 20, 1, 8192, COMPRESSION_NONE, 16);
    expectError([&] { openTiffSource(path("big.tif")); },
                "big.tif page 0: tiles of 8192x16 on a page of 20x20 (expected tiles of at "
                "least 1x1, and no larger than 4096 or the page rounded up to a multiple "
                "of 16)");
}

TEST_F(TiffSource, PagesReadRowsOfUncompressedPagesAndShortStrips)
{
    // Rows as a conversion in bands reads them: uncompressed pages row by row; compressed ones
    // by whole strips (libtiff cannot begin decoding within a strip), here 3 rows a strip of 7, so
    // bands start and end inside strips. A compressed page in one long strip would be decoded
    // once per band: such a stack is read whole slices in order (and copied when banded).
    const Dims d{9, 7, 4};
    const std::vector<std::pair<std::uint32_t, std::uint32_t>> pages(4, {9, 7});
    writeTiffPages(path("plain.tif"), pages);
    writeTiffPages(path("lzw.tif"), pages, 0, COMPRESSION_LZW, 3);
    fs::create_directories(path("zip"));
    for (std::size_t z = 0; z < d.z; ++z)
        writeTiffPages(path("zip/s" + std::to_string(z) + ".tif"), {{9, 7}}, z,
                       COMPRESSION_ADOBE_DEFLATE, 2);
    for (const char* f : {"plain.tif", "lzw.tif", "zip"}) {
        auto s = openTiffSource(path(f));
        expectPattern(*s, d);
        expectPatternRows(*s, 1, 2, 2, 7);
        expectPatternRows(*s, 3, 1, 4, 5);
        expectPatternRows(*s, 0, 4, 0, 7);
        expectPatternRows(*s, 2, 1, 0, 1);
    }
    writeTiffPages(path("long.tif"), pages, 0, COMPRESSION_ADOBE_DEFLATE, 7 * 3);
    auto longStrips = openTiffSource(path("long.tif"));
    EXPECT_FALSE(longStrips->readsRows());
    expectPattern(*longStrips, d);
}

}  // namespace
}  // namespace brickcast
