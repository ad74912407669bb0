// SPDX-License-Identifier: MIT
// Each source reader on small files of its format written here, plus their bad inputs.
#include "sources/slice_source.h"

#include "store/brick_store.h"

#include "core/error.h"
#include "core/interrupt.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"

#include <nifti2_io.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <tiffio.h>
#include <zlib.h>

#include <sys/resource.h>
#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

class SourceTest : public testing::ScratchDirTest {};

/// A known 3D pattern: value of voxel (i, j, k).
float pattern(std::size_t i, std::size_t j, std::size_t k)
{
    return float((i * 3 + j * 5 + k * 7) % 200);
}

void expectPattern(SliceSource& s, Dims d)
{
    ASSERT_EQ(s.dims(), d);
    Volume v = readWholeSource(s);
    for (std::size_t k = 0; k < d.z; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i) ASSERT_EQ(v.value(i, j, k), pattern(i, j, k)) << i << "," << j << "," << k;
}

std::string errorOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

/// @p f throws an Error, in words holding @p text.
void expectError(const std::function<void()>& f, const std::string& text)
{
    const std::string e = errorOf(f);
    EXPECT_NE(e.find(text), std::string::npos) << e;
}

/// @p source warns once, in words holding @p text.
void expectOneWarning(const SliceSource& source, const std::string& text)
{
    const std::vector<SourceWarning> w = source.warnings();
    ASSERT_EQ(w.size(), 1u) << source.description();
    EXPECT_NE(w[0].text.find(text), std::string::npos) << w[0].text;
}

TEST_F(SourceTest, GeneratorSpecs)
{
    auto g = openGeneratorSource("ramp:8x4x2:u8");
    EXPECT_EQ(g->dims(), (Dims{8, 4, 2}));
    EXPECT_EQ(g->type(), ValueType::U8);
    EXPECT_EQ(openGeneratorSource("marschner-lobb:16")->dims(), (Dims{16, 16, 16}));
    EXPECT_EQ(openGeneratorSource("mixing-layer")->dims(), (Dims{682, 61, 132}));
    EXPECT_NE(errorOf([] { openGeneratorSource("ramp:12q"); }).find("expected NAME[:N or :NxMxK]"), std::string::npos);
    EXPECT_NE(errorOf([] { openGeneratorSource("dragon:8"); }).find("unknown generator 'dragon'"), std::string::npos);
    EXPECT_NE(errorOf([] { openGeneratorSource("ramp:4294967296x4294967296x8"); }).find("overflow"), std::string::npos);
}

TEST_F(SourceTest, RawStreamsWithOffsetAndEndianness)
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
    std::string e = errorOf([&] { openRawSource({path("v.raw"), {5, 4, 4}, RawType::U16, Endian::Big, 4, {1, 1, 1}}); });
    EXPECT_NE(e.find("expected 164 bytes"), std::string::npos) << e;
    EXPECT_NE(e.find("file has 124"), std::string::npos) << e;
}

/// The bytes of slices [z0, z1) of the test pattern, as uint8.
std::string patternSlices(Dims d, std::size_t z0, std::size_t z1)
{
    std::string bytes;
    for (std::size_t k = z0; k < z1; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i) bytes.push_back(char(pattern(i, j, k)));
    return bytes;
}

std::string fileBytes(const std::string& file)
{
    std::ifstream in(file, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void writeGzip(const std::string& file, const std::string& bytes)
{
    gzFile gz = gzopen(file.c_str(), "wb");
    gzwrite(gz, bytes.data(), unsigned(bytes.size()));
    gzclose(gz);
}

void writeNrrd(const std::string& file, Dims d, const std::string& encoding, bool detached,
               const std::string& space = "right-anterior-superior",
               const std::string& directions = "(0.5,0,0) (0,0.5,0) (0,0,2)")
{
    std::vector<std::uint8_t> data;
    for (std::size_t k = 0; k < d.z; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i) data.push_back(std::uint8_t(pattern(i, j, k)));
    std::ofstream h(file, std::ios::binary);
    h << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: " << d.x << " " << d.y << " " << d.z << "\n"
      << "space: " << space << "\nspace directions: " << directions
      << "\nspace origin: (10,20,30)\n"
      << "encoding: " << encoding << "\n";
    if (detached) h << "data file: " << fs::path(file).stem().string() << ".raw\n";
    h << "\n";
    std::string dataFile = detached ? (fs::path(file).parent_path() / (fs::path(file).stem().string() + ".raw")).string() : "";
    if (encoding == "raw") {
        if (detached) std::ofstream(dataFile, std::ios::binary).write(reinterpret_cast<char*>(data.data()), std::streamsize(data.size()));
        else h.write(reinterpret_cast<char*>(data.data()), std::streamsize(data.size()));
    } else if (encoding == "gzip") {
        h.close();
        gzFile gz = gzopen(file.c_str(), "ab");
        gzwrite(gz, data.data(), unsigned(data.size()));
        gzclose(gz);
    } else {
        for (auto v : data) h << int(v) << "\n";
    }
}

TEST_F(SourceTest, NrrdRawGzipAndDetachedHeaders)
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
    // Orientation in the store's RAS frame: an LPS header's world x and y flip; a rotated one
    // keeps its directions, and each axis's length is its spacing.
    writeNrrd(path("lps.nrrd"), d, "raw", false, "left-posterior-superior",
              "(0,0.5,0) (-0.5,0,0) (0,0,2)");
    auto lps = openNrrdSource(path("lps.nrrd"));
    EXPECT_EQ(lps->spacing(), (std::array<double, 3>{0.5, 0.5, 2}));
    // Columns: index x goes to LPS +y, i.e. RAS -y; index y to LPS -x, i.e. RAS +x.
    EXPECT_EQ(lps->orientation().axes, (std::array<double, 9>{0, 1, 0, -1, 0, 0, 0, 0, 1}));
    EXPECT_EQ(lps->orientation().origin, (std::array<double, 3>{-10, -20, 30}));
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
    writeNrrd(path("t.nrrd"), d, "ascii", false);
    std::string e = errorOf([&] { openNrrdSource(path("t.nrrd")); });
    EXPECT_NE(e.find("unsupported NRRD encoding 'ASCII' (expected raw or gzip)"), std::string::npos) << e;
    std::ofstream(path("bad.nrrd")) << "not a nrrd\n";
    EXPECT_NE(errorOf([&] { openNrrdSource(path("bad.nrrd")); }).find("bad.nrrd: not a readable NRRD"), std::string::npos);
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

/// An axis of the NRRDs writeNrrdAxes writes: x, y or z (the volume's), c (components), t (time)
/// or n (no meaning: its index does not change the values).
struct NrrdAxis {
    char name;
    std::size_t size;
};

/// Voxel (i, j, k) of component c at time point t in writeNrrdAxes's files (exact in u16).
float nrrdValue(std::size_t i, std::size_t j, std::size_t k, std::size_t c, std::size_t t)
{
    return pattern(i, j, k) + float(200 * (c % 16) + 4000 * t);
}

/// A NRRD of u16 samples along @p axes (the first fastest), with @p fields (kinds, space, ...) in
/// its header, raw or gzip, its data attached or split over @p parts detached files (a LIST of
/// pieces of @p subdim axes, when given).
void writeNrrdAxes(const std::string& file, const std::vector<NrrdAxis>& axes,
                   const std::string& fields, const std::string& encoding, std::size_t parts = 0,
                   int subdim = 0)
{
    std::vector<std::uint16_t> data;
    std::vector<std::size_t> at(axes.size(), 0);
    for (bool more = true; more;) {
        std::size_t v[5] = {};  // x, y, z, c, t
        for (std::size_t a = 0; a < axes.size(); ++a)
            if (const char* p = std::strchr("xyzct", axes[a].name)) v[p - "xyzct"] = at[a];
        data.push_back(std::uint16_t(nrrdValue(v[0], v[1], v[2], v[3], v[4])));
        more = false;
        for (std::size_t a = 0; a < axes.size() && !more; ++a) {
            more = ++at[a] < axes[a].size;
            if (!more) at[a] = 0;
        }
    }
    std::string bytes(reinterpret_cast<const char*>(data.data()), data.size() * 2);
    auto encoded = [&](const std::string& raw) {
        if (encoding == "raw") return raw;
        std::vector<char> out(compressBound(uLong(raw.size())) + 64);
        z_stream z{};
        deflateInit2(&z, 6, Z_DEFLATED, 16 + 15, 8, Z_DEFAULT_STRATEGY);  // a gzip stream
        z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data()));
        z.avail_in = uInt(raw.size());
        z.next_out = reinterpret_cast<Bytef*>(out.data());
        z.avail_out = uInt(out.size());
        deflate(&z, Z_FINISH);
        deflateEnd(&z);
        return std::string(out.data(), z.total_out);
    };
    std::ofstream h(file, std::ios::binary);
    h << "NRRD0004\ntype: ushort\ndimension: " << axes.size() << "\nsizes:";
    for (const NrrdAxis& a : axes) h << " " << a.size;
    h << "\n" << fields << "endian: little\nencoding: " << encoding << "\n";
    if (parts == 0) {
        h << "\n" << encoded(bytes);
        return;
    }
    h << "data file: LIST" << (subdim ? " " + std::to_string(subdim) : "") << "\n";
    const std::string stem = fs::path(file).stem().string();
    for (std::size_t i = 0; i < parts; ++i) {
        const std::string name = stem + "." + std::to_string(i) + ".raw";
        h << name << "\n";
        const std::size_t n = bytes.size() / parts;
        std::ofstream(fs::path(file).parent_path() / name, std::ios::binary)
            << encoded(bytes.substr(i * n, n));
    }
}

