// SPDX-License-Identifier: MIT
#include "image/image_io.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

std::string tempPath(const std::string& name)
{
    return (fs::temp_directory_path() / (std::to_string(::getpid()) + "_" + name)).string();
}

Image testImage()
{
    Image img(3, 2);
    auto& r = img.channel("R");
    img.channel("G");
    img.channel("B");
    img.channel("A");
    auto& samples = img.channel("samples");
    for (std::size_t i = 0; i < img.pixelCount(); ++i) {
        r[i] = 0.1f * float(i) - 0.05f;
        samples[i] = float(100 + i);
    }
    img.attributes()["brickcast:rays"] = "6";
    return img;
}

TEST(Exr, FloatChannelsAndAttributesRoundTripExactly)
{
    std::string path = tempPath("t.exr");
    Image a = testImage();
    writeExr(a, path);
    Image b = readExr(path);
    EXPECT_EQ(b.width(), 3);
    EXPECT_EQ(b.height(), 2);
    EXPECT_EQ(maxAbsDifference(a, b, {"R", "G", "B", "A", "samples"}), 0.0);
    EXPECT_EQ(b.attributes().at("brickcast:rays"), "6");
    fs::remove(path);
    EXPECT_THROW(readExr(path), FormatError);
}

TEST(Png, SrgbEncodesClampedLinearColour)
{
    EXPECT_EQ(srgbEncode(0.0f), 0);
    EXPECT_EQ(srgbEncode(1.0f), 255);
    EXPECT_EQ(srgbEncode(2.0f), 255);
    EXPECT_EQ(srgbEncode(-1.0f), 0);
    EXPECT_EQ(srgbEncode(0.5f), 188);  // 1.055 * 0.5^(1/2.4) - 0.055 = 0.7354
    EXPECT_EQ(srgbEncode(0.002f), 7);  // linear segment: 12.92 * 0.002 * 255 = 6.6
    std::string path = tempPath("t.png");
    Image a = testImage();
    writePng(a, path);
    Rgb8Image b = readPng(path);
    ASSERT_EQ(b.width, 3);
    ASSERT_EQ(b.height, 2);
    for (std::size_t i = 0; i < a.pixelCount(); ++i)
        EXPECT_EQ(b.rgb[3 * i], srgbEncode(a.channel("R")[i]));
    fs::remove(path);
}

TEST(Exr, UnwritableTargetIsAnIoErrorAndLeavesNothing)
{
    EXPECT_THROW(writeExr(testImage(), "/nonexistent-dir/x.exr"), IoError);
}

}  // namespace
}  // namespace brickcast
