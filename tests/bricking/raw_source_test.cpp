// SPDX-License-Identifier: MIT
// The raw reader on a stream of voxels written here: header bytes skipped, byte order, spacing.
#include "sources/slice_source.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"
#include "testing/source_checks.h"
#include "testing/source_files.h"

#include <fstream>

namespace brickcast {
namespace {

using testing::errorOf;
using testing::expectPattern;
using testing::pattern;

class RawSource : public testing::ScratchDirTest {};

TEST_F(RawSource, StreamsWithOffsetAndEndianness)
{
    Dims d{5, 4, 3};
    std::ofstream out(path("v.raw"), std::ios::binary);
    out.write("HEAD", 4);
    for (std::size_t k = 0; k < d.z; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i) {
                std::uint16_t v = std::uint16_t(pattern(i, j, k));
                unsigned char be[2] = {std::uint8_t(v >> 8), std::uint8_t(v & 0xff)};
                out.write(reinterpret_cast<char*>(be), 2);
            }
    out.close();
    auto s = openRawSource({path("v.raw"), d, RawType::U16, Endian::Big, 4, {1, 1, 2}});
    EXPECT_EQ(s->type(), ValueType::U16);
    EXPECT_EQ(s->spacing()[2], 2.0);
    expectPattern(*s, d);
    std::string e = errorOf([&] {
        openRawSource({path("v.raw"), {5, 4, 4}, RawType::U16, Endian::Big, 4, {1, 1, 1}});
    });
    EXPECT_NE(e.find("expected 164 bytes"), std::string::npos) << e;
    EXPECT_NE(e.find("file has 124"), std::string::npos) << e;
}

}  // namespace
}  // namespace brickcast
