// SPDX-License-Identifier: MIT
// The NRRD reader (Teem) on small files written here: encodings, orientation, detached data and
// data split over files, axes of components and time, and the headers Teem would misread.
#include "sources/slice_source.h"

#include "core/error.h"
#include "core/interrupt.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"
#include "testing/source_checks.h"
#include "testing/source_files.h"

#include <zlib.h>

#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

using testing::errorOf;
using testing::expectError;
using testing::expectPattern;
using testing::NrrdAxis;
using testing::nrrdValue;
using testing::patternSlices;
using testing::writeGzip;
using testing::writeNrrd;
using testing::writeNrrdAxes;

class NrrdSource : public testing::ScratchDirTest {};

TEST_F(NrrdSource, RawGzipAndDetachedHeaders)
{
    Dims d{6, 5, 4};
    writeNrrd(path("a.nrrd"), d, "raw", false);
    writeNrrd(path("g.nrrd"), d, "gzip", false);
    writeNrrd(path("h.nhdr"), d, "raw", true);
    for (const char* f : {"a.nrrd", "g.nrrd", "h.nhdr"}) {
        auto s = openNrrdSource(path(f));
        EXPECT_EQ(s->type(), ValueType::U8) << f;
        EXPECT_EQ(s->spacing(), (std::array<double, 3>{0.5, 0.5, 2})) << f;
        EXPECT_EQ(s->orientation().origin, (std::array<double, 3>{10, 20, 30})) << f;
        expectPattern(*s, d);
    }
    // Compressed data skip their byte skip in the decompressed stream (Teem's rule).
    {
        std::ofstream(path("gskip.nrrd"), std::ios::binary)
            << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\nencoding: gzip\n"
               "byte skip: 3\n\n";
        const std::string data = "HDR" + patternSlices(d, 0, d.z);
        gzFile gz = gzopen(path("gskip.nrrd").c_str(), "ab");
        gzwrite(gz, data.data(), unsigned(data.size()));
        gzclose(gz);
        SCOPED_TRACE("gskip.nrrd");
        expectPattern(*openNrrdSource(path("gskip.nrrd")), d);
    }
}

