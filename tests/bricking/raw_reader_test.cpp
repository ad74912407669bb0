// SPDX-License-Identifier: MIT
#include "sources/raw_reader.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

std::string writeBytes(const std::string& name, const std::vector<unsigned char>& bytes)
{
    std::string path =
        (std::filesystem::temp_directory_path() / (name + std::to_string(::getpid()))).string();
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    return path;
}

TEST(RawReader, HonoursOffsetEndiannessAndType)
{
    // 3-byte header, then 2x1x1 u16 big-endian: 0x0102, 0xA0B0.
    std::string path = writeBytes("raw_u16be", {9, 9, 9, 0x01, 0x02, 0xA0, 0xB0});
    RawSpec spec{path, {2, 1, 1}, RawType::U16, Endian::Big, 3, {1, 1, 2}};
    Volume v = readRaw(spec);
    EXPECT_EQ(v.type(), ValueType::U16);
    EXPECT_EQ(v.value(0), 0x0102);
    EXPECT_EQ(v.value(1), 0xA0B0);
    EXPECT_EQ(v.spacing()[2], 2.0);
    spec.endian = Endian::Little;
    EXPECT_EQ(readRaw(spec).value(0), 0x0201);
    std::filesystem::remove(path);

    float f[2] = {1.5f, -2.25f};
    std::vector<unsigned char> bytes(8);
    std::memcpy(bytes.data(), f, 8);
    path = writeBytes("raw_f32", bytes);
    Volume vf = readRaw({path, {1, 2, 1}, RawType::F32, Endian::Little, 0, {1, 1, 1}});
    EXPECT_EQ(vf.value(1), -2.25);
    std::filesystem::remove(path);

    path = writeBytes("raw_i16", {0xFF, 0xFF, 0x00, 0x80});
    Volume vi = readRaw({path, {2, 1, 1}, RawType::I16, Endian::Little, 0, {1, 1, 1}});
    EXPECT_EQ(vi.value(0), -1.0);
    EXPECT_EQ(vi.value(1), -32768.0);
    std::filesystem::remove(path);
}

TEST(RawReader, SizeMismatchNamesExpectedAndActualBytes)
{
    std::string path = writeBytes("raw_short", std::vector<unsigned char>(10, 0));
    try {
        readRaw({path, {2, 2, 2}, RawType::U16, Endian::Little, 4, {1, 1, 1}});
        FAIL() << "expected a FormatError";
    } catch (const FormatError& e) {
        std::string msg = e.what();
        EXPECT_NE(msg.find("expected 20 bytes"), std::string::npos) << msg;
        EXPECT_NE(msg.find("file has 10"), std::string::npos) << msg;
        EXPECT_EQ(msg.rfind(path, 0), 0u) << "the message starts with the file name: " << msg;
    }
    std::filesystem::remove(path);
    EXPECT_THROW(
        readRaw({"/nonexistent.raw", {1, 1, 1}, RawType::U8, Endian::Little, 0, {1, 1, 1}}),
        IoError);
    EXPECT_THROW(
        readRaw({"/nonexistent.raw", {0, 1, 1}, RawType::U8, Endian::Little, 0, {1, 1, 1}}),
        ValueError);
}

}  // namespace
}  // namespace brickcast