TEST_F(SourceTest, NrrdVectorAndTimeAxesAreChosen)
{
    const Dims d{7, 6, 5};
    // Component c at time point t of @p s, read slice by slice and, where it reads rows, in a
    // band.
    auto expectVolume = [&](SliceSource& s, Dims dims, std::size_t c, std::size_t t) {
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
    };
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

    // Where the data end, the volume and its slice are named.
    fs::resize_file(path("ct.nrrd"), fs::file_size(path("ct.nrrd")) - (1260 - 3 * 252 - 10));
    expectError(
        [&] {
            readWholeSource(*openNrrdSource(path("ct.nrrd"), VolumeChoice{{}, 0, 1}));
        },
        "ct.nrrd (component 0 of 3, time point 1 of 2): the data end in slice 3");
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

TEST_F(SourceTest, NrrdAxesOfTimeSpacesAndDamagedFiles)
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

TEST_F(SourceTest, NrrdDataSplitOverDetachedFiles)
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

/// A NIfTI file of @p d voxels; of @p frames time points (dim[4]) and @p components vector
/// components (dim[5]) where above 1, volume v = component * frames + frame holding the pattern
/// from slice 10 v on (int16 data).
void writeNifti(const std::string& file, Dims d, int datatype, int frames = 1, int components = 1,
                int type = NIFTI_FTYPE_NIFTI1_1)
{
    int64_t dims[8] = {components > 1 ? 5
                       : frames > 1   ? 4
                                      : 3,
                       int64_t(d.x),
                       int64_t(d.y),
                       int64_t(d.z),
                       frames,
                       components,
                       1,
                       1};
    nifti_image* nim = nifti_make_new_nim(dims, datatype, 1);
    ASSERT_NE(nim, nullptr);
    nim->dx = nim->pixdim[1] = 0.8;
    nim->dy = nim->pixdim[2] = 0.9;
    nim->dz = nim->pixdim[3] = 1.5;
    if (datatype == DT_INT16) {
        auto* p = static_cast<std::int16_t*>(nim->data);
        for (std::size_t v = 0; v < std::size_t(frames * components); ++v)
            for (std::size_t k = 0; k < d.z; ++k)
                for (std::size_t j = 0; j < d.y; ++j)
                    for (std::size_t i = 0; i < d.x; ++i)
                        *p++ = std::int16_t(pattern(i, j, k + 10 * v));
    }
    nim->nifti_type = type;
    ASSERT_EQ(nifti_set_filenames(nim, file.c_str(), 0, 1), 0);
    nifti_image_write(nim);
    nifti_image_free(nim);
}

TEST_F(SourceTest, NiftiVoxOffsetInsideTheHeaderIsRefused)
{
    // vox_offset 0 in a .nii would read the header's end and its extension flag as voxels.
    nifti_set_debug_level(0);
    writeNifti(path("off.nii"), {7, 6, 5}, DT_INT16);
    {
        std::fstream f(path("off.nii"), std::ios::in | std::ios::out | std::ios::binary);
        const float zero = 0;
        f.seekp(108);  // vox_offset, a float in NIfTI-1
        f.write(reinterpret_cast<const char*>(&zero), sizeof zero);
    }
    expectError([&] { openNiftiSource(path("off.nii")); },
                "off.nii: vox_offset 0 lies inside the header");
}

TEST_F(SourceTest, NiftiTimePointsAndVectorComponentsAreChosen)
{
    const Dims d{7, 6, 5};
    nifti_set_debug_level(0);
    // The volume (k + 10 v: volume v of writeNifti) of @p s, read whole and, where it reads rows,
    // in a band.
    auto expectVolume = [&](SliceSource& s, std::size_t v) {
        ASSERT_EQ(s.dims(), d);
        const Volume whole = readWholeSource(s);
        for (std::size_t k = 0; k < d.z; ++k)
            for (std::size_t j = 0; j < d.y; ++j)
                for (std::size_t i = 0; i < d.x; ++i)
                    ASSERT_EQ(whole.value(i, j, k), pattern(i, j, k + 10 * v))
                        << s.description() << " " << i << "," << j << "," << k;
        if (!s.readsRows()) return;
        std::vector<float> rows(d.x * 2 * 2);
        s.readRows(3, 2, 2, 4, rows.data());
        for (std::size_t k = 0; k < 2; ++k)
            for (std::size_t j = 0; j < 2; ++j)
                for (std::size_t i = 0; i < d.x; ++i)
                    ASSERT_EQ(rows[(k * 2 + j) * d.x + i], pattern(i, j + 2, k + 3 + 10 * v))
                        << s.description() << " rows";
    };
    // 4D: time points, plain and gzipped (where the volumes before are decompressed and passed
    // over).
    for (const char* f : {"t.nii", "t.nii.gz"}) {
        SCOPED_TRACE(f);
        writeNifti(path(f), d, DT_INT16, 3);
        for (std::size_t t = 0; t < 3; ++t) {
            auto s = openNiftiSource(path(f), VolumeChoice{{}, {}, t});
            expectVolume(*s, t);
            EXPECT_EQ(s->description(),
                      "nifti " + path(f) + " (time point " + std::to_string(t) + " of 3)");
        }
        expectError(
            [&] { openNiftiSource(path(f)); },
            std::string(f) + ": the file holds 3 time points; choose one with --frame (0 to 2)");
        expectError(
            [&] {
                openNiftiSource(path(f), VolumeChoice{{}, {}, 3});
            },
            "holds 3 time points, so no time point 3 (--frame counts from 0)");
        expectError(
            [&] {
                openNiftiSource(path(f), VolumeChoice{1, {}, 0});
            },
            "holds 1 series, so no series 1");
    }
    // A .hdr/.img pair, and NIfTI-2: the same volumes.
    writeNifti(path("tp.hdr"), d, DT_INT16, 3, 1, NIFTI_FTYPE_NIFTI1_2);
    expectVolume(*openNiftiSource(path("tp.hdr"), VolumeChoice{{}, {}, 2}), 2);
    writeNifti(path("t2.nii"), d, DT_INT16, 3, 1, NIFTI_FTYPE_NIFTI2_1);
    expectVolume(*openNiftiSource(path("t2.nii"), VolumeChoice{{}, {}, 1}), 1);
    // An image file short of its volumes is refused at open; a gzipped one names the volume
    // chosen where its data end.
    fs::resize_file(path("tp.img"), fs::file_size(path("tp.img")) - 2 * 7 * 6 * 5);
    expectError(
        [&] {
            openNiftiSource(path("tp.hdr"), VolumeChoice{{}, {}, 0});
        },
        "tp.img: expected 1260 bytes (vox_offset 0 + 3 volumes of 7x6x5 voxels of 2 "
        "bytes), file has 840");
    {
        std::string bytes = fileBytes(path("t.nii.gz"));
        bytes.resize(bytes.size() / 2);
        std::ofstream(path("cut.nii.gz"), std::ios::binary) << bytes;
    }
    expectError(
        [&] {
            auto cut = openNiftiSource(path("cut.nii.gz"), VolumeChoice{{}, {}, 2});
            readWholeSource(*cut);
        },
        "cut.nii.gz (time point 2 of 3): the data end");
    // 5D: vector components (dim[5]) of each time point.
    writeNifti(path("v.nii"), d, DT_INT16, 2, 3);
    expectVolume(*openNiftiSource(path("v.nii"), VolumeChoice{{}, 1, 1}), 3);
    expectVolume(*openNiftiSource(path("v.nii"), VolumeChoice{{}, 2, 0}), 4);
    expectError([&] { openNiftiSource(path("v.nii")); },
                "v.nii: the file holds 3 vector components and 2 time points; choose one of each "
                "with --channel (0 to 2) and --frame (0 to 1)");
    // A 3D file holds one of each: 0 may be named.
    writeNifti(path("3d.nii"), d, DT_INT16);
    expectVolume(*openNiftiSource(path("3d.nii"), VolumeChoice{0, 0, 0}), 0);
    // A single file too short for all its volumes is refused when it is opened.
    fs::resize_file(path("t.nii"), fs::file_size(path("t.nii")) - 1);
    expectError(
        [&] {
            openNiftiSource(path("t.nii"), VolumeChoice{{}, {}, 0});
        },
        "t.nii: expected 1612 bytes (vox_offset 352 + 3 volumes of 7x6x5 voxels of 2 "
        "bytes), file has 1611");
    // A size beyond dim[0] is not read (the library takes it as 1), and said.
    writeNifti(path("extra.nii"), d, DT_INT16);
    {
        std::fstream f(path("extra.nii"), std::ios::in | std::ios::out | std::ios::binary);
        const std::int16_t five = 5;
        f.seekp(40 + 2 * 4);  // dim[4] of a NIfTI-1 header
        f.write(reinterpret_cast<const char*>(&five), sizeof five);
    }
    auto extra = openNiftiSource(path("extra.nii"));
    expectVolume(*extra, 0);
    expectOneWarning(*extra, "extra.nii: dim[4] is 5, beyond dim[0] 3; not read");
    // Sizes beyond the fifth dimension are refused.
    {
        int64_t dims[8] = {6, 2, 2, 2, 1, 1, 2, 1};
        nifti_image* nim = nifti_make_new_nim(dims, DT_INT16, 1);
        ASSERT_NE(nim, nullptr);
        ASSERT_EQ(nifti_set_filenames(nim, path("6d.nii").c_str(), 0, 1), 0);
        nifti_image_write(nim);
        nifti_image_free(nim);
    }
    expectError([&] { openNiftiSource(path("6d.nii")); },
                "6d.nii: has 6 dimensions, of sizes 2 and 1 beyond the fifth (expected a 3D "
                "volume, or time points (dim[4]) and vector components (dim[5]) of one)");
}

/// An sform of scanner coordinates: @p rows are srow_x, srow_y and srow_z.
void setSform(nifti_1_header& h, const float (&rows)[3][4])
{
    h.sform_code = NIFTI_XFORM_SCANNER_ANAT;
    std::memcpy(h.srow_x, rows[0], sizeof rows[0]);
    std::memcpy(h.srow_y, rows[1], sizeof rows[1]);
    std::memcpy(h.srow_z, rows[2], sizeof rows[2]);
}

TEST_F(SourceTest, NiftiPlainAndGzipped)
{
    Dims d{7, 6, 5};
    nifti_set_debug_level(0);
    for (const char* f : {"v.nii", "v2.nii.gz"}) {
        writeNifti(path(f), d, DT_INT16);
        auto s = openNiftiSource(path(f));
        EXPECT_EQ(s->type(), ValueType::F32) << "int16 is stored as f32";
        EXPECT_NEAR(s->spacing()[0], 0.8, 1e-6);
        EXPECT_NEAR(s->spacing()[2], 1.5, 1e-6);
        expectPattern(*s, d);
        EXPECT_TRUE(s->warnings().empty());
    }
    // A negative pixdim is still a spacing (its sign means nothing); an sform's columns give the
    // axes and their lengths the spacing.
    {
        int64_t dims[8] = {3, int64_t(d.x), int64_t(d.y), int64_t(d.z), 1, 1, 1, 1};
        nifti_image* nim = nifti_make_new_nim(dims, DT_UINT8, 1);
        ASSERT_NE(nim, nullptr);
        nim->dx = nim->pixdim[1] = -0.8;
        nim->dy = nim->pixdim[2] = 0.9;
        nim->dz = nim->pixdim[3] = 1.5;
        nim->qform_code = nim->sform_code = 0;
        ASSERT_EQ(nifti_set_filenames(nim, path("neg.nii").c_str(), 0, 1), 0);
        nifti_image_write(nim);
        // Index x along RAS +y at 2 mm, index y along RAS -x at 3 mm, z as is at 4 mm.
        const double m[3][4] = {{0, -3, 0, 5}, {2, 0, 0, 6}, {0, 0, 4, 7}};
        nim->sform_code = NIFTI_XFORM_SCANNER_ANAT;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) nim->sto_xyz.m[r][c] = m[r][c];
        ASSERT_EQ(nifti_set_filenames(nim, path("sform.nii").c_str(), 0, 1), 0);
        nifti_image_write(nim);
        nifti_image_free(nim);
    }
    auto neg = openNiftiSource(path("neg.nii"));
    EXPECT_NEAR(neg->spacing()[0], 0.8, 1e-6);
    EXPECT_EQ(neg->orientation().axes, (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
    auto sform = openNiftiSource(path("sform.nii"));
    EXPECT_NEAR(sform->spacing()[0], 2, 1e-6);
    EXPECT_NEAR(sform->spacing()[1], 3, 1e-6);
    EXPECT_NEAR(sform->spacing()[2], 4, 1e-6);
    const std::array<double, 9> rotated{0, -1, 0, 1, 0, 0, 0, 0, 1};
    for (int i = 0; i < 9; ++i)
        EXPECT_NEAR(sform->orientation().axes[std::size_t(i)], rotated[std::size_t(i)], 1e-6) << i;
    EXPECT_NEAR(sform->orientation().origin[0], 5, 1e-6);
    EXPECT_NEAR(sform->orientation().origin[2], 7, 1e-6);
    writeNifti(path("c.nii"), d, DT_COMPLEX64);
    std::string e = errorOf([&] { openNiftiSource(path("c.nii")); });
    EXPECT_NE(e.find("unsupported NIfTI datatype 32 (COMPLEX64"), std::string::npos) << e;
    // A truncated single file names the bytes it needs: 352 of header and extension flag, and
    // 7x6x5 int16 voxels.
    writeNifti(path("t.nii"), d, DT_INT16);
    fs::resize_file(path("t.nii"), fs::file_size(path("t.nii")) - 10);
    expectError(
        [&] { openNiftiSource(path("t.nii")); },
        "t.nii: expected 772 bytes (vox_offset 352 + 7x6x5 voxels of 2 bytes), file has 762");
    // Compressed, the length is known only as the data are read: the slab that meets the end
    // names the slice (7x6 int16 voxels are 84 bytes a slice; 410 of 420 bytes end in slice 4),
    // and the library prints nothing of its own.
    writeGzip(path("tz.nii.gz"), fileBytes(path("t.nii")));
    ::testing::internal::CaptureStderr();
    e = errorOf([&] {
        auto s = openNiftiSource(path("tz.nii.gz"));
        std::vector<float> all(d.x * d.y * d.z);
        s->readSlab(0, d.z, all.data());
    });
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
    EXPECT_NE(e.find("tz.nii.gz: the data end in slice 4 (410 of the 420 bytes of voxels expected "
                     "after decompression found)"),
              std::string::npos)
        << e;
    // A corrupt gzip stream is named as such, not as data that end early: the first 65535 bytes
    // of a 64x64x16 int16 file in a stored deflate block (type 0: LEN, ~LEN, the bytes; zlib
    // decodes ahead in 16 KiB, so the header is read before the damage), then a final block of
    // the reserved type 3 where the other voxels should be.
    {
        writeNifti(path("big.nii"), {64, 64, 16}, DT_INT16);
        std::ifstream in(path("big.nii"), std::ios::binary);
        std::string head(65535, '\0');
        in.read(head.data(), std::streamsize(head.size()));
        std::string gz("\x1f\x8b\x08\0\0\0\0\0\0\x03", 10);  // gzip magic, deflate, no flags
        gz += std::string("\0\xff\xff\0\0", 5);              // stored block of 65535 bytes
        gz += head;
        gz += '\x07';  // BFINAL = 1, BTYPE = 3
        std::ofstream(path("bad.nii.gz"), std::ios::binary) << gz;
    }
    expectError(
        [&] {
            auto s = openNiftiSource(path("bad.nii.gz"));
            std::vector<float> all(64 * 64 * 16);
            s->readSlab(0, 16, all.data());
        },
        "bad.nii.gz: the gzip data are corrupt (zlib: ");
    // A .hdr whose image is gzipped (.img.gz; the library finds it as it does when it loads).
    writeNifti(path("mixed.hdr"), d, DT_INT16);
    writeGzip(path("mixed.img.gz"), fileBytes(path("mixed.img")));
    fs::remove(path("mixed.img"));
    {
        SCOPED_TRACE("mixed.hdr");
        expectPattern(*openNiftiSource(path("mixed.hdr")), d);
    }
    // A .nii.gz reads its own voxels even beside a .nii of the same name (as `gunzip -k`
    // leaves; the library's image-file search would take the .nii).
    writeNifti(path("sib.nii.gz"), d, DT_INT16);
    writeNifti(path("sib.nii"), d, DT_UINT8);  // all zeros
    {
        SCOPED_TRACE("sib.nii.gz");
        expectPattern(*openNiftiSource(path("sib.nii.gz")), d);
    }
    // A header and image pair (.hdr and .img, and both gzipped) reads its voxels from the .img.
    for (const char* f : {"pair.hdr", "gzpair.hdr.gz"}) {
        SCOPED_TRACE(f);
        writeNifti(path(f), d, DT_INT16);
        const std::string img =
            std::string(f).find(".gz") != std::string::npos ? "gzpair.img.gz" : "pair.img";
        ASSERT_TRUE(fs::exists(path(img)));
        auto s = openNiftiSource(path(f));
        expectPattern(*s, d);
    }
    // Files nifti_image_read reads must still open: a big-endian header and data (swapped here with
    // the library's own nifti_swap_as_nifti1), a size of 0 (the library's 1) and a bitpix that
    // disagrees with the datatype (the library goes by the datatype).
    auto patched = [&](const std::string& name, auto edit) {
        writeNifti(path(name), d, DT_INT16);
        std::fstream f(path(name), std::ios::in | std::ios::out | std::ios::binary);
        std::vector<char> bytes((std::istreambuf_iterator<char>(f)),
                                std::istreambuf_iterator<char>());
        nifti_1_header h;
        std::memcpy(&h, bytes.data(), sizeof h);
        edit(h, bytes);
        std::memcpy(bytes.data(), &h, sizeof h);
        f.seekp(0);
        f.write(bytes.data(), std::streamsize(bytes.size()));
    };
    patched("be.nii", [](nifti_1_header& h, std::vector<char>& bytes) {
        for (std::size_t i = std::size_t(h.vox_offset); i + 1 < bytes.size(); i += 2)
            std::swap(bytes[i], bytes[i + 1]);
        nifti_swap_as_nifti1(&h);
    });
    patched("dim4.nii", [](nifti_1_header& h, std::vector<char>&) {
        h.dim[0] = 4;
        h.dim[4] = 0;
    });
    patched("bitpix.nii", [](nifti_1_header& h, std::vector<char>&) { h.bitpix = 0; });
    for (const std::string f : {"be.nii", "dim4.nii", "bitpix.nii"}) {
        SCOPED_TRACE(f);
        auto s = openNiftiSource(path(f));
        EXPECT_NEAR(s->spacing()[2], 1.5, 1e-6);
        expectPattern(*s, d);
        // Of these, only the size of 0 is a header value the reader had to replace.
        const std::vector<SourceWarning> w = s->warnings();
        if (f != "dim4.nii") {
            EXPECT_TRUE(w.empty());
            continue;
        }
        ASSERT_EQ(w.size(), 1u);
        EXPECT_EQ(w[0].text, path(f) +
                                 ": dim[4] is 0 (a size is at least 1); taken as 1, as the "
                                 "NIfTI library takes it");
        EXPECT_FALSE(w[0].spacing);
    }
    // Voxel sizes of NaN and 0 are taken as 1, as the library takes them, and said for each
    // axis whose spacing they give.
    patched("pixdim.nii", [](nifti_1_header& h, std::vector<char>&) {
        h.pixdim[2] = std::numeric_limits<float>::quiet_NaN();
        h.pixdim[3] = 0;
        h.qform_code = h.sform_code = 0;
    });
    auto pixdim = openNiftiSource(path("pixdim.nii"));
    EXPECT_NEAR(pixdim->spacing()[0], 0.8, 1e-6);
    EXPECT_EQ(pixdim->spacing()[1], 1);
    EXPECT_EQ(pixdim->spacing()[2], 1);
    std::vector<SourceWarning> w = pixdim->warnings();
    ASSERT_EQ(w.size(), 2u);
    EXPECT_EQ(w[0].text, path("pixdim.nii") +
                             ": pixdim[2] is nan (expected a voxel size); "
                             "spacing 1 taken along axis 1, as the NIfTI "
                             "library takes it");
    EXPECT_NE(w[1].text.find("pixdim[3] is 0 (expected a voxel size); spacing 1 taken along "
                             "axis 2"),
              std::string::npos)
        << w[1].text;
    EXPECT_TRUE(w[0].spacing && w[1].spacing);
    // An sform states its own axes: its lengths stand where pixdim is NaN, and a column of no
    // length becomes the axis perpendicular to the others (here the cross product of +y and +z),
    // at the spacing of pixdim.
    patched("sform0.nii", [](nifti_1_header& h, std::vector<char>&) {
        h.pixdim[2] = std::numeric_limits<float>::quiet_NaN();
        h.qform_code = 0;
        setSform(h, {{0, 0, 0, 5}, {0, 3, 0, 6}, {0, 0, 4, 7}});
    });
    auto sform0 = openNiftiSource(path("sform0.nii"));
    EXPECT_NEAR(sform0->spacing()[0], 0.8, 1e-6);
    EXPECT_EQ(sform0->spacing()[1], 3);
    EXPECT_EQ(sform0->spacing()[2], 4);
    EXPECT_EQ(sform0->orientation().axes, (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
    w = sform0->warnings();
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].text, path("sform0.nii") +
                             ": the sform's column 0 has length 0 (expected an axis of positive "
                             "length); axis 0 is made perpendicular to the others, with the "
                             "spacing of pixdim[1]");
    EXPECT_FALSE(w[0].spacing) << "it replaces the axis, which --spacing does not";
    // Where the qform is set too, the sform's missing axis is the qform's: here a qform rotated
    // 180 degrees about z (quaternion b, c, d = 0, 0, 1) puts index x along -x.
    patched("sformq.nii", [](nifti_1_header& h, std::vector<char>&) {
        h.qform_code = NIFTI_XFORM_SCANNER_ANAT;
        h.quatern_b = h.quatern_c = 0;
        h.quatern_d = 1;
        h.pixdim[0] = 1;
        setSform(h, {{0, 0, 0, 5}, {0, 3, 0, 6}, {0, 0, 4, 7}});
    });
    auto sformq = openNiftiSource(path("sformq.nii"));
    EXPECT_NEAR(sformq->orientation().axes[0], -1, 1e-9);
    EXPECT_NEAR(sformq->orientation().axes[3], 0, 1e-9);
    expectOneWarning(*sformq, "axis 0 is taken from the qform, with the spacing of pixdim[1]");
    // A qform's columns are its axes times pixdim made positive by the library (1 for -2): the
    // spacing is |pixdim| as the header holds it, the direction the qform's.
    patched("negq.nii", [](nifti_1_header& h, std::vector<char>&) {
        h.pixdim[1] = -2;
        h.qform_code = NIFTI_XFORM_SCANNER_ANAT;
        h.sform_code = 0;
        h.quatern_b = h.quatern_c = h.quatern_d = 0;
        h.pixdim[0] = 1;  // qfac
    });
    auto negq = openNiftiSource(path("negq.nii"));
    EXPECT_NEAR(negq->spacing()[0], 2, 1e-6);
    EXPECT_NEAR(negq->spacing()[1], 0.9, 1e-6);
    EXPECT_TRUE(negq->warnings().empty());
    // A 2D image's third pixdim is not read (the library leaves it; its axis has one voxel).
    patched("flat.nii", [](nifti_1_header& h, std::vector<char>&) {
        h.dim[0] = 2;
        h.dim[3] = 1;
        h.pixdim[3] = 0;
        h.qform_code = h.sform_code = 0;
    });
    auto flat = openNiftiSource(path("flat.nii"));
    EXPECT_EQ(flat->dims(), (Dims{7, 6, 1}));
    EXPECT_TRUE(flat->warnings().empty()) << flat->warnings()[0].text;
    // Nor is its sform's third column, which a 2D image may leave empty.
    patched("flat2.nii", [](nifti_1_header& h, std::vector<char>&) {
        h.dim[0] = 2;
        h.dim[3] = 1;
        h.qform_code = 0;
        setSform(h, {{0.8f, 0, 0, 0}, {0, 0.9f, 0, 0}, {0, 0, 0, 0}});
    });
    auto flat2 = openNiftiSource(path("flat2.nii"));
    EXPECT_TRUE(flat2->warnings().empty()) << flat2->warnings()[0].text;
    EXPECT_EQ(flat2->orientation().axes, (std::array<double, 9>{1, 0, 0, 0, 1, 0, 0, 0, 1}));
    // The library refuses a first size of 0 (with a message of its own on stderr): so does the
    // reader, naming the field, and the library prints nothing.
    patched("dim1.nii", [](nifti_1_header& h, std::vector<char>&) { h.dim[1] = 0; });
    ::testing::internal::CaptureStderr();
    e = errorOf([&] { openNiftiSource(path("dim1.nii")); });
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
    EXPECT_NE(e.find("dim1.nii: dim[1] is 0 (expected a size of at least 1)"), std::string::npos)
        << e;
    // The file scaled by @p slope, read whole: @p each(exact scaled value, value read) per voxel.
    auto readScaled = [&](const char* file, float slope, auto each) {
        patched(file, [slope](nifti_1_header& h, std::vector<char>&) {
            h.scl_slope = slope;
            h.scl_inter = 0;
        });
        auto src = openNiftiSource(path(file));
        Volume v = readWholeSource(*src);
        for (std::size_t k = 0; k < d.z; ++k)
            for (std::size_t j = 0; j < d.y; ++j)
                for (std::size_t i = 0; i < d.x; ++i) {
                    SCOPED_TRACE(std::to_string(i) + " " + std::to_string(j) + " " +
                                 std::to_string(k));
                    each(double(slope) * double(std::int16_t(pattern(i, j, k))), v.value(i, j, k));
                }
        return src;
    };
    // Scaling is applied in double and rounded once, and the rounding it causes is counted:
    // int16 values times 0.1 are mostly not floats.
    std::size_t inexact = 0;
    auto scaled = readScaled("scaled.nii", 0.1f, [&](double exact, double got) {
        EXPECT_EQ(float(got), float(exact));
        inexact += double(float(exact)) != exact;
    });
    EXPECT_GT(inexact, 0u);
    EXPECT_EQ(scaled->loss().inexactVoxels, inexact);
    EXPECT_EQ(scaled->loss().overflowVoxels, 0u);
    // A slope that takes values beyond f32 stores them as +-Inf, and says how many: every voxel
    // but the zeros (|v| >= 1 times 1e38 exceeds FLT_MAX = 3.4e38 from |v| = 4 on; below, the
    // product rounds, which counts as inexact but not as overflow).
    std::uint64_t beyond = 0;
    auto over = readScaled("overflow.nii", 1e38f, [&](double exact, double got) {
        const bool inf = std::fabs(exact) > double(std::numeric_limits<float>::max());
        EXPECT_EQ(std::isinf(got), inf);
        beyond += inf;
    });
    EXPECT_GT(beyond, 0u);
    EXPECT_EQ(over->loss().overflowVoxels, beyond);
    EXPECT_TRUE(std::isfinite(over->loss().maxError)) << "the rounding of the finite ones";
    // A vox_offset no file can have (found by the fuzzer: it overflowed the size check).
    writeNifti(path("o.nii"), d, DT_INT16);
    {
        std::fstream f(path("o.nii"), std::ios::in | std::ios::out | std::ios::binary);
        const float huge = 4.7e27f;
        f.seekp(108);
        f.write(reinterpret_cast<const char*>(&huge), sizeof huge);
    }
    e = errorOf([&] { openNiftiSource(path("o.nii")); });
    EXPECT_NE(e.find("o.nii: vox_offset"), std::string::npos) << e;
    EXPECT_NE(e.find("is not a byte offset in the file"), std::string::npos) << e;
    std::ofstream(path("junk.nii")) << "junk";
    EXPECT_NE(errorOf([&] { openNiftiSource(path("junk.nii")); }).find("junk.nii: not a readable NIfTI file"), std::string::npos);
}

/// Rows [y0, y1) of slices [z0, z0 + n) read by readRows hold the pattern.
void expectPatternRows(SliceSource& s, std::size_t z0, std::size_t n, std::size_t y0,
                       std::size_t y1)
{
    ASSERT_TRUE(s.readsRows()) << s.description();
    const Dims d = s.dims();
    std::vector<float> rows(d.x * (y1 - y0) * n);
    s.readRows(z0, n, y0, y1, rows.data());
    for (std::size_t k = 0; k < n; ++k)
        for (std::size_t j = y0; j < y1; ++j)
            for (std::size_t i = 0; i < d.x; ++i)
                ASSERT_EQ(rows[(k * (y1 - y0) + (j - y0)) * d.x + i], pattern(i, j, z0 + k))
                    << s.description() << " " << i << "," << j << "," << z0 + k;
}

TEST_F(SourceTest, UncompressedFilesReadRowsWhereTheyLie)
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

/// The tags of a page of w x h unsigned grey samples (16-bit, or @p bits), one a pixel.
void setGreyPage(TIFF* t, std::uint32_t w, std::uint32_t h, std::uint16_t compression,
                 std::uint16_t bits = 16)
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
                    std::size_t firstZ = 0, std::uint16_t compression = COMPRESSION_NONE,
                    std::uint32_t rowsPerStrip = 1, const std::string& description = {},
                    float xResolution = 0, float yResolution = 0)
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

TEST_F(SourceTest, TiffMultiPageAndFolderOfSlices)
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

TEST_F(SourceTest, TiffFolderSlicesGoByTheirNumbers)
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

/// A 16-bit TIFF of one directory whose @p images images of w x h lie one after the other from
/// its first strip on (the pattern, slice after slice), as ImageJ writes stacks over 4 GiB: the
/// header, the directory, the description, then the data. Big-endian where @p big.
void writeOneDirectoryStack(const std::string& file, std::uint32_t w, std::uint32_t h,
                            std::uint32_t images, const std::string& description, bool big,
                            std::uint32_t samples = 1)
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
    entry(256, 4, 1, w);                                         // ImageWidth
    entry(257, 4, 1, h);                                         // ImageLength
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

TEST_F(SourceTest, TiffImageJStacksGiveTheirVoxelSizeAndAllTheirImages)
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
    // (Hyperstacks: TiffChannelsFramesAndSeriesAreChosen.) More images than pages, in pages
    // of their own, is a file that lost some.
    writeTiffPages(path("lost.tif"), pages, 0, COMPRESSION_NONE, 1, "ImageJ=1.54f\nimages=6\n");
    std::string e = errorOf([&] { openTiffSource(path("lost.tif")); });
    EXPECT_NE(e.find("lost.tif: its ImageJ description says 6 images, but it has 3 pages"),
              std::string::npos)
        << e;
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
    // A count ImageJ cannot use it ignores; the reader too, and says so.
    writeTiffPages(path("badcount.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\nframes=abc\n");
    auto badcount = openTiffSource(path("badcount.tif"));
    expectOneWarning(*badcount,
                     "gives frames=abc (expected a whole number of at "
                     "least 1); 1 taken");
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
    // Other calibrations are not applied, and said so.
    writeTiffPages(path("poly.tif"), pages, 0, COMPRESSION_NONE, 1,
                   "ImageJ=1.54f\nimages=3\ncf=1\nc0=1\nc1=2\nc2=3\n");
    auto poly = openTiffSource(path("poly.tif"));
    expectOneWarning(*poly,
                     "poly.tif: its ImageJ value calibration (cf=1) is "
                     "not applied");
    expectPattern(*poly, d);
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

TEST_F(SourceTest, OmeTiffGivesItsVoxelSizeAndRefusesPagesThatAreNotOneVolume)
{
    const Dims d{6, 4, 3};
    const std::vector<std::pair<std::uint32_t, std::uint32_t>> pages(3, {6, 4});
    // The OME-XML Bio-Formats and tifffile write, cut to what matters here.
    auto ome = [](const std::string& pixels, const std::string& inside = {},
                  const std::string& after = {}) {
        return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<OME "
               "xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image ID=\"Image:0\">"
               "<Pixels ID=\"Pixels:0\" DimensionOrder=\"XYZCT\" Type=\"uint16\" SizeX=\"6\" "
               "SizeY=\"4\" " +
               pixels + "><Channel ID=\"Channel:0:0\" SamplesPerPixel=\"1\"/>" + inside +
               "</Pixels></Image>" + after + "</OME>";
    };
    auto write = [&](const std::string& name, const std::string& xml) {
        writeTiffPages(path(name), pages, 0, COMPRESSION_NONE, 1, xml, 72, 72);
        return path(name);
    };
    const std::string own =
        "<TiffData IFD=\"0\" PlaneCount=\"3\"><UUID FileName=\"a.ome.tif\">urn:uuid:1</UUID>"
        "</TiffData>";
    auto a = openTiffSource(write("a.ome.tif", ome("SizeZ=\"3\" SizeC=\"1\" SizeT=\"1\" "
                                                   "PhysicalSizeX=\"0.5\" PhysicalSizeY=\"0.5\" "
                                                   "PhysicalSizeZ=\"2\"",
                                                   own)));
    EXPECT_EQ(a->spacing(), (std::array<double, 3>{0.5, 0.5, 2})) << "µm, OME's default unit";
    EXPECT_TRUE(a->warnings().empty());
    expectPattern(*a, d);
    // Units that differ are brought to the first one's; a prefixed namespace reads the same.
    auto units = openTiffSource(
        write("units.ome.tif",
              "<ome:OME xmlns:ome=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><ome:Image>"
              "<ome:Pixels SizeZ=\"3\" PhysicalSizeX=\"500\" PhysicalSizeXUnit=\"nm\" "
              "PhysicalSizeY=\"0.5\" PhysicalSizeYUnit=\"\u00b5m\" PhysicalSizeZ=\"0.002\" "
              "PhysicalSizeZUnit=\"mm\"/></ome:Image></ome:OME>"));
    EXPECT_NEAR(units->spacing()[0], 500, 1e-9);
    EXPECT_NEAR(units->spacing()[1], 500, 1e-9);
    EXPECT_NEAR(units->spacing()[2], 2000, 1e-9);
    // A size in no length unit is said, and that axis keeps spacing 1.
    auto pixel = openTiffSource(
        write("pixel.ome.tif", ome("SizeZ=\"3\" PhysicalSizeX=\"0.5\" PhysicalSizeY=\"0.5\" "
                                   "PhysicalSizeZ=\"3\" PhysicalSizeZUnit=\"pixel\"")));
    EXPECT_EQ(pixel->spacing(), (std::array<double, 3>{0.5, 0.5, 1}));
    ASSERT_EQ(pixel->warnings().size(), 1u);
    EXPECT_EQ(pixel->warnings()[0].text,
              path("pixel.ome.tif") +
                  ": its OME-XML gives PhysicalSizeZ 3 pixel (expected a "
                  "positive length in a unit of length); spacing 1 taken "
                  "along axis 2");
    // Pages that are not the planes of one volume, in order, are refused.
    const std::pair<std::string, std::string> refused[] = {
        {ome("SizeZ=\"3\" SizeC=\"2\""),
         "an OME-TIFF holds 2 channels; choose one with --channel (0 to 1)"},
        {ome("SizeZ=\"3\"", "", "<Image ID=\"Image:1\"><Pixels SizeZ=\"3\"/></Image>"),
         "an OME-TIFF holds 2 series; choose one with --series (0 to 1)"},
        {ome("SizeZ=\"3\"",
             "<TiffData IFD=\"0\" PlaneCount=\"1\"><UUID FileName=\"bad.ome.tif\">urn:uuid:1"
             "</UUID></TiffData><TiffData IFD=\"1\" FirstZ=\"1\" PlaneCount=\"2\"><UUID "
             "FileName=\"b.ome.tif\">urn:uuid:2</UUID></TiffData>"),
         "its OME-XML puts planes in " + path("b.ome.tif") +
             ", which cannot be opened as a TIFF (no such file; expected the files of "
             "the set side by side)"},
        {ome("SizeZ=\"4\""), "its OME-XML gives SizeZ 4, but the file has 3 pages"},
        {ome("SizeZ=\"3\"", "<TiffData IFD=\"0\" FirstZ=\"2\" PlaneCount=\"1\"/>"),
         "its OME-XML places plane z 0 of channel 0 and time point 0 on no page"},
        {ome("SizeZ=\"3\"", "<TiffData IFD=\"1\" PlaneCount=\"3\"/>"),
         "its OME-XML places plane z 2 of channel 0 and time point 0 on page 3, but the file has "
         "3 pages"},
        {"<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image><Pixels "
         "SizeZ=\"3\" DimensionOrder=\"XYZZT\"/></Image></OME>",
         "its OME-XML gives DimensionOrder \"XYZZT\" (expected XY and then Z, C and T in some "
         "order)"},
        {ome("SizeZ=\"x3\""), "(expected"},
    };
    for (const auto& [xml, message] : refused) {
        SCOPED_TRACE(message);
        const std::string file = write("bad.ome.tif", xml);
        if (message == "(expected") {
            // A malformed number is XML the reader cannot use: said, and the pages taken as slices.
            auto s = openTiffSource(file);
            ASSERT_EQ(s->warnings().size(), 1u);
            EXPECT_EQ(s->warnings()[0].text,
                      file +
                          ": its OME-XML cannot be read (Pixels SizeZ=\"x3\" is no "
                          "whole number below 2^64); its pages are taken as the "
                          "slices, at spacing 1");
            continue;
        }
        expectError([&] { openTiffSource(file); }, file + ": " + message);
    }
    // Pages of another size than the XML's SizeX and SizeY hold the data: read at their size,
    // and said.
    writeTiffPages(path("sized.ome.tif"), {{7, 4}, {7, 4}, {7, 4}}, 0, COMPRESSION_NONE, 1,
                   ome("SizeZ=\"3\""));
    auto sized = openTiffSource(path("sized.ome.tif"));
    expectPattern(*sized, {7, 4, 3});
    expectOneWarning(*sized,
                     "sized.ome.tif page 0: is 7x4, but its OME-XML gives SizeX 6 and "
                     "SizeY 4; the pages' size is taken");
    // A renamed file names itself by its old name, under the root's UUID: read as itself, as
    // Bio-Formats reads it; a UUID of another file, without a name, is another file.
    auto renamed = openTiffSource(write(
        "renamed.ome.tif",
        "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" UUID=\"urn:uuid:1\">"
        "<Image><Pixels SizeZ=\"3\" PhysicalSizeX=\"2\" PhysicalSizeY=\"2\" PhysicalSizeZ=\"2\">"
        "<TiffData PlaneCount=\"3\"><UUID FileName=\"original.ome.tif\">urn:uuid:1</UUID>"
        "</TiffData></Pixels></Image></OME>"));
    EXPECT_EQ(renamed->spacing(), (std::array<double, 3>{2, 2, 2}));
    // A UUID printed over lines is the same UUID; a FileName that is the file's own is the file.
    for (const std::string& uuid :
         {std::string("<UUID FileName=\"x.ome.tif\">\n  urn:uuid:1\n</UUID>"),
          std::string("<UUID FileName=\"self.ome.tif\">urn:uuid:7</UUID>")}) {
        SCOPED_TRACE(uuid);
        auto self = openTiffSource(write(
            "self.ome.tif",
            "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" UUID=\"urn:uuid:1\">"
            "<Image><Pixels SizeZ=\"3\"><TiffData PlaneCount=\"3\">" +
                uuid + "</TiffData></Pixels></Image></OME>"));
        EXPECT_TRUE(self->warnings().empty());
        expectPattern(*self, d);
    }
    std::string e = errorOf([&] {
        openTiffSource(write(
            "uuid.ome.tif",
            "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" UUID=\"urn:uuid:1\">"
            "<Image><Pixels SizeZ=\"3\"><TiffData IFD=\"0\" PlaneCount=\"1\"><UUID>urn:uuid:1"
            "</UUID></TiffData><TiffData IFD=\"1\" FirstZ=\"1\" PlaneCount=\"2\"><UUID>urn:uuid:2"
            "</UUID></TiffData></Pixels></Image></OME>"));
    });
    EXPECT_NE(e.find("uuid.ome.tif: its OME-XML puts plane z 1 of channel 0 and time point 0 in "
                     "another file, UUID urn:uuid:2, without its FileName (expected a FileName, "
                     "as the file is found by it)"),
              std::string::npos)
        << e;
    // Elements of other namespaces (a vendor's annotation) are passed over; a prefixed root
    // reads as any other.
    auto annotated = openTiffSource(write(
        "annot.ome.tif",
        "<ome:OME\n xmlns:ome=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" "
        "xmlns:x=\"urn:vendor\"><ome:Image><ome:Pixels SizeZ=\"3\" PhysicalSizeZ=\"4\"/>"
        "</ome:Image><ome:StructuredAnnotations><ome:XMLAnnotation><ome:Value><x:Pixels "
        "SizeZ=\"7\"/></ome:Value></ome:XMLAnnotation></ome:StructuredAnnotations></ome:OME>"));
    EXPECT_EQ(annotated->spacing()[2], 4);
    // A size missing beside others, and a first unit that is no length, are said.
    auto noz = openTiffSource(
        write("noz.ome.tif", ome("SizeZ=\"3\" PhysicalSizeX=\"0.1\" PhysicalSizeY=\"0.1\"")));
    EXPECT_EQ(noz->spacing(), (std::array<double, 3>{0.1, 0.1, 1}));
    ASSERT_EQ(noz->warnings().size(), 1u);
    EXPECT_NE(noz->warnings()[0].text.find("gives no PhysicalSizeZ; spacing 1 taken along axis 2"),
              std::string::npos);
    auto px = openTiffSource(write("px.ome.tif", ome("SizeZ=\"3\" PhysicalSizeX=\"0.5\" "
                                                     "PhysicalSizeXUnit=\"pixel\" "
                                                     "PhysicalSizeY=\"2\" PhysicalSizeZ=\"3\" "
                                                     "PhysicalSizeZUnit=\"ft\"")));
    EXPECT_EQ(px->spacing()[0], 1);
    EXPECT_EQ(px->spacing()[1], 2);
    EXPECT_NEAR(px->spacing()[2], 3 * 0.3048e6, 1e-3) << "feet in µm, the first unit of length";
    ASSERT_EQ(px->warnings().size(), 1u);
    // Units so far apart that the spacing leaves the doubles are said, not stored.
    auto apart = openTiffSource(write("apart.ome.tif", ome("SizeZ=\"3\" PhysicalSizeX=\"1\" "
                                                           "PhysicalSizeXUnit=\"ym\" "
                                                           "PhysicalSizeY=\"1e300\" "
                                                           "PhysicalSizeYUnit=\"Ym\" "
                                                           "PhysicalSizeZ=\"1\" "
                                                           "PhysicalSizeZUnit=\"ym\"")));
    EXPECT_EQ(apart->spacing(), (std::array<double, 3>{1, 1, 1}));
    expectOneWarning(*apart, "PhysicalSizeY 1e300 Ym, which is inf ym");
    // A BinaryOnly stub keeps its metadata in another file, which is not read.
    auto stub = openTiffSource(
        write("stub.ome.tif",
              "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\">"
              "<BinaryOnly MetadataFile=\"set.companion.ome\" UUID=\"urn:uuid:9\"/></OME>"));
    expectOneWarning(*stub,
                     "keeps its metadata in set.companion.ome (BinaryOnly), "
                     "which is not read; its pages are taken as the slices");
    // XML that does not parse is said, and the pages are taken as the slices.
    auto broken = openTiffSource(
        write("broken.ome.tif",
              "<?xml version=\"1.0\"?><OME "
              "xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image>"));
    expectOneWarning(*broken,
                     "broken.ome.tif: its OME-XML cannot be read (no "
                     "element found at line 1)");
    expectPattern(*broken, d);
}

/// @p s holds, as its slice z, page @p pages[z] of a file written by writeTiffPages (or image
/// pages[z] of writeOneDirectoryStack), read whole and in a band of rows where it reads rows.
void expectPages(SliceSource& s, Dims d, const std::vector<std::size_t>& pages)
{
    ASSERT_EQ(s.dims(), d) << s.description();
    ASSERT_EQ(pages.size(), d.z);
    Volume v = readWholeSource(s);
    for (std::size_t k = 0; k < d.z; ++k)
        for (std::size_t j = 0; j < d.y; ++j)
            for (std::size_t i = 0; i < d.x; ++i)
                ASSERT_EQ(v.value(i, j, k), pattern(i, j, pages[k]))
                    << s.description() << " " << i << "," << j << "," << k;
    if (!s.readsRows() || d.y < 3) return;
    std::vector<float> rows(d.x * 2 * (d.z - 1));
    s.readRows(1, d.z - 1, 1, 3, rows.data());
    for (std::size_t k = 1; k < d.z; ++k)
        for (std::size_t j = 1; j < 3; ++j)
            for (std::size_t i = 0; i < d.x; ++i)
                ASSERT_EQ(rows[((k - 1) * 2 + (j - 1)) * d.x + i], pattern(i, j, pages[k]))
                    << s.description() << " rows " << i << "," << j << "," << k;
}

/// Opening TIFF @p file with @p planes fails, in words holding @p text.
void expectTiffRefused(const std::string& file, const VolumeChoice& planes, const std::string& text)
{
    expectError([&] { openTiffSource(file, planes); }, text);
}

TEST_F(SourceTest, TiffChannelsFramesAndSeriesAreChosen)
{
    using Pages = std::vector<std::pair<std::uint32_t, std::uint32_t>>;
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

    // OME-TIFF: 2 channels of 3 planes, XYZCT (z fastest) without TiffData: a page a plane.
    const std::string xmlns = "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\">";
    auto ome = [&](const std::string& name, const Pages& pages, const std::string& xml) {
        writeTiffPages(path(name), pages, 0, COMPRESSION_NONE, 1, xmlns + xml + "</OME>");
        return path(name);
    };
    const std::string zct = ome("zct.ome.tif", Pages(6, {6, 4}),
                                "<Image><Pixels DimensionOrder=\"XYZCT\" SizeZ=\"3\" SizeC=\"2\" "
                                "PhysicalSizeZ=\"4\"/></Image>");
    auto c1 = openTiffSource(zct, VolumeChoice{{}, 1, {}});
    expectPages(*c1, {6, 4, 3}, {3, 4, 5});
    EXPECT_EQ(c1->spacing()[2], 4);
    // The only time point may be named.
    expectPages(*openTiffSource(zct, VolumeChoice{{}, 1, 0}), {6, 4, 3}, {3, 4, 5});
    expectTiffRefused(zct, VolumeChoice{{}, 1, 1},
                      "zct.ome.tif: an OME-TIFF holds 1 time point, so no time point 1 (--frame "
                      "counts from 0)");
    // XYCZT: channels fastest.
    expectPages(*openTiffSource(ome("czt.ome.tif", Pages(6, {6, 4}),
                                    "<Image><Pixels DimensionOrder=\"XYCZT\" SizeZ=\"3\" "
                                    "SizeC=\"2\"/></Image>"),
                                VolumeChoice{{}, 0, {}}),
                {6, 4, 3}, {0, 2, 4});
    // A TiffData a plane, as Bio-Formats writes them, here on pages in no order.
    std::string planes;
    const std::size_t pageOf[2][3] = {{5, 0, 3}, {1, 4, 2}};
    for (std::size_t c = 0; c < 2; ++c)
        for (std::size_t z = 0; z < 3; ++z)
            planes += "<TiffData IFD=\"" + std::to_string(pageOf[c][z]) + "\" FirstZ=\"" +
                      std::to_string(z) + "\" FirstC=\"" + std::to_string(c) +
                      "\" PlaneCount=\"1\"/>";
    const std::string each = ome("each.ome.tif", Pages(6, {6, 4}),
                                 "<Image><Pixels DimensionOrder=\"XYZCT\" SizeZ=\"3\" "
                                 "SizeC=\"2\">" +
                                     planes + "</Pixels></Image>");
    for (std::size_t c = 0; c < 2; ++c) {
        expectPages(*openTiffSource(each, VolumeChoice{{}, c, {}}), {6, 4, 3},
                    {pageOf[c][0], pageOf[c][1], pageOf[c][2]});
    }
    // Two series, of other page sizes: each is read from its own pages, with its own voxel size.
    const std::string two =
        ome("two.ome.tif", {{6, 4}, {6, 4}, {6, 4}, {5, 3}, {5, 3}},
            "<Image ID=\"Image:0\"><Pixels SizeZ=\"3\" PhysicalSizeX=\"1\" PhysicalSizeY=\"1\" "
            "PhysicalSizeZ=\"1\"><TiffData IFD=\"0\" PlaneCount=\"3\"/></Pixels></Image>"
            "<Image ID=\"Image:1\"><Pixels SizeZ=\"2\" PhysicalSizeX=\"2\" PhysicalSizeY=\"2\" "
            "PhysicalSizeZ=\"8\"><TiffData IFD=\"3\" PlaneCount=\"2\"/></Pixels></Image>");
    expectTiffRefused(two, {},
                      "two.ome.tif: an OME-TIFF holds 2 series; choose one with --series (0 to 1)");
    auto s1 = openTiffSource(two, VolumeChoice{1, {}, {}});
    expectPages(*s1, {5, 3, 2}, {3, 4});
    EXPECT_EQ(s1->spacing(), (std::array<double, 3>{2, 2, 8}));
    EXPECT_NE(s1->description().find("(series 1 of 2)"), std::string::npos);
    expectPages(*openTiffSource(two, VolumeChoice{0, {}, {}}), {6, 4, 3}, {0, 1, 2});
    // A series without TiffData among several: Bio-Formats would read the file's first pages,
    // tifffile would drop the series, so neither is guessed.
    expectTiffRefused(ome("follow.ome.tif", {{6, 4}, {6, 4}, {6, 4}, {5, 3}, {5, 3}},
                          "<Image><Pixels SizeZ=\"3\"/></Image><Image><Pixels "
                          "SizeZ=\"2\"/></Image>"),
                      VolumeChoice{1, {}, {}},
                      "follow.ome.tif: its OME-XML gives series 1 of 2 no TiffData, so which "
                      "pages hold its planes is not known");
    // A channel in another file of a multi-file set (writeTiffPages: pattern 10 on): read from
    // there, by its FileName, beside this file.
    const std::string split =
        ome("split.ome.tif", Pages(3, {6, 4}),
            "<Image><Pixels SizeZ=\"3\" SizeC=\"2\"><TiffData FirstC=\"0\" PlaneCount=\"3\"><UUID "
            "FileName=\"split.ome.tif\">urn:uuid:1</UUID></TiffData><TiffData FirstC=\"1\" "
            "PlaneCount=\"3\"><UUID FileName=\"other.ome.tif\">urn:uuid:2</UUID></TiffData>"
            "</Pixels></Image>");
    expectPages(*openTiffSource(split, VolumeChoice{{}, 0, {}}), {6, 4, 3}, {0, 1, 2});
    expectTiffRefused(split, VolumeChoice{{}, 1, {}},
                      "split.ome.tif: its OME-XML puts planes in " + path("other.ome.tif") +
                          ", which cannot be opened as a TIFF (no such file; "
                          "expected the files of the set side by side)");
    writeTiffPages(path("other.ome.tif"), Pages(3, {6, 4}), 10);
    auto c1other = openTiffSource(split, VolumeChoice{{}, 1, {}});
    expectPages(*c1other, {6, 4, 3}, {10, 11, 12});
    EXPECT_EQ(c1other->description(),
              "tiff " + split + " (channel 1 of 2) and 1 other file of its set");
    // The other file's own OME-XML must give it the UUID the TiffData do (a file of another
    // set, or another acquisition, is not read in its place); without a UUID it is not judged.
    writeTiffPages(path("other.ome.tif"), Pages(3, {6, 4}), 10, COMPRESSION_NONE, 1,
                   xmlns + "</OME>");
    expectPages(*openTiffSource(split, VolumeChoice{{}, 1, {}}), {6, 4, 3}, {10, 11, 12});
    writeTiffPages(path("other.ome.tif"), Pages(3, {6, 4}), 10, COMPRESSION_NONE, 1,
                   "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" "
                   "UUID=\" urn:uuid:9 \"></OME>");
    expectTiffRefused(split, VolumeChoice{{}, 1, {}},
                      "other.ome.tif: its OME-XML gives it UUID urn:uuid:9, but " + split +
                          "'s puts planes in it as urn:uuid:2 (expected the files of one set)");
    writeTiffPages(path("other.ome.tif"), Pages(3, {6, 4}), 10, COMPRESSION_NONE, 1,
                   "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" "
                   "UUID=\"urn:uuid:2\"></OME>");
    expectPages(*openTiffSource(split, VolumeChoice{{}, 1, {}}), {6, 4, 3}, {10, 11, 12});
    // A TiffData without UUID is this file's: with one naming another file, that one is
    // another file, not this one renamed.
    writeTiffPages(path("b.ome.tif"), Pages(2, {6, 4}), 20);
    expectPages(*openTiffSource(
                    ome("nouuid.ome.tif", Pages(2, {6, 4}),
                        "<Image><Pixels SizeZ=\"2\" SizeC=\"2\"><TiffData IFD=\"0\" FirstC=\"0\" "
                        "PlaneCount=\"2\"/><TiffData IFD=\"0\" FirstC=\"1\" PlaneCount=\"2\"><UUID "
                        "FileName=\"b.ome.tif\">urn:uuid:2</UUID></TiffData></Pixels></Image>"),
                    VolumeChoice{{}, 1, {}}),
                {6, 4, 2}, {20, 21});
    // A FileName is a name beside the file, not a path.
    expectTiffRefused(
        ome("path.ome.tif", Pages(2, {6, 4}),
            "<Image><Pixels SizeZ=\"3\"><TiffData IFD=\"0\" PlaneCount=\"2\"/><TiffData "
            "IFD=\"0\" FirstZ=\"2\"><UUID FileName=\"../b.ome.tif\">urn:uuid:2</UUID></TiffData>"
            "</Pixels></Image>"),
        {},
        "path.ome.tif: its OME-XML puts planes in \"../b.ome.tif\" (expected the name of a file "
        "beside it)");
    // Time points, FirstT, and a DimensionOrder (XYZTC) in which t is not the slowest.
    const std::string times =
        ome("times.ome.tif", Pages(4, {6, 4}),
            "<Image><Pixels DimensionOrder=\"XYZTC\" SizeZ=\"2\" SizeT=\"2\"><TiffData IFD=\"2\" "
            "PlaneCount=\"2\"/><TiffData IFD=\"0\" FirstT=\"1\" PlaneCount=\"2\"/></Pixels>"
            "</Image>");
    expectTiffRefused(times, {},
                      "an OME-TIFF holds 2 time points; choose one with --frame (0 to 1)");
    auto t1 = openTiffSource(times, VolumeChoice{{}, {}, 1});
    expectPages(*t1, {6, 4, 2}, {0, 1});
    EXPECT_NE(t1->description().find("(time point 1 of 2)"), std::string::npos);
    expectPages(*openTiffSource(times, VolumeChoice{{}, {}, 0}), {6, 4, 2}, {2, 3});
    // Z not fastest (XYCZT): channel 1's planes are every other one, and a run that starts
    // between two of them (FirstZ 1, FirstC 0: plane 2) places the next (plane 3, z 1).
    expectPages(*openTiffSource(
                    ome("runs.ome.tif", Pages(6, {6, 4}),
                        "<Image><Pixels DimensionOrder=\"XYCZT\" SizeZ=\"3\" SizeC=\"2\">"
                        "<TiffData IFD=\"2\" FirstZ=\"1\" PlaneCount=\"4\"/><TiffData IFD=\"0\" "
                        "PlaneCount=\"2\"/></Pixels></Image>"),
                    VolumeChoice{{}, 1, {}}),
                {6, 4, 3}, {1, 3, 5});
    // Without IFD or PlaneCount a TiffData takes the file's pages from its plane on; where
    // several place a plane, the last decides, as Bio-Formats and tifffile read them.
    expectPages(*openTiffSource(ome("all.ome.tif", Pages(6, {6, 4}),
                                    "<Image><Pixels SizeZ=\"3\" SizeC=\"2\"><TiffData/></Pixels>"
                                    "</Image>"),
                                VolumeChoice{{}, 1, {}}),
                {6, 4, 3}, {3, 4, 5});
    expectPages(*openTiffSource(ome("later.ome.tif", Pages(5, {6, 4}),
                                    "<Image><Pixels SizeZ=\"3\"><TiffData/><TiffData IFD=\"4\" "
                                    "FirstZ=\"2\" PlaneCount=\"1\"/></Pixels></Image>")),
                {6, 4, 3}, {0, 1, 4});
    // A First counted from 1 (FirstC 2 of 2 channels) is refused, not taken as another plane.
    expectTiffRefused(ome("onebased.ome.tif", Pages(2, {6, 4}),
                          "<Image><Pixels SizeZ=\"1\" SizeC=\"2\"><TiffData IFD=\"0\" FirstC=\"1\" "
                          "PlaneCount=\"1\"/><TiffData IFD=\"1\" FirstC=\"2\" PlaneCount=\"1\"/>"
                          "</Pixels></Image>"),
                      VolumeChoice{{}, 1, {}},
                      "onebased.ome.tif: its OME-XML gives a TiffData FirstC 2 where SizeC is 2 "
                      "(expected planes counted from 0)");
    // An RGB plane holds three channels (SizeC 3, SamplesPerPixel 3), one a sample
    // (TiffPixelsOfSeveralSamplesGiveAChannelEach reads them).
    expectTiffRefused(ome("rgb.ome.tif", Pages(2, {6, 4}),
                          "<Image><Pixels SizeZ=\"2\" SizeC=\"3\"><Channel "
                          "SamplesPerPixel=\"3\"/><TiffData/></Pixels></Image>"),
                      {},
                      "rgb.ome.tif: an OME-TIFF holds 3 channels; choose one with --channel (0 "
                      "to 2)");
    // A z-stack split over files (as Micro-Manager splits at 4 GB): its planes from both.
    writeTiffPages(path("part_1.ome.tif"), Pages(2, {6, 4}), 30);
    const std::string part =
        ome("part.ome.tif", Pages(2, {6, 4}),
            "<Image><Pixels SizeZ=\"4\"><TiffData IFD=\"0\" PlaneCount=\"2\"/><TiffData IFD=\"0\" "
            "FirstZ=\"2\" PlaneCount=\"2\"><UUID FileName=\"part_1.ome.tif\">urn:uuid:2</UUID>"
            "</TiffData></Pixels></Image>");
    expectPages(*openTiffSource(part), {6, 4, 4}, {0, 1, 30, 31});
    // A plane placed beyond the other file's pages is refused there.
    expectTiffRefused(
        ome("part2.ome.tif", Pages(2, {6, 4}),
            "<Image><Pixels SizeZ=\"4\"><TiffData IFD=\"0\" PlaneCount=\"2\"/><TiffData IFD=\"1\" "
            "FirstZ=\"2\" PlaneCount=\"2\"><UUID FileName=\"part_1.ome.tif\">urn:uuid:2</UUID>"
            "</TiffData></Pixels></Image>"),
        {},
        "part_1.ome.tif page 2: is beyond its 2 pages (the OME-XML of " + path("part2.ome.tif") +
            " places a plane there)");
    // Beyond the file's pages, a stack must lie partly in other files, and within 2^20 planes
    // more (an absurd SizeZ is not allocated).
    expectTiffRefused(
        ome("huge.ome.tif", Pages(2, {6, 4}),
            "<Image><Pixels SizeZ=\"100000000000\"><TiffData IFD=\"0\" PlaneCount=\"2\"/>"
            "<TiffData IFD=\"0\" FirstZ=\"2\"><UUID "
            "FileName=\"part_1.ome.tif\">urn:uuid:2</UUID></TiffData></Pixels></Image>"),
        {},
        "huge.ome.tif: its OME-XML gives SizeZ 100000000000, but the file has 2 pages and other "
        "files may hold 1048576 planes more");
    // The last of 100,000 series is chosen (of the others, only their count is kept).
    std::string many;
    for (int i = 0; i < 99999; ++i) many += "<Image/>";
    many += "<Image><Pixels><TiffData IFD=\"0\"/></Pixels></Image>";
    expectPages(
        *openTiffSource(ome("many.ome.tif", Pages(1, {6, 4}), many), VolumeChoice{99999, {}, {}}),
        {6, 4, 1}, {0});
    // XML nested without end is refused as XML, and the pages taken as they are.
    std::string deep;
    for (int i = 0; i < 5000; ++i) deep += "<a>";
    auto nested = openTiffSource(ome("deep.ome.tif", Pages(1, {6, 4}), deep));
    expectOneWarning(*nested, "its OME-XML cannot be read (elements nested deeper than 4096)");
    // ... but a choice given where the XML cannot say which pages are which is refused.
    expectTiffRefused(path("deep.ome.tif"), VolumeChoice{{}, 0, {}},
                      "its OME-XML cannot be read (elements nested deeper than 4096), so no "
                      "series, channel or frame can be chosen in it");
    // Numbers may have white space around them (XML Schema's integers), nothing else.
    expectPages(*openTiffSource(ome("space.ome.tif", Pages(3, {6, 4}),
                                    "<Image><Pixels SizeZ=\" 3\"><TiffData IFD=\"0\" "
                                    "PlaneCount=\"3 \"/></Pixels></Image>")),
                {6, 4, 3}, {0, 1, 2});
    expectOneWarning(*openTiffSource(ome("minus.ome.tif", Pages(3, {6, 4}),
                                         "<Image><Pixels SizeZ=\"3\"><TiffData IFD=\"0\" "
                                         "PlaneCount=\" -1\"/></Pixels></Image>")),
                     "TiffData PlaneCount=\" -1\" is no whole number below 2^64");
    // A second Pixels (an Image has one) changes nothing.
    expectPages(*openTiffSource(ome("twice.ome.tif", Pages(4, {6, 4}),
                                    "<Image><Pixels SizeZ=\"4\"><TiffData/></Pixels><Pixels "
                                    "SizeZ=\"1\"/></Image>")),
                {6, 4, 4}, {0, 1, 2, 3});
    // UUIDs without names while the root gives none: where there are several, which is this
    // file's is not known.
    expectTiffRefused(
        ome("unnamed.ome.tif", Pages(1, {6, 4}),
            "<Image><Pixels SizeZ=\"1\" SizeC=\"2\"><TiffData IFD=\"0\" FirstC=\"0\"><UUID>"
            "urn:uuid:A</UUID></TiffData><TiffData IFD=\"0\" FirstC=\"1\"><UUID>urn:uuid:B</UUID>"
            "</TiffData></Pixels></Image>"),
        VolumeChoice{{}, 1, {}},
        "its OME-XML places plane z 0 of channel 1 and time point 0 under UUID urn:uuid:B, one of "
        "several UUIDs without file names while the root gives none");
    // A TiffData in another file without IFD and PlaneCount covers every plane from its own on
    // there (not as many as this file has pages), and as the later one decides: channel 1 is
    // pages 2 and 3 of the other file (planes 2 and 3 of XYZCT).
    writeTiffPages(path("other.ome.tif"), Pages(4, {6, 4}), 40);
    expectPages(*openTiffSource(
                    ome("open.ome.tif", Pages(2, {6, 4}),
                        "<Image><Pixels SizeZ=\"2\" SizeC=\"2\"><TiffData FirstC=\"1\" IFD=\"0\" "
                        "PlaneCount=\"2\"/><TiffData><UUID FileName=\"other.ome.tif\">urn:uuid:O"
                        "</UUID></TiffData></Pixels></Image>"),
                    VolumeChoice{{}, 1, {}}),
                {6, 4, 2}, {42, 43});
    // A TIFF that says nothing of channels holds one; a folder's files are its slices.
    writeTiffPages(path("plain.tif"), Pages(2, {6, 4}));
    expectPages(*openTiffSource(path("plain.tif"), VolumeChoice{{}, 0, {}}), {6, 4, 2}, {0, 1});
    expectTiffRefused(path("plain.tif"), VolumeChoice{{}, 1, {}},
                      "plain.tif: the file holds 1 channel, so no channel 1");
    fs::create_directories(path("folder"));
    writeTiffPages(path("folder/s0.tif"), Pages(1, {6, 4}));
    expectTiffRefused(path("folder"), VolumeChoice{{}, 1, {}},
                      "is a folder of TIFF slices, one a file");
    expectError(
        [&] {
            openSourceFile(path("x.vdb"), "density", VolumeChoice{{}, 1, {}});
        },
        "x.vdb: is an OpenVDB file; series, channels and frames are chosen in TIFF, NIfTI and "
        "NRRD files only");
}

/// How writeSamplePages lays its pages out.
struct SampleLayout {
    bool separate = false;  ///< each sample in a plane of its own
    std::uint16_t compression = COMPRESSION_NONE;
    std::uint32_t rowsPerStrip = 1;
    std::uint32_t tile = 0;  ///< tiles of tile x tile, where not 0
    std::uint16_t bits = 16;
    std::string description;  ///< page 0's
    std::uint32_t first = 0;  ///< the pattern's first page
};

/// @p pages pages of w x h pixels of @p samples unsigned samples: sample s of page p holds the
/// pattern of slice (first + p) * samples + s, so that channel c's slices are c, samples + c, ...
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

TEST_F(SourceTest, TiffPixelsOfSeveralSamplesGiveAChannelEach)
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

    // OME-TIFF: SizeC counts samples, and the first Channel's SamplesPerPixel says how many a
    // plane holds (SizeC 6 of 3: two planes of RGB a z, XYZCT: z fastest).
    const std::string xmlns = "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\">";
    auto ome = [&](const std::string& name, std::uint32_t pages, std::uint32_t samples,
                   const std::string& pixels) {
        SampleLayout l;
        l.description =
            xmlns + "<Image><Pixels DimensionOrder=\"XYZCT\" " + pixels + "</Pixels></Image></OME>";
        writeSamplePages(path(name), 6, 4, pages, samples, l);
        return path(name);
    };
    const std::string six = ome("six.ome.tif", 4, 3,
                                "SizeZ=\"2\" SizeC=\"6\"><Channel SamplesPerPixel=\"3\"/>"
                                "<Channel SamplesPerPixel=\"3\"/><TiffData/>");
    auto c4 = openTiffSource(six, VolumeChoice{{}, 4, {}});
    expectPages(*c4, {6, 4, 2}, {7, 10});  // planes of channel 1 (pages 2, 3), sample 1
    EXPECT_EQ(c4->description(), "tiff " + six + " (channel 4 of 6)");
    expectTiffRefused(six, {},
                      "six.ome.tif: an OME-TIFF holds 6 channels; choose one with --channel (0 "
                      "to 5)");
    // Pages of RGB that the XML gives as channels of a sample each, or the other way round,
    // are refused: which sample is which channel is not known.
    expectTiffRefused(ome("grey-xml.ome.tif", 2, 3, "SizeZ=\"2\" SizeC=\"1\"><TiffData/>"),
                      VolumeChoice{{}, 0, {}},
                      "grey-xml.ome.tif page 0: holds 3 samples a pixel, where its OME-XML "
                      "(SamplesPerPixel, where it divides SizeC 1) gives 1");
    expectTiffRefused(ome("rgb-xml.ome.tif", 2, 1,
                          "SizeZ=\"2\" SizeC=\"3\"><Channel SamplesPerPixel=\"3\"/><TiffData/>"),
                      VolumeChoice{{}, 0, {}},
                      "rgb-xml.ome.tif page 0: holds 1 sample a pixel, where its OME-XML "
                      "(SamplesPerPixel, where it divides SizeC 3) gives 3");

    // Where the XML cannot be read the pages are the slices, and a channel is still a sample
    // of their pixels (a frame or series cannot be chosen).
    const std::string broken = ome("broken-rgb.ome.tif", 2, 3, "SizeZ=\"x2\"><TiffData/>");
    auto red = openTiffSource(broken, VolumeChoice{{}, 1, {}});
    expectPages(*red, {6, 4, 2}, {1, 4});
    expectOneWarning(*red, "broken-rgb.ome.tif: its OME-XML cannot be read");
    expectTiffRefused(broken, VolumeChoice{{}, 1, 0},
                      "so no series, channel or frame can be chosen in it (only a sample of its "
                      "pixels, --channel)");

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

/// An 8-bit page of @p w x @p h, compressed with @p compression, of raw strips (rows a strip, or
/// tiles of @p tile a side where not 0) of the bytes @p raw gives each: what a damaged file holds.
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

/// Sets entry @p index of tag @p tag (SHORT or LONG values) of the first directory of the
/// classic little-endian TIFF @p file to @p value: what a damaged file holds.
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

TEST_F(SourceTest, TiffUnitsLargerThanTheirStoredBytesAreRefused)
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

TEST_F(SourceTest, TiffSetsOfManyFilesAndHostileSampleCounts)
{
    using Pages = std::vector<std::pair<std::uint32_t, std::uint32_t>>;
    const std::string ns = "http://www.openmicroscopy.org/Schemas/OME/2016-06";
    // A set of a file a plane: each plane from its own file (pattern 100 + z).
    fs::create_directories(path("set"));
    std::string tiffData = "<TiffData IFD=\"0\" PlaneCount=\"1\"/>";
    for (int z = 1; z < 70; ++z) {
        const std::string name = "p" + std::to_string(z) + ".ome.tif";
        writeTiffPages(path("set/" + name), Pages(1, {6, 4}), std::size_t(100 + z));
        tiffData += "<TiffData IFD=\"0\" FirstZ=\"" + std::to_string(z) +
                    "\" PlaneCount=\"1\"><UUID FileName=\"" + name +
                    "\">urn:uuid:" + std::to_string(z) + "</UUID></TiffData>";
    }
    writeTiffPages(path("set/p0.ome.tif"), Pages(1, {6, 4}), 100, COMPRESSION_NONE, 1,
                   "<OME xmlns=\"" + ns + "\"><Image><Pixels SizeZ=\"70\">" + tiffData +
                       "</Pixels></Image></OME>");
    std::vector<std::size_t> pages(70);
    for (std::size_t z = 0; z < 70; ++z) pages[z] = 100 + z;
    auto set = openTiffSource(path("set/p0.ome.tif"));
    expectPages(*set, {6, 4, 70}, pages);
    // Where the process may open few files (here 100: 64 other files open at once), the least
    // recently read is closed, and opened again when read again.
    EXPECT_EQ(set->description(),
              "tiff " + path("set/p0.ome.tif") + " and 69 other files of its set");
    set.reset();
    {
        rlimit was{};
        ASSERT_EQ(getrlimit(RLIMIT_NOFILE, &was), 0);
        rlimit few = was;
        few.rlim_cur = 100;
        ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &few), 0);
        std::string e;
        try {
            expectPages(*openTiffSource(path("set/p0.ome.tif")), {6, 4, 70}, pages);
        } catch (const std::exception& x) {
            e = x.what();
        }
        ASSERT_EQ(setrlimit(RLIMIT_NOFILE, &was), 0);
        EXPECT_EQ(e, "");
    }
    // Opened through a link in another folder, the set is found beside the file linked to.
    fs::create_directories(path("links"));
    fs::create_symlink(path("set/p0.ome.tif"), path("links/p0.ome.tif"));
    expectPages(*openTiffSource(path("links/p0.ome.tif")), {6, 4, 70}, pages);
    // UUIDs are the same in either case (RFC 4122).
    writeTiffPages(path("set/u.ome.tif"), Pages(1, {6, 4}), 7, COMPRESSION_NONE, 1,
                   "<OME xmlns=\"" + ns + "\" UUID=\"URN:UUID:AB\"></OME>");
    writeTiffPages(path("set/uu.ome.tif"), Pages(1, {6, 4}), 0, COMPRESSION_NONE, 1,
                   "<OME xmlns=\"" + ns +
                       "\" UUID=\"urn:uuid:1\"><Image><Pixels SizeZ=\"2\"><TiffData IFD=\"0\"/>"
                       "<TiffData FirstZ=\"1\" IFD=\"0\"><UUID FileName=\"u.ome.tif\">urn:uuid:ab"
                       "</UUID></TiffData></Pixels></Image></OME>");
    expectPages(*openTiffSource(path("set/uu.ome.tif")), {6, 4, 2}, {0, 7});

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
    // Of RGB planes, FirstC counts channels of planes (SizeC 3 of SamplesPerPixel 3: one).
    SampleLayout rgb;
    rgb.description = "<OME xmlns=\"" + ns +
                      "\"><Image><Pixels SizeZ=\"1\" SizeC=\"3\"><Channel SamplesPerPixel=\"3\"/>"
                      "<TiffData IFD=\"0\" FirstC=\"1\"/></Pixels></Image></OME>";
    writeSamplePages(path("firstc.ome.tif"), 6, 4, 1, 3, rgb);
    expectTiffRefused(path("firstc.ome.tif"), VolumeChoice{{}, 0, {}},
                      "firstc.ome.tif: its OME-XML gives a TiffData FirstC 1 where SizeC is 3 of "
                      "planes of SamplesPerPixel 3, 1 channel of planes (expected planes counted "
                      "from 0)");
    // A folder of grey slices holds one channel: 0 may be named, as for a file.
    fs::create_directories(path("grey"));
    for (std::size_t z = 0; z < 2; ++z)
        writeTiffPages(path("grey/g" + std::to_string(z) + ".tif"), Pages(1, {6, 4}), z);
    expectPages(*openTiffSource(path("grey"), VolumeChoice{{}, 0, {}}), {6, 4, 2}, {0, 1});
}

