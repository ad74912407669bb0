// SPDX-License-Identifier: MIT
// The NIfTI reader (nifti2) on small files written here: NIfTI-1 and -2, single files and pairs,
// plain and gzipped, time points and vector components, spacing and orientation from pixdim, the
// sform and the qform, scaling, and the headers the library reads or refuses.
#include "sources/slice_source.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"
#include "testing/source_checks.h"
#include "testing/source_files.h"

#include <nifti2_io.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <memory>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

using testing::errorOf;
using testing::expectError;
using testing::expectOneWarning;
using testing::expectPattern;
using testing::fileBytes;
using testing::pattern;
using testing::writeGzip;
using testing::writeNifti;

/// An sform of scanner coordinates: @p rows are srow_x, srow_y and srow_z.
void setSform(nifti_1_header& h, const float (&rows)[3][4])
{
    h.sform_code = NIFTI_XFORM_SCANNER_ANAT;
    std::memcpy(h.srow_x, rows[0], sizeof rows[0]);
    std::memcpy(h.srow_y, rows[1], sizeof rows[1]);
    std::memcpy(h.srow_z, rows[2], sizeof rows[2]);
}

class NiftiSource : public testing::ScratchDirTest {
protected:
    /// The size of the files patched() writes.
    static constexpr Dims kDims{7, 6, 5};

    /// A file @p name of writeNifti's int16 pattern whose header (and bytes) @p edit changes.
    template <class Edit>
    void patched(const std::string& name, Edit edit)
    {
        writeNifti(path(name), kDims, DT_INT16);
        std::fstream f(path(name), std::ios::in | std::ios::out | std::ios::binary);
        std::vector<char> bytes((std::istreambuf_iterator<char>(f)),
                                std::istreambuf_iterator<char>());
        nifti_1_header h;
        std::memcpy(&h, bytes.data(), sizeof h);
        edit(h, bytes);
        std::memcpy(bytes.data(), &h, sizeof h);
        f.seekp(0);
        f.write(bytes.data(), std::streamsize(bytes.size()));
    }

    /// The file scaled by @p slope, read whole: @p each(exact scaled value, value read) per voxel.
    template <class Each>
    std::unique_ptr<SliceSource> readScaled(const char* file, float slope, Each each)
    {
        const Dims d = kDims;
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
    }
};

TEST_F(NiftiSource, VoxOffsetInsideTheHeaderIsRefused)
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

TEST_F(NiftiSource, TimePointsAndVectorComponentsAreChosen)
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

TEST_F(NiftiSource, PlainAndGzipped)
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
    writeNifti(path("c.nii"), d, DT_COMPLEX64);
    std::string e = errorOf([&] { openNiftiSource(path("c.nii")); });
    EXPECT_NE(e.find("unsupported NIfTI datatype 32 (COMPLEX64"), std::string::npos) << e;
}

TEST_F(NiftiSource, TakesTheSpacingFromPixdimAndTheAxesFromTheSform)
{
    Dims d{7, 6, 5};
    nifti_set_debug_level(0);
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
}

TEST_F(NiftiSource, NamesWhereTruncatedOrCorruptDataEnd)
{
    Dims d{7, 6, 5};
    nifti_set_debug_level(0);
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
    std::string e = errorOf([&] {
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
}

TEST_F(NiftiSource, FindsItsImageFileAsTheLibraryFindsIt)
{
    Dims d{7, 6, 5};
    nifti_set_debug_level(0);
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
}

TEST_F(NiftiSource, OpensWhatTheLibraryReads)
{
    Dims d{7, 6, 5};
    nifti_set_debug_level(0);
    // Files nifti_image_read reads must still open: a big-endian header and data (swapped here with
    // the library's own nifti_swap_as_nifti1), a size of 0 (the library's 1) and a bitpix that
    // disagrees with the datatype (the library goes by the datatype).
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
}

TEST_F(NiftiSource, TakesVoxelSizesOfNanAndZeroAsOne)
{
    nifti_set_debug_level(0);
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
}

TEST_F(NiftiSource, CompletesTheAxesOfItsSformAndQform)
{
    nifti_set_debug_level(0);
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
    std::vector<SourceWarning> w = sform0->warnings();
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
}

TEST_F(NiftiSource, ReadsTwoDimensionalImages)
{
    nifti_set_debug_level(0);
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
}

TEST_F(NiftiSource, RefusesWhatTheLibraryRefuses)
{
    Dims d{7, 6, 5};
    nifti_set_debug_level(0);
    // The library refuses a first size of 0 (with a message of its own on stderr): so does the
    // reader, naming the field, and the library prints nothing.
    patched("dim1.nii", [](nifti_1_header& h, std::vector<char>&) { h.dim[1] = 0; });
    ::testing::internal::CaptureStderr();
    std::string e = errorOf([&] { openNiftiSource(path("dim1.nii")); });
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
    EXPECT_NE(e.find("dim1.nii: dim[1] is 0 (expected a size of at least 1)"), std::string::npos)
        << e;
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
    EXPECT_NE(errorOf([&] {
                  openNiftiSource(path("junk.nii"));
              }).find("junk.nii: not a readable NIfTI file"),
              std::string::npos);
}

TEST_F(NiftiSource, ScalesInDoubleAndCountsWhatItRounds)
{
    nifti_set_debug_level(0);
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
}

}  // namespace
}  // namespace brickcast
