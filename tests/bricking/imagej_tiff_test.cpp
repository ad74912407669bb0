// SPDX-License-Identifier: MIT
// ImageJ's TIFF stacks and hyperstacks written here: the voxel size and value calibration of
// their description, the images of stacks ImageJ writes in one directory (over 4 GiB), the
// channel and frame chosen in a hyperstack, and RGB stacks.
#include "sources/slice_source.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"
#include "testing/source_checks.h"
#include "testing/source_files.h"
#include "testing/tiff_writer.h"

#include <tiffio.h>

#include <algorithm>
#include <filesystem>
#include <string>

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
using testing::pattern;
using testing::SampleLayout;
using testing::writeOneDirectoryStack;
using testing::writeSamplePages;
using testing::writeTiffPages;

using Pages = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

class ImageJTiff : public testing::ScratchDirTest {};

TEST_F(ImageJTiff, StacksGiveTheirVoxelSize)
{
    const Dims d{6, 4, 3};
    const std::vector<std::pair<std::uint32_t, std::uint32_t>> pages(3, {6, 4});
    // Pixels per unit become the x and y spacing, spacing= the z step.
    writeTiffPages(path("ij.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\nslices=3\nunit=micron\nspacing=2.5\nloop=false\n", 4,
                   2);
    auto ij = openTiffSource(path("ij.tif"));
    EXPECT_EQ(ij->spacing(), (std::array<double, 3>{0.25, 0.5, 2.5}));
    EXPECT_EQ(ij->type(), ValueType::U16);
    EXPECT_TRUE(ij->warnings().empty());
    expectPattern(*ij, d);
    // Another writer's resolution is a print size (72 dpi), not the voxel's.
    writeTiffPages(path("print.tif"), pages, 0, COMPRESSION_NONE, 1, "scanned", 72, 72);
    EXPECT_EQ(openTiffSource(path("print.tif"))->spacing(), (std::array<double, 3>{1, 1, 1}));
    // Pixels per centimetre of a stack whose unit is "um" are converted to microns, as ImageJ
    // converts them (0.5 a cm: 2 cm, 2e4 um a pixel); for another unit name they are not.
    {
        TIFF* t = TIFFOpen(path("cm.tif").c_str(), "w");
        ASSERT_NE(t, nullptr);
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 2);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, 1);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 8);
        TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, "ImageJ=1.54f\nunit=um\n");
        TIFFSetField(t, TIFFTAG_XRESOLUTION, 0.5f);
        TIFFSetField(t, TIFFTAG_YRESOLUTION, 0.25f);
        TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_CENTIMETER);
        const std::uint8_t row[2] = {1, 2};
        TIFFWriteScanline(t, const_cast<std::uint8_t*>(row), 0, 0);
        TIFFClose(t);
    }
    auto cm = openTiffSource(path("cm.tif"));
    EXPECT_NEAR(cm->spacing()[0], 2e4, 1e-6);
    EXPECT_NEAR(cm->spacing()[1], 4e4, 1e-6);
    writeTiffPages(path("cm2.tif"), {{6, 4}}, 0, COMPRESSION_NONE, 1, "ImageJ=1.54f\nunit=micron\n",
                   0.5f, 0.5f);
    {
        TIFF* t = TIFFOpen(path("cm2.tif").c_str(), "r+");
        ASSERT_NE(t, nullptr);
        TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, RESUNIT_CENTIMETER);
        TIFFRewriteDirectory(t);
        TIFFClose(t);
    }
    EXPECT_NEAR(openTiffSource(path("cm2.tif"))->spacing()[0], 2, 1e-6);
    // A folder of ImageJ slices gives x and y, but ImageJ writes no z step for single images.
    fs::create_directories(path("ijslices"));
    for (std::size_t z = 0; z < 3; ++z)
        writeTiffPages(path("ijslices/s" + std::to_string(z) + ".tif"), {{6, 4}}, z,
                       COMPRESSION_NONE, 1, "ImageJ=1.54f\nunit=micron\n", 4, 4);
    auto slices = openTiffSource(path("ijslices"));
    EXPECT_EQ(slices->spacing(), (std::array<double, 3>{0.25, 0.25, 1}));
    ASSERT_EQ(slices->warnings().size(), 1u);
    EXPECT_TRUE(slices->warnings()[0].spacing);
    EXPECT_NE(slices->warnings()[0].text.find("gives the pixel size but no z step"),
              std::string::npos);
    expectPattern(*slices, d);
}