/// A stack of 16-bit pages of w x h in tiles of @p tile x @p tile (the pattern, page after page);
/// the tiles at the right and bottom edges reach past the page, as TIFF's tiles do.
void writeTiledPages(const std::string& file, std::uint32_t w, std::uint32_t h, std::uint32_t pages,
                     std::uint32_t tile, std::uint16_t compression, std::uint32_t tileHeight = 0)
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

TEST_F(SourceTest, TiledTiffPagesReadWholeAndByRows)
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

TEST_F(SourceTest, TiffPagesReadRowsOfUncompressedPagesAndShortStrips)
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

TEST_F(SourceTest, VdbFogVolumesAndLevelSetsByName)
{
    openvdb::initialize();
    auto fog = openvdb::FloatGrid::create(0.0f);
    fog->setName("density");
    fog->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = fog->getAccessor();
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i) acc.setValue(openvdb::Coord(i - 2, j + 10, k), pattern(std::size_t(i), std::size_t(j), std::size_t(k)) + 1);
    auto ls = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(1.0f, openvdb::Vec3f(0), 0.25f);
    ls->setName("sphere");
    openvdb::io::File(path("g.vdb")).write({fog, ls});

    auto s = openVdbSource(path("g.vdb"), "density");
    ASSERT_EQ(s->dims(), (Dims{5, 4, 3}));
    Volume v = readWholeSource(*s);
    EXPECT_EQ(v.value(4, 3, 2), pattern(4, 3, 2) + 1);
    // Rows of slices, as a conversion in bands reads them, from the grid's bounding box.
    ASSERT_TRUE(s->readsRows());
    std::vector<float> rows(5 * 2 * 2);
    s->readRows(1, 2, 1, 3, rows.data());
    for (std::size_t k = 0; k < 2; ++k)
        for (std::size_t j = 0; j < 2; ++j)
            for (std::size_t i = 0; i < 5; ++i)
                EXPECT_EQ(rows[(k * 2 + j) * 5 + i], pattern(i, j + 1, k + 1) + 1) << i << j << k;
    auto sphere = openVdbSource(path("g.vdb"), "sphere");
    Volume sv = readWholeSource(*sphere);
    Dims sd = sphere->dims();
    EXPECT_LT(sv.value(sd.x / 2, sd.y / 2, sd.z / 2), 0.0f) << "inside the level set is negative";
    EXPECT_NEAR(sphere->spacing()[0], 0.25, 1e-9);
    // A rotated, scaled, moved grid: its axes, spacing and the active box's world corner.
    auto turned = fog->deepCopy();
    turned->setName("turned");
    auto xform = openvdb::math::Transform::createLinearTransform(0.5);
    xform->postRotate(M_PI / 2, openvdb::math::Z_AXIS);  // index x to world +y, index y to world -x
    xform->postTranslate(openvdb::Vec3d(1, 2, 3));
    turned->setTransform(xform);
    openvdb::io::File(path("t.vdb")).write({turned});
    auto t = openVdbSource(path("t.vdb"), "turned");
    const std::array<double, 9> axes{0, -1, 0, 1, 0, 0, 0, 0, 1};
    for (int i = 0; i < 9; ++i)
        EXPECT_NEAR(t->orientation().axes[std::size_t(i)], axes[std::size_t(i)], 1e-9) << i;
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(t->spacing()[std::size_t(a)], 0.5, 1e-9);
    // The box starts at index (-2, 10, 0): world = R * 0.5 * index + (1, 2, 3) = (1 - 5, 2 - 1, 3).
    EXPECT_NEAR(t->orientation().origin[0], -4, 1e-9);
    EXPECT_NEAR(t->orientation().origin[1], 1, 1e-9);
    EXPECT_NEAR(t->orientation().origin[2], 3, 1e-9);
    expectError([&] { openVdbSource(path("g.vdb"), "temperature"); },
                "no grid named 'temperature' (the file has: density, sphere)");
}

