// SPDX-License-Identifier: MIT
// What is common to the sources: generator specs, rows read where they lie in uncompressed files,
// the kinds of file a series, channel or frame is chosen in, and volumes Debian packages that
// convert to stores. Each format's reader: <format>_source_test.cpp.
#include "sources/slice_source.h"

#include "store/brick_store.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"
#include "testing/source_checks.h"
#include "testing/source_files.h"

#include <cstring>
#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

using testing::errorOf;
using testing::expectError;
using testing::expectPatternRows;
using testing::writeNifti;
using testing::writeNrrd;

class Sources : public testing::ScratchDirTest {};

TEST_F(Sources, GeneratorSpecs)
{
    auto g = openGeneratorSource("ramp:8x4x2:u8");
    EXPECT_EQ(g->dims(), (Dims{8, 4, 2}));
    EXPECT_EQ(g->type(), ValueType::U8);
    EXPECT_EQ(openGeneratorSource("marschner-lobb:16")->dims(), (Dims{16, 16, 16}));
    EXPECT_EQ(openGeneratorSource("mixing-layer")->dims(), (Dims{682, 61, 132}));
    EXPECT_NE(errorOf([] { openGeneratorSource("ramp:12q"); }).find("expected NAME[:N or :NxMxK]"),
              std::string::npos);
    EXPECT_NE(errorOf([] { openGeneratorSource("dragon:8"); }).find("unknown generator 'dragon'"),
              std::string::npos);
    EXPECT_NE(errorOf([] { openGeneratorSource("ramp:4294967296x4294967296x8"); }).find("overflow"),
              std::string::npos);
}

TEST_F(Sources, UncompressedFilesReadRowsWhereTheyLie)
{
    // What a conversion in bands reads: some rows of some slices, in any order, from where they
    // lie in the file (after an attached header, in a detached data file, after vox_offset).
    // Compressed data, and samples that do not convert to float exactly (a band's apron rows
    // are read twice, and their loss must be counted once), are read whole slices in order.
    const Dims d{6, 5, 4};
    writeNrrd(path("a.nrrd"), d, "raw", false);
    writeNrrd(path("h.nhdr"), d, "raw", true);
    writeNrrd(path("g.nrrd"), d, "gzip", false);
    nifti_set_debug_level(0);
    writeNifti(path("v.nii"), d, DT_INT16);
    writeNifti(path("v.nii.gz"), d, DT_INT16);
    for (const char* f : {"a.nrrd", "h.nhdr", "v.nii"}) {
        auto s =
            fs::path(f).extension() == ".nii" ? openNiftiSource(path(f)) : openNrrdSource(path(f));
        expectPatternRows(*s, 2, 2, 1, 4);
        expectPatternRows(*s, 0, 1, 4, 5);
        expectPatternRows(*s, 0, 4, 0, 5);
    }
    EXPECT_FALSE(openNrrdSource(path("g.nrrd"))->readsRows());
    EXPECT_FALSE(openNiftiSource(path("v.nii.gz"))->readsRows());
    {
        std::ofstream h(path("i.nhdr"));
        h << "NRRD0004\ntype: int32\ndimension: 3\nsizes: 6 5 4\nencoding: raw\nendian: little\n"
             "data file: i.raw\n";
        std::ofstream(path("i.raw"), std::ios::binary) << std::string(6 * 5 * 4 * 4, '\0');
    }
    EXPECT_FALSE(openNrrdSource(path("i.nhdr"))->readsRows());
    // A data file that is short is reported with the slice where its data end (here 67 bytes:
    // 2 slices of 30 and 7 bytes of the third), as a reading of whole slices reports it.
    fs::resize_file(path("h.raw"), 6 * 5 * 2 + 7);
    auto cut = openNrrdSource(path("h.nhdr"));
    std::vector<float> rows(6 * 3);
    expectError([&] { cut->readRows(3, 1, 1, 4, rows.data()); },
                "h.nhdr: the data end in slice 2 (67 of the 120 bytes");
}

TEST_F(Sources, SeriesChannelsAndFramesAreChosenInTiffNiftiAndNrrdFilesOnly)
{
    // A series, channel or frame given for a kind of file of one volume is refused.
    expectError(
        [&] {
            openSourceFile(path("x.vdb"), "density", VolumeChoice{{}, 1, {}});
        },
        "x.vdb: is an OpenVDB file; series, channels and frames are chosen in TIFF, NIfTI and "
        "NRRD files only");
}

TEST_F(Sources, DebianPackagedVolumesWhereInstalled)
{
    // shared/DATA.md: MRI templates from mricron-data, the VolPack head from libvolpack1-dev
    // (tools/setup.sh installs both). Each converts to a store that reads back bit-exactly.
    const std::string colin = "/usr/share/mricron/templates/ch2.nii.gz";
    const std::string macaque = "/usr/share/mricron/templates/inia19-t1-brain.nii.gz";
    const std::string head = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";
    if (!fs::exists(colin) || !fs::exists(head))
        GTEST_SKIP() << "mricron-data or libvolpack1-dev is not installed";
    struct Case {
        std::string file;
        Dims dims;
        ValueType type;
    };
    for (const Case& c : {Case{colin, {181, 217, 181}, ValueType::U8},
                          Case{macaque, {168, 206, 128}, ValueType::F32}}) {
        if (!fs::exists(c.file)) continue;
        auto src = openNiftiSource(c.file);
        EXPECT_EQ(src->dims(), c.dims) << c.file;
        EXPECT_EQ(src->type(), c.type) << c.file;
        Volume whole = readWholeSource(*openNiftiSource(c.file));
        ConvertOptions opt;
        opt.progress = false;
        std::string store = path(fs::path(c.file).stem().string() + ".bcs");
        convertToStore(*src, store, opt);
        auto s = BrickStore::open(store);
        // Every level-0 voxel from its brick equals the source voxel, bit for bit.
        const int b = s->info().brickSize, a = s->info().apron, e = s->info().edge();
        std::size_t mismatches = 0;
        for (const BrickRecord& r : s->records()) {
            if (r.level != 0) continue;
            BrickData d = s->read(r);
            for (int k = 0; k < b; ++k)
                for (int j = 0; j < b; ++j)
                    for (int i = 0; i < b; ++i) {
                        std::size_t x = r.coord[0] * b + i, y = r.coord[1] * b + j,
                                    z = r.coord[2] * b + k;
                        if (x >= c.dims.x || y >= c.dims.y || z >= c.dims.z) continue;
                        float want = float(whole.value(x, y, z)),
                              got = d.values[(std::size_t(k + a) * e + (j + a)) * e + (i + a)];
                        mismatches += std::memcmp(&want, &got, 4) != 0;
                    }
        }
        EXPECT_EQ(mismatches, 0u) << c.file;
        EXPECT_GT(s->info().valueMax, s->info().valueMin) << c.file;
    }
    // VolPack .den: a 62-byte header, then 128x128x84 u8 voxels.
    Volume den = readRaw({head, {128, 128, 84}, RawType::U8, Endian::Little, 62, {1, 1, 1}});
    ValueStats st = den.stats();
    EXPECT_GT(st.max, st.min + 50) << "a head, not a constant";
}

}  // namespace
}  // namespace brickcast