TEST_F(ImageJTiff, StacksCalibrateTheirValuesAsImageJDoes)
{
    const Dims d{6, 4, 3};
    const std::vector<std::pair<std::uint32_t, std::uint32_t>> pages(3, {6, 4});
    // Signed 16-bit data as ImageJ keeps them: unsigned, calibrated by c0 + c1 * value (exact
    // for every sample, so a band's rows may be read twice), lines ending in CR LF.
    writeTiffPages(path("signed.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\r\nimages=3\r\ncf=0\r\nc0=-32768.0\r\nc1=1.0\r\nvunit=Gray "
                   "Value\r\n");
    auto sgn = openTiffSource(path("signed.tif"));
    EXPECT_EQ(sgn->type(), ValueType::F32);
    EXPECT_TRUE(sgn->readsRows());
    EXPECT_TRUE(sgn->warnings().empty());
    Volume v = readWholeSource(*sgn);
    EXPECT_EQ(v.value(1, 2, 1), pattern(1, 2, 1) - 32768);
    // zeroclip=true makes calibrated values below 0 zero, as ImageJ reports them.
    writeTiffPages(path("clip.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\ncf=0\nc0=-20\nc1=1\nvunit=Gray Value\nzeroclip=true\n");
    auto clip = openTiffSource(path("clip.tif"));
    EXPECT_TRUE(clip->warnings().empty());
    Volume clipped = readWholeSource(*clip);
    for (std::size_t k = 0; k < d.z; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i)
                ASSERT_EQ(clipped.value(i, j, k), std::max(0.0f, pattern(i, j, k) - 20))
                    << i << "," << j << "," << k;
    // A slope that rounds some samples would count their loss twice in a band's rows.
    writeTiffPages(path("tenth.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\ncf=0\nc0=0\nc1=0.1\nvunit=mm\n");
    EXPECT_FALSE(openTiffSource(path("tenth.tif"))->readsRows());
    // ImageJ applies no calibration without a value unit: neither does the reader.
    writeTiffPages(path("nounit.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\ncf=0\nc0=-32768.0\nc1=1.0\n");
    auto nounit = openTiffSource(path("nounit.tif"));
    EXPECT_EQ(nounit->type(), ValueType::U16);
    expectPattern(*nounit, d);
    // Other calibrations are not applied, and said so.
    writeTiffPages(path("poly.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\ncf=1\nc0=1\nc1=2\nc2=3\n");
    auto poly = openTiffSource(path("poly.tif"));
    expectOneWarning(*poly,
                     "poly.tif: its ImageJ value calibration (cf=1) is "
                     "not applied");
    expectPattern(*poly, d);
}

TEST_F(ImageJTiff, StacksGiveAllTheirImages)
{
    const Dims d{6, 4, 3};
    const std::vector<std::pair<std::uint32_t, std::uint32_t>> pages(3, {6, 4});
    // (Hyperstacks: the Hyperstacks tests below.) More images than pages, in pages
    // of their own, is a file that lost some.
    writeTiffPages(path("lost.tif"), pages, 0, COMPRESSION_NONE, 1, "ImageJ=1.54f\nimages=6\n");
    std::string e = errorOf([&] { openTiffSource(path("lost.tif")); });
    EXPECT_NE(e.find("lost.tif: its ImageJ description says 6 images, but it has 3 pages"),
              std::string::npos)
        << e;
    // A count ImageJ cannot use it ignores; the reader too, and says so.
    writeTiffPages(path("badcount.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\nframes=abc\n");
    auto badcount = openTiffSource(path("badcount.tif"));
    expectOneWarning(*badcount,
                     "gives frames=abc (expected a whole number of at "
                     "least 1); 1 taken");
    // Over 4 GiB ImageJ writes one directory, the other images right after the first: all of
    // them are read, in either byte order, and a file cut short is refused when opened.
    for (const bool big : {false, true}) {
        SCOPED_TRACE(big ? "big-endian" : "little-endian");
        writeOneDirectoryStack(path("one.tif"), 6, 4, 3, "ImageJ=1.54f\nimages=3\nslices=3\n", big);
        auto one = openTiffSource(path("one.tif"));
        ASSERT_EQ(one->dims(), d);
        expectPattern(*one, d);
        expectPatternRows(*one, 1, 2, 1, 3);
    }
    fs::resize_file(path("one.tif"), fs::file_size(path("one.tif")) - 10);
    expectError([&] { openTiffSource(path("one.tif")); },
                "one.tif: its ImageJ description says 3 images of 48 bytes from byte 166 on, "
                "but the file ends early: its 300 bytes hold 2");
    // A count with pages of its own that disagree with it is refused rather than guessed at.
    writeTiffPages(path("short.tif"), {{6, 4}, {6, 4}}, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\n");
    expectError([&] { openTiffSource(path("short.tif")); },
                "short.tif: its ImageJ description says 3 images, but it has 2 pages");
}

TEST_F(ImageJTiff, HyperstacksGiveTheChannelAndFrameChosen)
{
    // The planes chosen: VolumeChoice{series, channel, frame}, {} for one not given.
    // An ImageJ hyperstack of 2 channels, 3 slices and 2 frames: its 12 pages go channel
    // fastest, then slice, then frame (ImageJ's order, xyczt).
    writeTiffPages(path("hyper.tif"), Pages(12, {6, 4}), 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=12\nchannels=2\nslices=3\nframes=2\nhyperstack=true\n"
                   "unit=micron\nspacing=2\n",
                   2, 2);
    expectTiffRefused(path("hyper.tif"), {},
                      "hyper.tif: an ImageJ hyperstack holds 2 channels and 2 frames; choose one "
                      "of each with --channel (0 to 1) and --frame (0 to 1)");
    expectTiffRefused(path("hyper.tif"), VolumeChoice{{}, 1, {}},
                      "hyper.tif: an ImageJ hyperstack holds 2 frames; choose one with --frame (0 "
                      "to 1)");
    auto hyper = openTiffSource(path("hyper.tif"), VolumeChoice{{}, 1, 1});
    expectPages(*hyper, {6, 4, 3}, {7, 9, 11});  // c + 2 (z + 3 t)
    EXPECT_EQ(hyper->spacing(), (std::array<double, 3>{0.5, 0.5, 2}));
    EXPECT_NE(hyper->description().find("(channel 1 of 2, frame 1 of 2)"), std::string::npos)
        << hyper->description();
    expectPages(*openTiffSource(path("hyper.tif"), VolumeChoice{{}, 0, 0}), {6, 4, 3}, {0, 2, 4});
    expectTiffRefused(path("hyper.tif"), VolumeChoice{{}, 2, 0},
                      "hyper.tif: an ImageJ hyperstack holds 2 channels, so no channel 2 "
                      "(--channel counts from 0)");
    expectTiffRefused(path("hyper.tif"), VolumeChoice{1, {}, {}}, "holds 1 series, so no series 1");
    // Counts that do not multiply to the images are refused, not guessed.
    writeTiffPages(path("odd.tif"), Pages(12, {6, 4}), 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=12\nchannels=2\nslices=4\nframes=2\n");
    expectTiffRefused(path("odd.tif"), VolumeChoice{{}, 0, 0},
                      "odd.tif: an ImageJ hyperstack of 2 channels, 4 slices and 2 frames in 12 "
                      "images (expected channels x slices x frames images)");
    // Without slices=, the slices are the images over channels and frames.
    writeTiffPages(path("noslices.tif"), Pages(6, {6, 4}), 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=6\nchannels=3\n");
    expectPages(*openTiffSource(path("noslices.tif"), VolumeChoice{{}, 2, {}}), {6, 4, 2}, {2, 5});
}

TEST_F(ImageJTiff, HyperstacksOfOneDirectoryAreCheckedAtOpen)
{
    // A hyperstack ImageJ wrote in one directory (over 4 GiB): its images, chosen the same way.
    writeOneDirectoryStack(path("one.tif"), 5, 3, 6, "ImageJ=1.54f\nimages=6\nchannels=2\n", false);
    expectPages(*openTiffSource(path("one.tif"), VolumeChoice{{}, 1, {}}), {5, 3, 3}, {1, 3, 5});
    // ... and one that ends early is said when it is opened, not when a conversion reaches the
    // slice.
    // Cut by an image and a byte: the images start 6 x 30 bytes before the old end, and 4 of
    // them remain whole.
    const std::uintmax_t whole = fs::file_size(path("one.tif")), cut = whole - 5 * 3 * 2 - 1;
    fs::resize_file(path("one.tif"), cut);
    expectTiffRefused(path("one.tif"), VolumeChoice{{}, 1, {}},
                      "one.tif: its ImageJ description says 6 images of 30 bytes from byte " +
                          std::to_string(whole - 6 * 30) + " on, but the file ends early: its " +
                          std::to_string(cut) + " bytes hold 4");
}

TEST_F(ImageJTiff, RgbStacksGiveAChannelEachSample)
{
    const Dims d{6, 4, 3};
    // ImageJ keeps RGB stacks as pages of three samples; of a hyperstack, its channels (1 for
    // RGB) times the samples are the channels.
    SampleLayout ij;
    ij.description = "ImageJ=1.54f\nimages=3\nslices=3\n";
    writeSamplePages(path("ijrgb.tif"), 6, 4, 3, 3, ij);
    expectPages(*openTiffSource(path("ijrgb.tif"), VolumeChoice{{}, 2, {}}), d, {2, 5, 8});
    ij.description = "ImageJ=1.54f\nimages=4\nslices=2\nframes=2\nhyperstack=true\n";
    writeSamplePages(path("ijrgbt.tif"), 6, 4, 4, 3, ij);
    expectPages(*openTiffSource(path("ijrgbt.tif"), VolumeChoice{{}, 1, 1}), {6, 4, 2}, {7, 10});
    expectTiffRefused(path("ijrgbt.tif"), {},
                      "ijrgbt.tif: an ImageJ hyperstack holds 3 channels and 2 frames; choose "
                      "one of each with --channel (0 to 2) and --frame (0 to 1)");
    // ... and RGB stacks over 4 GiB with one directory, the images after the first.
    for (const bool big : {false, true}) {
        SCOPED_TRACE(big);
        writeOneDirectoryStack(path("ij1rgb.tif"), 5, 3, 4, "ImageJ=1.54f\nimages=4\nslices=4\n",
                               big, 3);
        expectPages(*openTiffSource(path("ij1rgb.tif"), VolumeChoice{{}, 2, {}}), {5, 3, 4},
                    {2, 5, 8, 11});
    }
}

TEST_F(ImageJTiff, OneDirectoryStacksOfPlanesOfSamplesAreRefused)
{
    // ImageJ writes the images after the first of a one-directory stack with a pixel's samples
    // together: planes of their own are refused, not read as if together.
    SampleLayout planes;
    planes.separate = true;
    planes.rowsPerStrip = 4;
    planes.description = "ImageJ=1.54f\nimages=2\nslices=2\n";
    writeSamplePages(path("ij-planes.tif"), 6, 4, 1, 3, planes);
    expectTiffRefused(path("ij-planes.tif"), VolumeChoice{{}, 0, {}},
                      "ij-planes.tif: its ImageJ description says 2 images, but it has one page, "
                      "its samples in planes of their own");
}

}  // namespace
}  // namespace brickcast