TEST_F(NrrdSource, OrientsItsAxesInTheStoresRasFrame)
{
    Dims d{6, 5, 4};
    // Orientation in the store's RAS frame: an LPS header's world x and y flip; a rotated one
    // keeps its directions, and each axis's length is its spacing.
    writeNrrd(path("lps.nrrd"), d, "raw", false, "left-posterior-superior",
              "(0,0.5,0) (-0.5,0,0) (0,0,2)");
    auto lps = openNrrdSource(path("lps.nrrd"));
    EXPECT_EQ(lps->spacing(), (std::array<double, 3>{0.5, 0.5, 2}));
    // Columns: index x goes to LPS +y, i.e. RAS -y; index y to LPS -x, i.e. RAS +x.
    EXPECT_EQ(lps->orientation().axes, (std::array<double, 9>{0, 1, 0, -1, 0, 0, 0, 0, 1}));
    EXPECT_EQ(lps->orientation().origin, (std::array<double, 3>{-10, -20, 30}));
    writeNrrd(path("a.nrrd"), d, "raw", false);
    auto ras = openNrrdSource(path("a.nrrd"));
    EXPECT_EQ(ras->orientation().axes, (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
    EXPECT_TRUE(ras->warnings().empty());
    // A direction of no length, or none for an axis of the volume, is made perpendicular to the
    // others, at spacing 1, and said (under --spacing too: it is the axis, not only its length).
    writeNrrd(path("nodir.nrrd"), d, "raw", false, "right-anterior-superior",
              "(0,0,0) none (0,0,2)");
    auto nodir = openNrrdSource(path("nodir.nrrd"));
    EXPECT_EQ(nodir->spacing(), (std::array<double, 3>{1, 1, 2}));
    EXPECT_EQ(nodir->orientation().axes, (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
    const std::vector<SourceWarning> w = nodir->warnings();
    ASSERT_EQ(w.size(), 2u);
    EXPECT_EQ(w[0].text, path("nodir.nrrd") +
                             ": the space direction of axis 0 is (0,0,0) (expected a vector of "
                             "positive length); the axis is made perpendicular to the others, "
                             "with spacing 1");
    EXPECT_NE(w[1].text.find("the space direction of axis 1 is none (expected"), std::string::npos)
        << w[1].text;
    EXPECT_FALSE(w[0].spacing || w[1].spacing);
    // Where the index axis would repeat another, the cross product of the other two is taken
    // (right-handed): axis 1 runs along +x, axis 2 along +z, so axis 0 along -y.
    writeNrrd(path("repeat.nrrd"), d, "raw", false, "right-anterior-superior",
              "(0,0,0) (2,0,0) (0,0,3)");
    auto repeat = openNrrdSource(path("repeat.nrrd"));
    EXPECT_EQ(repeat->spacing(), (std::array<double, 3>{1, 2, 3}));
    EXPECT_EQ(repeat->orientation().axes, (std::array<double, 9>{0, 1, 0, -1, 0, 0, 0, 0, 1}));
    // The completion is made in the store's RAS frame: the same anterior and superior axes given
    // in LAS (a left-handed frame) still complete to +x, toward the patient's right.
    writeNrrd(path("las.nrrd"), d, "raw", false, "left-anterior-superior",
              "(0,0,0) (0,2,0) (0,0,3)");
    EXPECT_EQ(openNrrdSource(path("las.nrrd"))->orientation().axes,
              (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
}

TEST_F(NrrdSource, PlacesItsAxesBySpacingsAndAxisMins)
{
    Dims d{6, 5, 4};
    writeNrrd(path("h.nhdr"), d, "raw", true);  // h.raw, the data of both headers
    // Without a space, a negative spacing runs its axis backwards (Teem itself refuses 0 and
    // Inf).
    std::ofstream(path("negsp.nhdr"))
        << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\nspacings: -2 0.5 nan\n"
           "encoding: raw\ndata file: h.raw\n";
    auto negsp = openNrrdSource(path("negsp.nhdr"));
    EXPECT_EQ(negsp->spacing(), (std::array<double, 3>{2, 0.5, 1}));
    EXPECT_EQ(negsp->orientation().axes, (std::array<double, 9>{-1, 0, 0, 0, 1, 0, 0, 0, 1}));
    EXPECT_TRUE(negsp->warnings().empty()) << "nan is the format's own 'not known'";
    expectPattern(*negsp, d);
    // Axis mins place the axes: the first sample for node centering, half a step before it for
    // cell centering (Teem's default), the step from the spacing or from the axis max.
    std::ofstream(path("mins.nhdr"))
        << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\nspacings: -2 0.5 nan\n"
           "axis mins: 10 1 3\naxis maxs: nan nan 11\ncenters: node ??? cell\n"
           "encoding: raw\ndata file: h.raw\n";
    auto mins = openNrrdSource(path("mins.nhdr"));
    EXPECT_EQ(mins->orientation().origin, (std::array<double, 3>{10, 1.25, 4}));
    EXPECT_EQ(mins->spacing(), (std::array<double, 3>{2, 0.5, 2})) << "z: (11 - 3) / 4 cells";
}

TEST_F(NrrdSource, CountsIntegersThatRoundToFloats)
{
    // 32-bit integers beyond 2^24 round to the nearest float: the source counts them and the
    // largest error (16777217 -> 16777216, 16777219 -> 16777220, 2147483647 -> 2^31: 1 each).
    {
        const std::int32_t values[4] = {5, 16777217, 16777219, 2147483647};
        std::ofstream h(path("i32.nrrd"), std::ios::binary);
        h << "NRRD0004\ntype: int32\ndimension: 3\nsizes: 4 1 1\nencoding: raw\nendian: little\n\n";
        h.write(reinterpret_cast<const char*>(values), sizeof values);
    }
    auto i32 = openNrrdSource(path("i32.nrrd"));
    EXPECT_EQ(i32->loss().inexactVoxels, 0u) << "nothing read yet";
    std::vector<float> row(4);
    i32->readSlab(0, 1, row.data());
    EXPECT_EQ(i32->loss().inexactVoxels, 3u);
    EXPECT_EQ(i32->loss().maxError, 1.0);
    EXPECT_EQ(row[1], 16777216.0f);
}

TEST_F(NrrdSource, RefusesOtherEncodingsAndFilesThatAreNoNrrd)
{
    Dims d{6, 5, 4};
    writeNrrd(path("t.nrrd"), d, "ascii", false);
    std::string e = errorOf([&] { openNrrdSource(path("t.nrrd")); });
    EXPECT_NE(e.find("unsupported NRRD encoding 'ASCII' (expected raw or gzip)"), std::string::npos)
        << e;
    std::ofstream(path("bad.nrrd")) << "not a nrrd\n";
    EXPECT_NE(
        errorOf([&] { openNrrdSource(path("bad.nrrd")); }).find("bad.nrrd: not a readable NRRD"),
        std::string::npos);
}

TEST_F(NrrdSource, ReadsLinesEndedByCrLfButNotByCrThenCrLf)
{
    Dims d{6, 5, 4};
    // Lines may end in CR LF (Teem reads them so): the header's empty line is "\r", and the
    // data that follow hold NUL bytes.
    std::ofstream(path("crlf.nrrd"), std::ios::binary)
        << "NRRD0004\r\ntype: uint8\r\ndimension: 3\r\nsizes: 6 5 4\r\nencoding: raw\r\n\r\n"
        << patternSlices(d, 0, d.z);
    {
        SCOPED_TRACE("crlf.nrrd");
        expectPattern(*openNrrdSource(path("crlf.nrrd")), d);
    }
    // Lines ended by CR alone, and then an empty line ended by CR LF: Teem takes CR LF as one
    // line end, so whether the LF is the first data byte is not known, and the header is refused.
    std::ofstream(path("crmix.nrrd"), std::ios::binary)
        << "NRRD0004\rtype: uint8\rdimension: 3\rsizes: 6 5 4\rencoding: raw\r\r\n"
        << patternSlices(d, 0, d.z);
    expectError([&] { openNrrdSource(path("crmix.nrrd")); },
                "crmix.nrrd: not a readable NRRD (header line 6 ends the header with CR LF "
                "after lines ended by CR alone");
}

TEST_F(NrrdSource, RefusesHeaderLinesTeemWouldMisread)
{
    Dims d{6, 5, 4};
    // A header path Teem would quote past its message buffer is refused by its length.
    {
        fs::path deep = path("");
        while (deep.string().size() < 950) deep /= std::string(100, 'f');
        fs::create_directories(deep);
        std::ofstream(deep / "h.nrrd") << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 x\n\n";
        expectError([&] { openNrrdSource((deep / "h.nrrd").string()); },
                    "characters; at most 900 are read");
    }
    // A malformed line long enough to overflow Teem's 1025-byte message buffer when quoted
    // ("sizes: 6 5 " is 11 characters) is refused before Teem reads it.
    std::ofstream(path("long.nrrd")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 "
                                     << std::string(3000, 'x') << "\nencoding: raw\n\n";
    expectError([&] { openNrrdSource(path("long.nrrd")); },
                "long.nrrd: not a readable NRRD (header line 4 is 3011 characters long; at "
                "most 512 are read)");
    // A header whose last line has no line end: Teem 1.12 drops that line (here the origin would
    // be lost without a word; in a list of data files its message reads past the line).
    std::ofstream(path("noend.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                         "encoding: raw\ndata file: h.raw\nspace origin: (1,2,3)";
    expectError([&] { openNrrdSource(path("noend.nhdr")); },
                "noend.nhdr: not a readable NRRD (header line 7 ends the file without a line "
                "end");
    // Teem splits a line at its first ": ": a field line that merely holds ":=" later, or a
    // "content:" with no space after the colon, is no key/value pair or content line to it, and
    // is limited like the others (review found both overflowing Teem's message buffer).
    for (const std::string& line : {"spacings: " + std::string(3000, 'A') + " :=",
                                    "content:" + std::string(3000, 'A') + ": x"}) {
        std::ofstream(path("kv.nrrd")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\n"
                                       << line << "\nencoding: raw\n\n";
        expectError([&] { openNrrdSource(path("kv.nrrd")); },
                    "kv.nrrd: not a readable NRRD (header line 5 is " +
                        std::to_string(line.size()) + " characters long");
    }
    // Real key/value pairs, comments and content may be long.
    std::ofstream(path("kvok.nrrd"), std::ios::binary)
        << "NRRD0004\n# " << std::string(3000, 'c') << "\ncontent: " << std::string(3000, 't')
        << "\ntype: uint8\ndimension: 3\nsizes: 6 5 4\nDICOM:=" << std::string(3000, 'v')
        << ": x\nencoding: raw\n\n"
        << patternSlices(d, 0, d.z);
    {
        SCOPED_TRACE("kvok.nrrd");
        expectPattern(*openNrrdSource(path("kvok.nrrd")), d);
    }
    // A NUL byte in the header (Teem's own message would read past the line; found by the fuzzer).
    std::ofstream(path("nul.nrrd"), std::ios::binary) << std::string(
        "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\nencoding: raw\nd\0x\n\n\1", 67);
    expectError([&] { openNrrdSource(path("nul.nrrd")); },
                "nul.nrrd: not a readable NRRD (header line 6 holds a NUL byte)");
}

/// Component c at time point t of @p s, read slice by slice and, where it reads rows, in a band.
void expectVolume(SliceSource& s, Dims dims, std::size_t c, std::size_t t)
{
    ASSERT_EQ(s.dims(), dims);
    const Volume whole = readWholeSource(s);
    for (std::size_t k = 0; k < dims.z; ++k)
        for (std::size_t j = 0; j < dims.y; ++j)
            for (std::size_t i = 0; i < dims.x; ++i)
                ASSERT_EQ(whole.value(i, j, k), nrrdValue(i, j, k, c, t))
                    << s.description() << " " << i << "," << j << "," << k;
    if (!s.readsRows()) return;
    // Two rows (from y 2) of two slices (from z 3), or what the volume has.
    const std::size_t z0 = std::min<std::size_t>(3, dims.z - 1),
                      y0 = std::min<std::size_t>(2, dims.y - 1);
    const std::size_t nz = std::min<std::size_t>(2, dims.z - z0),
                      ny = std::min<std::size_t>(2, dims.y - y0);
    std::vector<float> rows(dims.x * ny * nz);
    s.readRows(z0, nz, y0, y0 + ny, rows.data());
    for (std::size_t k = 0; k < nz; ++k)
        for (std::size_t j = 0; j < ny; ++j)
            for (std::size_t i = 0; i < dims.x; ++i)
                ASSERT_EQ(rows[(k * ny + j) * dims.x + i], nrrdValue(i, j + y0, k + z0, c, t))
                    << s.description() << " rows";
}

TEST_F(NrrdSource, VectorAndTimeAxesAreChosen)
{
    const Dims d{7, 6, 5};
    // Components interleaved (a voxel's samples side by side) and time points after the volume:
    // every volume, of raw and gzip data.
    const std::vector<NrrdAxis> ct{{'c', 3}, {'x', 7}, {'y', 6}, {'z', 5}, {'t', 2}};
    for (const char* f : {"ct.nrrd", "ctg.nrrd"}) {
        SCOPED_TRACE(f);
        writeNrrdAxes(path(f), ct, "kinds: vector domain domain domain time\n",
                      f == std::string("ct.nrrd") ? "raw" : "gzip");
        for (std::size_t c = 0; c < 3; ++c)
            for (std::size_t t = 0; t < 2; ++t) {
                auto s = openNrrdSource(path(f), VolumeChoice{{}, c, t});
                expectVolume(*s, d, c, t);
                // Rows are gathered where they lie in a plain file (the bands' path, tested by
                // expectVolume), read in order from gzip.
                EXPECT_EQ(s->readsRows(), f == std::string("ct.nrrd"));
                EXPECT_EQ(s->description(), "nrrd " + path(f) + " (component " + std::to_string(c) +
                                                " of 3, time point " + std::to_string(t) +
                                                " of 2)");
            }
        expectError([&] { openNrrdSource(path(f)); },
                    std::string(f) +
                        ": the file holds 3 components and 2 time points; choose one of each "
                        "with --channel (0 to 2) and --frame (0 to 1)");
        expectError(
            [&] {
                openNrrdSource(path(f), VolumeChoice{{}, 3, 0});
            },
            "holds 3 components, so no component 3 (--channel counts from 0)");
        expectError(
            [&] {
                openNrrdSource(path(f), VolumeChoice{1, 0, 0});
            },
            "holds 1 series, so no series 1");
    }
}

TEST_F(NrrdSource, ReadsTimePointsLastAndDetachedFilesOfSlices)
{
    const Dims d{7, 6, 5};
    // Space directions tell the volume's axes (none for the others). Time points last in one raw
    // file: the volume's voxels lie together, from the chosen one's first, and rows are read
    // where they lie.
    writeNrrdAxes(path("tl.nrrd"), {{'x', 7}, {'y', 6}, {'z', 5}, {'t', 3}},
                  "space: left-posterior-superior\nspace directions: (0.5,0,0) (0,0.5,0) (0,0,2) "
                  "none\nkinds: space space space time\n",
                  "raw");
    for (std::size_t t = 0; t < 3; ++t) {
        auto s = openNrrdSource(path("tl.nrrd"), VolumeChoice{{}, {}, t});
        EXPECT_TRUE(s->readsRows());
        expectVolume(*s, d, 0, t);
        EXPECT_EQ(s->spacing(), (std::array<double, 3>{0.5, 0.5, 2}));
        EXPECT_EQ(s->orientation().axes, (std::array<double, 9>{-1, 0, 0, 0, -1, 0, 0, 0, 1}));
    }
    // Split over detached files of a slice each, raw and gzip: a volume's are read in turn, and
    // the files of the time points before it are not needed.
    for (const char* enc : {"raw", "gzip"}) {
        SCOPED_TRACE(enc);
        const std::string f = path(std::string("parts_") + enc + ".nhdr");
        writeNrrdAxes(f, {{'c', 2}, {'x', 7}, {'y', 6}, {'z', 5}, {'t', 3}},
                      "space: right-anterior-superior\nspace directions: none (0.5,0,0) "
                      "(0,0.5,0) (0,0,2) none\nkinds: 2-vector space space space time\n",
                      enc, 15, 3);
        for (std::size_t t = 0; t < 3; ++t)
            expectVolume(*openNrrdSource(f, VolumeChoice{{}, 1, t}), d, 1, t);
        for (int i = 0; i < 10; ++i)
            fs::resize_file(path(std::string("parts_") + enc + "." + std::to_string(i) + ".raw"),
                            0);
        expectVolume(*openNrrdSource(f, VolumeChoice{{}, 0, 2}), d, 0, 2);
    }
}

TEST_F(NrrdSource, GathersComponentsWhereverTheirAxisLies)
{
    const Dims d{7, 6, 5};
    // A list axis between y and z: each slice's rows where they lie, the other components'
    // slices passed over (sought past in a raw file, decompressed in gzip).
    for (const char* enc : {"raw", "gzip"}) {
        const std::string f = path(std::string("mid_") + enc + ".nrrd");
        writeNrrdAxes(f, {{'x', 7}, {'y', 6}, {'c', 4}, {'z', 5}},
                      "kinds: domain domain list domain\n", enc);
        for (std::size_t c : {0u, 3u})
            expectVolume(*openNrrdSource(f, VolumeChoice{{}, c, {}}), d, c, 0);
    }
    // Axes of one sample are no choice: a 4D file of size 1 in its fourth, without kinds, is
    // its volume.
    writeNrrdAxes(path("one.nrrd"), {{'x', 7}, {'y', 6}, {'z', 5}, {'n', 1}}, "", "raw");
    auto one = openNrrdSource(path("one.nrrd"));
    expectVolume(*one, d, 0, 0);
    EXPECT_EQ(one->description(), "nrrd " + path("one.nrrd"));
    // So many components that a row is gathered in several spans of a MiB.
    writeNrrdAxes(path("wide.nrrd"), {{'c', 100000}, {'x', 7}, {'y', 2}, {'z', 2}},
                  "kinds: list domain domain domain\n", "raw");
    expectVolume(*openNrrdSource(path("wide.nrrd"), VolumeChoice{{}, 99999, {}}), Dims{7, 2, 2},
                 99999, 0);
}

TEST_F(NrrdSource, NamesTheVolumeAndSliceWhereTheDataEnd)
{
    writeNrrdAxes(path("ct.nrrd"), {{'c', 3}, {'x', 7}, {'y', 6}, {'z', 5}, {'t', 2}},
                  "kinds: vector domain domain domain time\n", "raw");
    // Where the data end, the volume and its slice are named.
    fs::resize_file(path("ct.nrrd"), fs::file_size(path("ct.nrrd")) - (1260 - 3 * 252 - 10));
    expectError(
        [&] {
            readWholeSource(*openNrrdSource(path("ct.nrrd"), VolumeChoice{{}, 0, 1}));
        },
        "ct.nrrd (component 0 of 3, time point 1 of 2): the data end in slice 3");
}

TEST_F(NrrdSource, RefusesAxesThatAreNotOneVolume)
{
    // Refused: axes that cannot be told apart, two axes of components, too few of space, and a
    // NRRD of fewer than three axes.
    writeNrrdAxes(path("amb.nrrd"), {{'x', 7}, {'y', 6}, {'c', 3}, {'z', 5}}, "", "raw");
    expectError(
        [&] {
            openNrrdSource(path("amb.nrrd"), VolumeChoice{{}, 0, {}});
        },
        "amb.nrrd: axis 0 (size 7, no kind), axis 1 (size 6, no kind), axis 2 (size 3, "
        "no kind) and axis 3 (size 5, no kind) of its 4 axes are of kind domain or space, "
        "or of no kind; a volume has three axes of space (give each axis its kind, e.g. "
        "kinds: vector domain domain domain)");
    writeNrrdAxes(path("two.nrrd"), {{'c', 2}, {'x', 7}, {'y', 6}, {'z', 5}, {'n', 3}},
                  "kinds: vector domain domain domain list\n", "raw");
    expectError(
        [&] {
            openNrrdSource(path("two.nrrd"), VolumeChoice{{}, 0, {}});
        },
        "two.nrrd: axis 0 (size 2, kind vector) and axis 4 (size 3, kind list) each hold "
        "components (--channel); a NRRD is read with at most one of each");
    writeNrrdAxes(path("flat.nrrd"), {{'x', 7}, {'y', 6}, {'c', 3}, {'z', 5}},
                  "space: right-anterior-superior\nspace directions: (1,0,0) (0,1,0) none none\n",
                  "raw");
    expectError(
        [&] {
            openNrrdSource(path("flat.nrrd"), VolumeChoice{{}, 0, 0});
        },
        "flat.nrrd: axis 0 (size 7, no kind) and axis 1 (size 6, no kind) of its 4 axes "
        "have a space direction; a volume has three axes of space (give the others the "
        "space direction none)");
    writeNrrdAxes(path("image.nrrd"), {{'x', 7}, {'y', 6}}, "", "raw");
    expectError([&] { openNrrdSource(path("image.nrrd")); },
                "image.nrrd: expected a volume (3 axes of space, and perhaps vector or time "
                "axes), got dimension 2");
}

TEST_F(NrrdSource, AxesOfTimeSpacesAndDamagedFiles)
{
    // A space with time (LPS and time): the first three components of the directions place the
    // volume, an axis whose direction is in time alone is its time axis; and a space dimension
    // of 4 with axes of kind domain, as ITK writes 4D images.
    for (const char* space : {"space: left-posterior-superior-time\n", "space dimension: 4\n"}) {
        SCOPED_TRACE(space);
        writeNrrdAxes(path("lpst.nrrd"), {{'x', 7}, {'y', 6}, {'z', 5}, {'t', 3}},
                      std::string(space) +
                          "space directions: (2,0,0,0) (0,3,0,0) (0,0,4,0) (0,0,0,1)\nkinds: "
                          "domain domain domain domain\n",
                      "raw");
        auto s = openNrrdSource(path("lpst.nrrd"), VolumeChoice{{}, {}, 1});
        EXPECT_EQ(s->spacing(), (std::array<double, 3>{2, 3, 4}));
        const double flip = space[7] == 'l' ? -1 : 1;  // LPS: x and y turned into RAS
        EXPECT_EQ(s->orientation().axes, (std::array<double, 9>{flip, 0, 0, 0, flip, 0, 0, 0, 1}));
        const Volume v = readWholeSource(*s);
        EXPECT_EQ(v.value(6, 5, 4), nrrdValue(6, 5, 4, 0, 1));
    }
    // A header that contradicts itself: a vector axis with a direction in space.
    writeNrrdAxes(path("odd.nrrd"), {{'c', 3}, {'x', 7}, {'y', 6}, {'z', 5}},
                  "space: right-anterior-superior\nspace directions: (2,0,0) (0,3,0) (0,0,4) "
                  "none\nkinds: vector domain domain domain\n",
                  "raw");
    expectError(
        [&] {
            openNrrdSource(path("odd.nrrd"), VolumeChoice{{}, 0, 0});
        },
        "odd.nrrd: axis 0 (size 3, kind vector) has a space direction in space, yet its "
        "kind says it holds components (the header contradicts itself)");

    // Where the data end, the slice of the voxel wanted next is named, with the bytes found.
    // @p keep bytes of the data of a raw file along @p axes are left, and @p choice read.
    auto expectCut = [&](const std::string& f, const std::vector<NrrdAxis>& axes,
                         const std::string& kinds, std::uint64_t keep, VolumeChoice choice,
                         const std::string& text) {
        writeNrrdAxes(path(f), axes, kinds, "raw");
        std::uint64_t data = 2;  // bytes a sample
        for (const NrrdAxis& a : axes) data *= a.size;
        fs::resize_file(path(f), fs::file_size(path(f)) - data + keep);
        expectError([&] { readWholeSource(*openNrrdSource(path(f), choice)); }, text);
        // Band reads (of one plain file, all of them here) name the same slice.
        expectError(
            [&] {
                auto s = openNrrdSource(path(f), choice);
                ASSERT_TRUE(s->readsRows());
                const Dims d = s->dims();
                std::vector<float> all(d.x * d.y * d.z);
                s->readRows(0, d.z, 0, d.y, all.data());
            },
            text.substr(0, text.find(" (", text.find("slice"))));
    };
    // Within a gap read through (a list axis between y and z: component 0 of slice 0 is whole,
    // the other components of slice 0 are cut), ...
    expectCut("mid.nrrd", {{'x', 7}, {'y', 6}, {'c', 4}, {'z', 5}},
              "kinds: domain domain list domain\n", 100, VolumeChoice{{}, 0, {}},
              "mid.nrrd (component 0 of 4): the data end in slice 1 (100 of the 1428 bytes of "
              "voxels expected found)");
    // ... within a gap sought past (a component axis of 100000 before x: the data end 1000 bytes
    // after the first span of slice 1's first row, 200000 bytes short of the next), ...
    expectCut("wide.nrrd", {{'c', 100000}, {'x', 7}, {'y', 2}, {'z', 2}},
              "kinds: list domain domain domain\n", 3801000, VolumeChoice{{}, 99999, {}},
              "wide.nrrd (component 99999 of 100000): the data end in slice 1 (3601002 of the "
              "5400002 bytes of voxels expected found)");
    // ... before the volume chosen (in words as gzip data give them), at open, ...
    expectCut("cut_raw.nrrd", {{'x', 7}, {'y', 6}, {'z', 5}, {'t', 3}},
              "kinds: domain domain domain time\n", 500, VolumeChoice{{}, {}, 2},
              "cut_raw.nrrd (time point 2 of 3): the data end within the 840 bytes to skip "
              "before the voxels (500 found)");
    // ... and in a detached file, named with the volume.
    writeNrrdAxes(path("parts.nhdr"), {{'x', 7}, {'y', 6}, {'z', 5}, {'t', 3}},
                  "kinds: domain domain domain time\n", "raw", 15, 2);
    fs::resize_file(path("parts.12.raw"), 10);
    expectError(
        [&] {
            readWholeSource(*openNrrdSource(path("parts.nhdr"), VolumeChoice{{}, {}, 2}));
        },
        "parts.12.raw (data file 13 of 15 of " + path("parts.nhdr") +
            ", time point 2 of 3): the data end in slice 2");

    // A gap of a TiB in data that cannot be sought (a character device) is read through, and an
    // interrupt stops it.
    std::ofstream(path("zero.nhdr"))
        << "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 1 1 1099511627776 2\nkinds: domain "
           "domain list domain\nencoding: raw\ndata file: /dev/zero\n";
    auto zero = openNrrdSource(path("zero.nhdr"), VolumeChoice{{}, 0, {}});
    interruptRequested().store(true);
    std::vector<float> slab(2);
    EXPECT_THROW(zero->readSlab(0, 2, slab.data()), Interrupted);
    clearInterrupt();
}

TEST_F(NrrdSource, DataSplitOverDetachedFiles)
{
    const Dims d{6, 5, 4};
    const std::size_t slice = d.x * d.y;
    // One slice a file, named by a format (numbers 1, 3, 5, 7), each behind a line of text and
    // one byte: the header's line and byte skips apply to every file.
    std::ofstream(path("fmt.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                       "encoding: raw\nline skip: 1\nbyte skip: 1\n"
                                       "data file: part%02d.raw 1 7 2 2\n";
    for (std::size_t z = 0; z < d.z; ++z)
        std::ofstream(path("part0" + std::to_string(2 * z + 1) + ".raw"), std::ios::binary)
            << "a header line\n#" << patternSlices(d, z, z + 1);
    {
        SCOPED_TRACE("fmt.nhdr");
        auto s = openNrrdSource(path("fmt.nhdr"));
        EXPECT_EQ(s->type(), ValueType::U8);
        expectPattern(*s, d);
    }
    // A LIST of two files of two slices each (3-D pieces), one relative to the header's folder
    // and one absolute, with data at the end of each file (byte skip -1).
    fs::create_directories(path("data"));
    std::ofstream(path("data/first.raw"), std::ios::binary) << "junk" << patternSlices(d, 0, 2);
    std::ofstream(path("second.raw"), std::ios::binary) << "more junk" << patternSlices(d, 2, 4);
    std::ofstream(path("list.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                        "encoding: raw\nbyte skip: -1\ndata file: LIST 3\n"
                                        "data/first.raw\n"
                                     << path("second.raw") << "\n";
    {
        SCOPED_TRACE("list.nhdr");
        expectPattern(*openNrrdSource(path("list.nhdr")), d);
    }
    // A byte skip of -1-N puts the data N bytes before each file's end (Teem's rule); a line
    // skip counts lines ended by a lone CR too.
    for (std::size_t z = 0; z < d.z; ++z)
        std::ofstream(path("t" + std::to_string(z) + ".raw"), std::ios::binary)
            << "HEAD" << patternSlices(d, z, z + 1) << "TT";
    std::ofstream(path("trail.nhdr"))
        << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
           "encoding: raw\nbyte skip: -3\ndata file: t%d.raw 0 3 1 2\n";
    {
        SCOPED_TRACE("trail.nhdr");
        expectPattern(*openNrrdSource(path("trail.nhdr")), d);
    }
    for (std::size_t z = 0; z < d.z; ++z)
        std::ofstream(path("c" + std::to_string(z) + ".raw"), std::ios::binary)
            << "old mac\r" << patternSlices(d, z, z + 1);
    std::ofstream(path("cr.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                      "encoding: raw\nline skip: 1\ndata file: c%d.raw 0 3 1 2\n";
    {
        SCOPED_TRACE("cr.nhdr");
        expectPattern(*openNrrdSource(path("cr.nhdr")), d);
    }
    // A literal percent sign is written %% in a format; the field name may be in capitals and
    // tabs may separate the words.
    for (std::size_t z = 0; z < d.z; ++z)
        std::ofstream(path("p%_" + std::to_string(z) + ".raw"), std::ios::binary)
            << patternSlices(d, z, z + 1);
    std::ofstream(path("pct_ok.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                          "encoding: raw\nDATA FILE: p%%_%d.raw\t0 3 1 2\n";
    {
        SCOPED_TRACE("pct_ok.nhdr");
        expectPattern(*openNrrdSource(path("pct_ok.nhdr")), d);
    }
    // Gzip parts, each its own stream, skipping 2 bytes of the decompressed data.
    for (std::size_t z = 0; z < d.z; ++z)
        writeGzip(path("z" + std::to_string(z) + ".gz"), "##" + patternSlices(d, z, z + 1));
    std::ofstream(path("gz.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                      "encoding: gzip\nbyte skip: 2\ndata file: z%d.gz 0 3 1 2\n";
    {
        SCOPED_TRACE("gz.nhdr");
        expectPattern(*openNrrdSource(path("gz.nhdr")), d);
    }
    // A short part names itself, its place in the list, the header and the slice where the data
    // end: the last part holds 10 of its 30 bytes, so slice 3 of the volume ends early.
    writeGzip(path("z3.gz"), "##" + patternSlices(d, 3, 4).substr(0, 10));
    auto shortPart = openNrrdSource(path("gz.nhdr"));
    std::vector<float> slab(slice * d.z);
    std::string e = errorOf([&] { shortPart->readSlab(0, d.z, slab.data()); });
    EXPECT_NE(e.find("z3.gz (data file 4 of 4 of " + path("gz.nhdr") +
                     "): the data end in slice 3 (10 of the 30 bytes"),
              std::string::npos)
        << e;
    // A missing part is named (Teem opens every part as it reads the header).
    fs::remove(path("part05.raw"));
    expectError([&] { openNrrdSource(path("fmt.nhdr")); }, "part05.raw");
}

TEST_F(NrrdSource, RefusesDataFileNamesTeemWouldMisread)
{
    Dims d{6, 5, 4};
    // t0.raw, the first file of the lists below.
    std::ofstream(path("t0.raw"), std::ios::binary) << "HEAD" << patternSlices(d, 0, 1) << "TT";
    // A file-name format with anything but one %d of width at most 9 is refused before Teem
    // hands it to sprintf (which would read a string from wherever the missing argument lies, or
    // write a 63-character number into a buffer 10 bytes longer than the format).
    // However the line is written: field name in capitals, tabs between the words, CR LF or CR
    // line ends, and the numbers as sscanf also reads them ("1+4+1"). A % without a d (p%s.raw)
    // is no format to Teem, only a file name, and is left to it.
    const char* lines[] = {"data file: %s 1 4 1 2\n",     "DATA FILE: %s 1 4 1 2\n",
                           "data file: %s\t1\t4\t1\t2\n", "data file: %s 1 4 1 2\r\n",
                           "data file: %s 1 4 1 2\r",     "data file: %s 1+4+1\n"};
    int variant = 0;
    for (const char* format :
         {"p%d%s.raw", "p%d%d.raw", "p%d%n.raw", "p%63d.raw", "p%010d.raw", "p%n%d.raw"}) {
        char line[64];
        std::snprintf(line, sizeof line, lines[variant++ % 6], format);
        std::ofstream(path("pct.nhdr"), std::ios::binary)
            << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\nencoding: raw\n"
            << line;
        expectError([&] { openNrrdSource(path("pct.nhdr")); },
                    "pct.nhdr: data file format '" + std::string(format) +
                        "' must hold exactly one %d conversion, of width at most 9");
    }
    // Teem ends a format at a space or tab only: a \v keeps what follows in the format.
    std::ofstream(path("vt.nhdr"), std::ios::binary)
        << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\nencoding: raw\n"
           "data file: s%d\v%s%s 1 4 1 2\n";
    expectError([&] { openNrrdSource(path("vt.nhdr")); },
                "vt.nhdr: data file format 's%d\v%s%s' must hold");
    std::ofstream(path("pcts.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                        "encoding: raw\ndata file: p%s.raw\n";
    expectError([&] { openNrrdSource(path("pcts.nhdr")); }, "couldn't open");
    // After "data file: LIST" every line to the end names a file: an empty one is refused (Teem
    // reads past it), and so is a long one after it (Teem's message would overflow).
    std::ofstream(path("gap.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                       "encoding: raw\ndata file: LIST 3\nt0.raw\n\n"
                                    << std::string(3000, 'n') << "\n";
    expectError([&] { openNrrdSource(path("gap.nhdr")); },
                "gap.nhdr: not a readable NRRD (header line 8 is empty, in the list of data "
                "files");
    // Teem counts a format's numbers in an int: up to 2^31 - 1 it never ends (and a zero step
    // never moves); the numbers must name at most as many files as a list may.
    for (const char* range : {"0 2147483647 1", "1 7 0", "7 1 2", "0 4294967296 1"}) {
        SCOPED_TRACE(range);
        std::ofstream(path("range.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                             "encoding: raw\ndata file: sl%03d.raw "
                                          << range << " 2\n";
        expectError([&] { openNrrdSource(path("range.nhdr")); },
                    "range.nhdr: data file format 'sl%03d.raw");
    }
    // A header that cannot be read twice (this screen, then Teem): a FIFO would block Teem.
    ASSERT_EQ(::mkfifo(path("fifo.nrrd").c_str(), 0600), 0);
    expectError([&] { openNrrdSource(path("fifo.nrrd")); },
                "fifo.nrrd: a NRRD header must be a regular file");
    // "LIST3" is a list too (Teem reads the sub-dimension from right after "LIST").
    std::ofstream(path("list3.nhdr")) << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 6 5 4\n"
                                         "encoding: raw\ndata file: LIST3\nt0.raw\n#"
                                      << std::string(1100, 'n') << "\n";
    expectError([&] { openNrrdSource(path("list3.nhdr")); },
                "list3.nhdr: not a readable NRRD (header line 8 names a data file of");
}

}  // namespace
}  // namespace brickcast
