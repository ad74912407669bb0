// SPDX-License-Identifier: MIT
#include "image/image_io.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include <unistd.h>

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

TEST(Exr, PipesAndFifosGetTheWholeFile)
{
    // A pipe cannot seek, where OpenEXR seeks back to write its table of line offsets: the bytes
    // that come out of the pipe are a complete EXR with the same channels and attributes. The
    // image is small enough for the pipe's buffer, so no reader needs to run beside the writer.
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const Image img = testImage();
    writeExr(img, "/proc/self/fd/" + std::to_string(fds[1]));
    ::close(fds[1]);
    std::string bytes;
    char buf[4096];
    for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) bytes.append(buf, std::size_t(n));
    ::close(fds[0]);
    const std::string file = tempPath("from_pipe.exr");
    std::ofstream(file, std::ios::binary) << bytes;
    const Image back = readExr(file);
    fs::remove(file);
    ASSERT_EQ(back.width(), img.width());
    ASSERT_EQ(back.height(), img.height());
    auto sorted = [](std::vector<std::string> v) {
        std::sort(v.begin(), v.end());
        return v;
    };
    EXPECT_EQ(sorted(back.channelNames()), sorted(img.channelNames()));
    for (const auto& name : img.channelNames())
        EXPECT_EQ(back.channel(name), img.channel(name)) << name;
    EXPECT_EQ(back.attributes().at("brickcast:rays"), "6");
}

TEST(Exr, UnwritableTargetIsAnIoErrorAndLeavesNothing)
{
    EXPECT_THROW(writeExr(testImage(), "/nonexistent-dir/x.exr"), IoError);
}

}  // namespace
}  // namespace brickcast