TEST_F(SourceTest, DoubleGridsKeepTheirTilesAndInactiveValues)
{
    // A double fog volume whose 16^3 block is stored as active tiles (0.1, which float rounds),
    // and a double level set, whose inside is inactive values of minus the background.
    openvdb::initialize();
    auto fog = openvdb::DoubleGrid::create(0.0);
    fog->setName("fog");
    fog->tree().fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(15)), 0.1, true);
    fog->tree().setValue(openvdb::Coord(20, 3, 3), 2.5);
    ASSERT_GT(fog->tree().activeTileCount(), 0u) << "the block is tiles, not leaves";
    auto ls =
        openvdb::tools::createLevelSetSphere<openvdb::DoubleGrid>(1.0, openvdb::Vec3d(0), 0.25);
    ls->setName("ls");
    openvdb::io::File(path("d.vdb")).write({fog, ls});
    auto s = openVdbSource(path("d.vdb"), "fog");
    ASSERT_EQ(s->dims(), (Dims{21, 16, 16}));
    Volume v = readWholeSource(*s);
    for (std::size_t k = 0; k < 16; ++k)
        for (std::size_t j = 0; j < 16; ++j)
            for (std::size_t i = 0; i < 16; ++i)
                ASSERT_EQ(float(v.value(i, j, k)), 0.1f) << i << j << k;
    EXPECT_EQ(v.value(20, 3, 3), 2.5);
    EXPECT_EQ(v.value(18, 3, 3), 0.0);
    EXPECT_EQ(s->loss().inexactVoxels, 16u * 16u * 16u) << "each voxel of the tiles, once";
    EXPECT_NEAR(s->loss().maxError, std::fabs(double(0.1f) - 0.1), 1e-18);
    auto sphere = openVdbSource(path("d.vdb"), "ls");
    Volume sv = readWholeSource(*sphere);
    const Dims sd = sphere->dims();
    EXPECT_NEAR(sv.value(sd.x / 2, sd.y / 2, sd.z / 2), -3 * 0.25, 1e-6)
        << "the inside keeps minus the background";
}

