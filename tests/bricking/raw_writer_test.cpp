// SPDX-License-Identifier: MIT
// The raw writer: every value type read back by the raw reader voxel for voxel, slab by slab,
// its report, and the refusal to replace a file unless forced.
#include "sources/raw_writer.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"

#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

class RawWriter : public testing::ScratchDirTest {};

TEST_F(RawWriter, EveryTypeReadsBackVoxelForVoxel)
{
    for (const char* type : {"u8", "u16", "f32"}) {
        SCOPED_TRACE(type);
        const std::string spec = std::string("marschner-lobb:9x7x5:") + type;
        auto source = openGeneratorSource(spec);
        RawWriteOptions opt;
        opt.progress = false;
        opt.slabBytes = 2 * 9 * 7 * sizeof(float);  // two slices a slab: the last one is short
        const RawWriteReport r = writeRaw(*source, path("v.raw"), opt);
        const std::size_t size = valueTypeSize(source->type());
        EXPECT_EQ(r.bytes, 9u * 7 * 5 * size);
        EXPECT_EQ(std::filesystem::file_size(path("v.raw")), r.bytes);
        EXPECT_EQ(r.type, source->type());
        EXPECT_EQ(r.nonFinite, 0u);

        RawSpec raw;
        raw.path = path("v.raw");
        raw.dims = {9, 7, 5};
        raw.type = parseRawType(type);
        const Volume back = readRaw(raw);
        auto again = openGeneratorSource(spec);
        std::vector<float> want(9 * 7 * 5);
        again->readSlab(0, 5, want.data());
        double lo = want[0], hi = want[0];
        for (std::size_t i = 0; i < want.size(); ++i) {
            ASSERT_EQ(back.value(i), want[i]) << "voxel " << i;
            lo = std::min(lo, double(want[i]));
            hi = std::max(hi, double(want[i]));
        }
        EXPECT_EQ(r.valueMin, lo);
        EXPECT_EQ(r.valueMax, hi);
        std::filesystem::remove(path("v.raw"));
    }
}

TEST_F(RawWriter, ReplacesAFileOnlyWhenForced)
{
    std::ofstream(path("v.raw")) << "old";
    auto source = openGeneratorSource("ramp:4:u8");
    RawWriteOptions opt;
    opt.progress = false;
    try {
        writeRaw(*source, path("v.raw"), opt);
        FAIL() << "replaced without force";
    } catch (const ValueError& e) {
        EXPECT_EQ(std::string(e.what()),
                  path("v.raw") + ": already exists (pass --force to replace it)");
    }
    EXPECT_EQ(std::filesystem::file_size(path("v.raw")), 3u);
    opt.force = true;
    EXPECT_EQ(writeRaw(*source, path("v.raw"), opt).bytes, 64u);
    EXPECT_EQ(std::filesystem::file_size(path("v.raw")), 64u);
    std::filesystem::create_directory(path("folder.raw"));
    EXPECT_THROW(writeRaw(*source, path("folder.raw"), opt), IoError);
}

}  // namespace
}  // namespace brickcast