TEST_F(SourceTest, AVdbFileThatCrashesOpenVdbsReaderIsAnError)
{
    // A half-float level set with one byte amid its leaf masks off by 11: OpenVDB 10's reader
    // then writes past a heap block while it reads the grid, and glibc aborts the process
    // ("malloc(): corrupted top size"). Read in this process it would end the test run; the
    // source reads it in a child process first and reports the file as damaged.
    if (openvdb::OPENVDB_LIBRARY_MAJOR_VERSION != 10)
        GTEST_SKIP() << "the damaged byte is found for OpenVDB 10's file layout (Debian 12)";
    openvdb::initialize();
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(1.0f, openvdb::Vec3f(0),
                                                                      0.0588235f, 3.0f);
    g->setName("sphere");
    g->setSaveFloatAsHalf(true);
    openvdb::io::File(path("good.vdb")).write({g});
    std::vector<char> bytes;
    {
        std::ifstream in(path("good.vdb"), std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    ASSERT_GT(bytes.size(), 78500u);
    bytes[78500] = char(bytes[78500] + 11);
    std::ofstream(path("bad.vdb"), std::ios::binary)
        .write(bytes.data(), std::streamsize(bytes.size()));
    EXPECT_GT(openVdbSource(path("good.vdb"), "sphere")->dims().x, 30u);
    const std::string e = errorOf([&] { openVdbSource(path("bad.vdb"), "sphere"); });
    EXPECT_NE(e.find(path("bad.vdb") + ": grid 'sphere' crashes OpenVDB's reader"),
              std::string::npos)
        << e;
    // An error longer than a pipe holds (64 KiB) comes back whole: the file's 1500 grid names.
    openvdb::GridPtrVec many;
    for (int i = 0; i < 1500; ++i) {
        many.push_back(openvdb::FloatGrid::create());
        many.back()->setName("a_grid_whose_name_is_long_enough_to_fill_pipes_" + std::to_string(i));
    }
    openvdb::io::File(path("many.vdb")).write(many);
    const std::string names = errorOf([&] { openVdbSource(path("many.vdb"), "nope"); });
    EXPECT_GT(names.size(), 65536u);
    EXPECT_NE(names.find("no grid named 'nope'"), std::string::npos) << names.substr(0, 200);
    EXPECT_NE(names.find("pipes_1499"), std::string::npos);
    EXPECT_EQ(names.back(), ')') << names.substr(names.size() - 200);
    // An interrupt ends the trial read at once, whatever it is doing.
    interruptRequested().store(true);
    EXPECT_THROW(openVdbSource(path("good.vdb"), "sphere"), Interrupted);
    clearInterrupt();
}

TEST_F(SourceTest, DebianPackagedVolumesWhereInstalled)
{
    // shared/DATA.md: MRI templates from mricron-data, the VolPack head from libvolpack1-dev
    // (tools/setup.sh installs both). Each converts to a store that reads back bit-exactly.
    const std::string colin = "/usr/share/mricron/templates/ch2.nii.gz";
    const std::string macaque = "/usr/share/mricron/templates/inia19-t1-brain.nii.gz";
    const std::string head = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";
    if (!fs::exists(colin) || !fs::exists(head)) GTEST_SKIP() << "mricron-data or libvolpack1-dev is not installed";
    struct Case {
        std::string file;
        Dims dims;
        ValueType type;
    };
    for (const Case& c : {Case{colin, {181, 217, 181}, ValueType::U8}, Case{macaque, {168, 206, 128}, ValueType::F32}}) {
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
                        std::size_t x = r.coord[0] * b + i, y = r.coord[1] * b + j, z = r.coord[2] * b + k;
                        if (x >= c.dims.x || y >= c.dims.y || z >= c.dims.z) continue;
                        float want = float(whole.value(x, y, z)), got = d.values[(std::size_t(k + a) * e + (j + a)) * e + (i + a)];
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
