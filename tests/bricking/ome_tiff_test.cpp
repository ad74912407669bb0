// SPDX-License-Identifier: MIT
// OME-TIFF files and sets of files written here: the voxel size their OME-XML gives, the planes
// its TiffData place on pages (of this file or the others of its set), the series, channel and
// time point chosen, samples of RGB planes as channels, and XML that cannot be used.
// The planes chosen: VolumeChoice{series, channel, frame}, {} for one not given.
#include "sources/slice_source.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"
#include "testing/source_checks.h"
#include "testing/source_files.h"
#include "testing/tiff_writer.h"

#include <tiffio.h>

#include <sys/resource.h>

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
using testing::expectTiffRefused;
using testing::SampleLayout;
using testing::writeSamplePages;
using testing::writeTiffPages;

using Pages = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

/// The namespace of OME-XML, and the root element of a document of it, open.
const std::string kOmeNamespace = "http://www.openmicroscopy.org/Schemas/OME/2016-06";
const std::string kOmeRoot = "<OME xmlns=\"" + kOmeNamespace + "\">";

/// The OME-XML Bio-Formats and tifffile write, cut to what matters here.
std::string omeXml(const std::string& pixels, const std::string& inside = {},
                   const std::string& after = {})
{
    return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<OME "
           "xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image ID=\"Image:0\">"
           "<Pixels ID=\"Pixels:0\" DimensionOrder=\"XYZCT\" Type=\"uint16\" SizeX=\"6\" "
           "SizeY=\"4\" " +
           pixels + "><Channel ID=\"Channel:0:0\" SamplesPerPixel=\"1\"/>" + inside +
           "</Pixels></Image>" + after + "</OME>";
}

class OmeTiff : public testing::ScratchDirTest {
protected:
    /// Three pages of 6x4 at 72 dpi (a print size, not the voxel's), described by @p xml.
    std::string writeOmeXml(const std::string& name, const std::string& xml)
    {
        writeTiffPages(path(name), Pages(3, {6, 4}), 0, COMPRESSION_NONE, 1, xml, 72, 72);
        return path(name);
    }
    /// @p pages described by the OME-XML root holding @p xml.
    std::string writeOme(const std::string& name, const Pages& pages, const std::string& xml)
    {
        writeTiffPages(path(name), pages, 0, COMPRESSION_NONE, 1, kOmeRoot + xml + "</OME>");
        return path(name);
    }
    /// @p pages pages of 6x4 pixels of @p samples samples (writeSamplePages), described by an
    /// Image whose Pixels, of DimensionOrder XYZCT, hold @p pixels.
    std::string writeOmeSamples(const std::string& name, std::uint32_t pages, std::uint32_t samples,
                                const std::string& pixels)
    {
        SampleLayout l;
        l.description = kOmeRoot + "<Image><Pixels DimensionOrder=\"XYZCT\" " + pixels +
                        "</Pixels></Image></OME>";
        writeSamplePages(path(name), 6, 4, pages, samples, l);
        return path(name);
    }
};

TEST_F(OmeTiff, GivesItsVoxelSize)
{
    const Dims d{6, 4, 3};
    const std::string own =
        "<TiffData IFD=\"0\" PlaneCount=\"3\"><UUID FileName=\"a.ome.tif\">urn:uuid:1</UUID>"
        "</TiffData>";
    auto a = openTiffSource(
        writeOmeXml("a.ome.tif", omeXml("SizeZ=\"3\" SizeC=\"1\" SizeT=\"1\" "
                                        "PhysicalSizeX=\"0.5\" PhysicalSizeY=\"0.5\" "
                                        "PhysicalSizeZ=\"2\"",
                                        own)));
    EXPECT_EQ(a->spacing(), (std::array<double, 3>{0.5, 0.5, 2})) << "µm, OME's default unit";
    EXPECT_TRUE(a->warnings().empty());
    expectPattern(*a, d);
    // Units that differ are brought to the first one's; a prefixed namespace reads the same.
    auto units = openTiffSource(writeOmeXml(
        "units.ome.tif",
        "<ome:OME xmlns:ome=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><ome:Image>"
        "<ome:Pixels SizeZ=\"3\" PhysicalSizeX=\"500\" PhysicalSizeXUnit=\"nm\" "
        "PhysicalSizeY=\"0.5\" PhysicalSizeYUnit=\"\u00b5m\" PhysicalSizeZ=\"0.002\" "
        "PhysicalSizeZUnit=\"mm\"/></ome:Image></ome:OME>"));
    EXPECT_NEAR(units->spacing()[0], 500, 1e-9);
    EXPECT_NEAR(units->spacing()[1], 500, 1e-9);
    EXPECT_NEAR(units->spacing()[2], 2000, 1e-9);
    // A size in no length unit is said, and that axis keeps spacing 1.
    auto pixel = openTiffSource(writeOmeXml(
        "pixel.ome.tif", omeXml("SizeZ=\"3\" PhysicalSizeX=\"0.5\" PhysicalSizeY=\"0.5\" "
                                "PhysicalSizeZ=\"3\" PhysicalSizeZUnit=\"pixel\"")));
    EXPECT_EQ(pixel->spacing(), (std::array<double, 3>{0.5, 0.5, 1}));
    ASSERT_EQ(pixel->warnings().size(), 1u);
    EXPECT_EQ(pixel->warnings()[0].text,
              path("pixel.ome.tif") +
                  ": its OME-XML gives PhysicalSizeZ 3 pixel (expected a "
                  "positive length in a unit of length); spacing 1 taken "
                  "along axis 2");
    // Elements of other namespaces (a vendor's annotation) are passed over; a prefixed root
    // reads as any other.
    auto annotated = openTiffSource(writeOmeXml(
        "annot.ome.tif",
        "<ome:OME\n xmlns:ome=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" "
        "xmlns:x=\"urn:vendor\"><ome:Image><ome:Pixels SizeZ=\"3\" PhysicalSizeZ=\"4\"/>"
        "</ome:Image><ome:StructuredAnnotations><ome:XMLAnnotation><ome:Value><x:Pixels "
        "SizeZ=\"7\"/></ome:Value></ome:XMLAnnotation></ome:StructuredAnnotations></ome:OME>"));
    EXPECT_EQ(annotated->spacing()[2], 4);
    // A size missing beside others, and a first unit that is no length, are said.
    auto noz = openTiffSource(writeOmeXml(
        "noz.ome.tif", omeXml("SizeZ=\"3\" PhysicalSizeX=\"0.1\" PhysicalSizeY=\"0.1\"")));
    EXPECT_EQ(noz->spacing(), (std::array<double, 3>{0.1, 0.1, 1}));
    ASSERT_EQ(noz->warnings().size(), 1u);
    EXPECT_NE(noz->warnings()[0].text.find("gives no PhysicalSizeZ; spacing 1 taken along axis 2"),
              std::string::npos);
    auto px =
        openTiffSource(writeOmeXml("px.ome.tif", omeXml("SizeZ=\"3\" PhysicalSizeX=\"0.5\" "
                                                        "PhysicalSizeXUnit=\"pixel\" "
                                                        "PhysicalSizeY=\"2\" PhysicalSizeZ=\"3\" "
                                                        "PhysicalSizeZUnit=\"ft\"")));
    EXPECT_EQ(px->spacing()[0], 1);
    EXPECT_EQ(px->spacing()[1], 2);
    EXPECT_NEAR(px->spacing()[2], 3 * 0.3048e6, 1e-3) << "feet in µm, the first unit of length";
    ASSERT_EQ(px->warnings().size(), 1u);
    // Units so far apart that the spacing leaves the doubles are said, not stored.
    auto apart =
        openTiffSource(writeOmeXml("apart.ome.tif", omeXml("SizeZ=\"3\" PhysicalSizeX=\"1\" "
                                                           "PhysicalSizeXUnit=\"ym\" "
                                                           "PhysicalSizeY=\"1e300\" "
                                                           "PhysicalSizeYUnit=\"Ym\" "
                                                           "PhysicalSizeZ=\"1\" "
                                                           "PhysicalSizeZUnit=\"ym\"")));
    EXPECT_EQ(apart->spacing(), (std::array<double, 3>{1, 1, 1}));
    expectOneWarning(*apart, "PhysicalSizeY 1e300 Ym, which is inf ym");
}

TEST_F(OmeTiff, RefusesPagesThatAreNotOneVolume)
{
    // Pages that are not the planes of one volume, in order, are refused.
    const std::pair<std::string, std::string> refused[] = {
        {omeXml("SizeZ=\"3\" SizeC=\"2\""),
         "an OME-TIFF holds 2 channels; choose one with --channel (0 to 1)"},
        {omeXml("SizeZ=\"3\"", "", "<Image ID=\"Image:1\"><Pixels SizeZ=\"3\"/></Image>"),
         "an OME-TIFF holds 2 series; choose one with --series (0 to 1)"},
        {omeXml("SizeZ=\"3\"",
                "<TiffData IFD=\"0\" PlaneCount=\"1\"><UUID FileName=\"bad.ome.tif\">urn:uuid:1"
                "</UUID></TiffData><TiffData IFD=\"1\" FirstZ=\"1\" PlaneCount=\"2\"><UUID "
                "FileName=\"b.ome.tif\">urn:uuid:2</UUID></TiffData>"),
         "its OME-XML puts planes in " + path("b.ome.tif") +
             ", which cannot be opened as a TIFF (no such file; expected the files of "
             "the set side by side)"},
        {omeXml("SizeZ=\"4\""), "its OME-XML gives SizeZ 4, but the file has 3 pages"},
        {omeXml("SizeZ=\"3\"", "<TiffData IFD=\"0\" FirstZ=\"2\" PlaneCount=\"1\"/>"),
         "its OME-XML places plane z 0 of channel 0 and time point 0 on no page"},
        {omeXml("SizeZ=\"3\"", "<TiffData IFD=\"1\" PlaneCount=\"3\"/>"),
         "its OME-XML places plane z 2 of channel 0 and time point 0 on page 3, but the file has "
         "3 pages"},
        {"<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image><Pixels "
         "SizeZ=\"3\" DimensionOrder=\"XYZZT\"/></Image></OME>",
         "its OME-XML gives DimensionOrder \"XYZZT\" (expected XY and then Z, C and T in some "
         "order)"},
        {omeXml("SizeZ=\"x3\""), "(expected"},
    };
    for (const auto& [xml, message] : refused) {
        SCOPED_TRACE(message);
        const std::string file = writeOmeXml("bad.ome.tif", xml);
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
}

TEST_F(OmeTiff, ReadsPagesOfAnotherSizeThanItsXmlGives)
{
    // Pages of another size than the XML's SizeX and SizeY hold the data: read at their size,
    // and said.
    writeTiffPages(path("sized.ome.tif"), {{7, 4}, {7, 4}, {7, 4}}, 0, COMPRESSION_NONE, 1,
                   omeXml("SizeZ=\"3\""));
    auto sized = openTiffSource(path("sized.ome.tif"));
    expectPattern(*sized, {7, 4, 3});
    expectOneWarning(*sized,
                     "sized.ome.tif page 0: is 7x4, but its OME-XML gives SizeX 6 and "
                     "SizeY 4; the pages' size is taken");
}

TEST_F(OmeTiff, KnowsItselfByItsUuidOrFileName)
{
    const Dims d{6, 4, 3};
    // A renamed file names itself by its old name, under the root's UUID: read as itself, as
    // Bio-Formats reads it; a UUID of another file, without a name, is another file.
    auto renamed = openTiffSource(writeOmeXml(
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
        auto self = openTiffSource(writeOmeXml(
            "self.ome.tif",
            "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\" UUID=\"urn:uuid:1\">"
            "<Image><Pixels SizeZ=\"3\"><TiffData PlaneCount=\"3\">" +
                uuid + "</TiffData></Pixels></Image></OME>"));
        EXPECT_TRUE(self->warnings().empty());
        expectPattern(*self, d);
    }
    std::string e = errorOf([&] {
        openTiffSource(writeOmeXml(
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
}

TEST_F(OmeTiff, TakesThePagesAsSlicesWhereItsXmlIsElsewhereOrBroken)
{
    const Dims d{6, 4, 3};
    // A BinaryOnly stub keeps its metadata in another file, which is not read.
    auto stub = openTiffSource(
        writeOmeXml("stub.ome.tif",
                    "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\">"
                    "<BinaryOnly MetadataFile=\"set.companion.ome\" UUID=\"urn:uuid:9\"/></OME>"));
    expectOneWarning(*stub,
                     "keeps its metadata in set.companion.ome (BinaryOnly), "
                     "which is not read; its pages are taken as the slices");
    // XML that does not parse is said, and the pages are taken as the slices.
    auto broken = openTiffSource(
        writeOmeXml("broken.ome.tif",
                    "<?xml version=\"1.0\"?><OME "
                    "xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\"><Image>"));
    expectOneWarning(*broken,
                     "broken.ome.tif: its OME-XML cannot be read (no "
                     "element found at line 1)");
    expectPattern(*broken, d);
}

TEST_F(OmeTiff, ChannelsAreReadInTheirDimensionOrder)
{
    // OME-TIFF: 2 channels of 3 planes, XYZCT (z fastest) without TiffData: a page a plane.
    const std::string zct =
        writeOme("zct.ome.tif", Pages(6, {6, 4}),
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
    expectPages(*openTiffSource(writeOme("czt.ome.tif", Pages(6, {6, 4}),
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
    const std::string each = writeOme("each.ome.tif", Pages(6, {6, 4}),
                                      "<Image><Pixels DimensionOrder=\"XYZCT\" SizeZ=\"3\" "
                                      "SizeC=\"2\">" +
                                          planes + "</Pixels></Image>");
    for (std::size_t c = 0; c < 2; ++c) {
        expectPages(*openTiffSource(each, VolumeChoice{{}, c, {}}), {6, 4, 3},
                    {pageOf[c][0], pageOf[c][1], pageOf[c][2]});
    }
}

TEST_F(OmeTiff, SeriesAreReadFromTheirOwnPages)
{
    // Two series, of other page sizes: each is read from its own pages, with its own voxel size.
    const std::string two = writeOme(
        "two.ome.tif", {{6, 4}, {6, 4}, {6, 4}, {5, 3}, {5, 3}},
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
    expectTiffRefused(writeOme("follow.ome.tif", {{6, 4}, {6, 4}, {6, 4}, {5, 3}, {5, 3}},
                               "<Image><Pixels SizeZ=\"3\"/></Image><Image><Pixels "
                               "SizeZ=\"2\"/></Image>"),
                      VolumeChoice{1, {}, {}},
                      "follow.ome.tif: its OME-XML gives series 1 of 2 no TiffData, so which "
                      "pages hold its planes is not known");
}

TEST_F(OmeTiff, ChannelsAreReadFromOtherFilesOfItsSet)
{
    // A channel in another file of a multi-file set (writeTiffPages: pattern 10 on): read from
    // there, by its FileName, beside this file.
    const std::string split = writeOme(
        "split.ome.tif", Pages(3, {6, 4}),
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
                   kOmeRoot + "</OME>");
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
    expectPages(
        *openTiffSource(
            writeOme("nouuid.ome.tif", Pages(2, {6, 4}),
                     "<Image><Pixels SizeZ=\"2\" SizeC=\"2\"><TiffData IFD=\"0\" FirstC=\"0\" "
                     "PlaneCount=\"2\"/><TiffData IFD=\"0\" FirstC=\"1\" PlaneCount=\"2\"><UUID "
                     "FileName=\"b.ome.tif\">urn:uuid:2</UUID></TiffData></Pixels></Image>"),
            VolumeChoice{{}, 1, {}}),
        {6, 4, 2}, {20, 21});
    // A FileName is a name beside the file, not a path.
    expectTiffRefused(
        writeOme(
            "path.ome.tif", Pages(2, {6, 4}),
            "<Image><Pixels SizeZ=\"3\"><TiffData IFD=\"0\" PlaneCount=\"2\"/><TiffData "
            "IFD=\"0\" FirstZ=\"2\"><UUID FileName=\"../b.ome.tif\">urn:uuid:2</UUID></TiffData>"
            "</Pixels></Image>"),
        {},
        "path.ome.tif: its OME-XML puts planes in \"../b.ome.tif\" (expected the name of a file "
        "beside it)");
    // A TiffData in another file without IFD and PlaneCount covers every plane from its own on
    // there (not as many as this file has pages), and as the later one decides: channel 1 is
    // pages 2 and 3 of the other file (planes 2 and 3 of XYZCT).
    writeTiffPages(path("other.ome.tif"), Pages(4, {6, 4}), 40);
    expectPages(
        *openTiffSource(
            writeOme("open.ome.tif", Pages(2, {6, 4}),
                     "<Image><Pixels SizeZ=\"2\" SizeC=\"2\"><TiffData FirstC=\"1\" IFD=\"0\" "
                     "PlaneCount=\"2\"/><TiffData><UUID FileName=\"other.ome.tif\">urn:uuid:O"
                     "</UUID></TiffData></Pixels></Image>"),
            VolumeChoice{{}, 1, {}}),
        {6, 4, 2}, {42, 43});
}

TEST_F(OmeTiff, TimePointsAndRunsOfPlanesAreChosen)
{
    // Time points, FirstT, and a DimensionOrder (XYZTC) in which t is not the slowest.
    const std::string times = writeOme(
        "times.ome.tif", Pages(4, {6, 4}),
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
    expectPages(
        *openTiffSource(
            writeOme("runs.ome.tif", Pages(6, {6, 4}),
                     "<Image><Pixels DimensionOrder=\"XYCZT\" SizeZ=\"3\" SizeC=\"2\">"
                     "<TiffData IFD=\"2\" FirstZ=\"1\" PlaneCount=\"4\"/><TiffData IFD=\"0\" "
                     "PlaneCount=\"2\"/></Pixels></Image>"),
            VolumeChoice{{}, 1, {}}),
        {6, 4, 3}, {1, 3, 5});
    // Without IFD or PlaneCount a TiffData takes the file's pages from its plane on; where
    // several place a plane, the last decides, as Bio-Formats and tifffile read them.
    expectPages(
        *openTiffSource(writeOme("all.ome.tif", Pages(6, {6, 4}),
                                 "<Image><Pixels SizeZ=\"3\" SizeC=\"2\"><TiffData/></Pixels>"
                                 "</Image>"),
                        VolumeChoice{{}, 1, {}}),
        {6, 4, 3}, {3, 4, 5});
    expectPages(
        *openTiffSource(writeOme("later.ome.tif", Pages(5, {6, 4}),
                                 "<Image><Pixels SizeZ=\"3\"><TiffData/><TiffData IFD=\"4\" "
                                 "FirstZ=\"2\" PlaneCount=\"1\"/></Pixels></Image>")),
        {6, 4, 3}, {0, 1, 4});
    // A First counted from 1 (FirstC 2 of 2 channels) is refused, not taken as another plane.
    expectTiffRefused(
        writeOme("onebased.ome.tif", Pages(2, {6, 4}),
                 "<Image><Pixels SizeZ=\"1\" SizeC=\"2\"><TiffData IFD=\"0\" FirstC=\"1\" "
                 "PlaneCount=\"1\"/><TiffData IFD=\"1\" FirstC=\"2\" PlaneCount=\"1\"/>"
                 "</Pixels></Image>"),
        VolumeChoice{{}, 1, {}},
        "onebased.ome.tif: its OME-XML gives a TiffData FirstC 2 where SizeC is 2 "
        "(expected planes counted from 0)");
    // An RGB plane holds three channels (SizeC 3, SamplesPerPixel 3), one a sample
    // (SamplesOfItsPlanesAreChannels reads them).
    expectTiffRefused(writeOme("rgb.ome.tif", Pages(2, {6, 4}),
                               "<Image><Pixels SizeZ=\"2\" SizeC=\"3\"><Channel "
                               "SamplesPerPixel=\"3\"/><TiffData/></Pixels></Image>"),
                      {},
                      "rgb.ome.tif: an OME-TIFF holds 3 channels; choose one with --channel (0 "
                      "to 2)");
}

TEST_F(OmeTiff, ZStacksSplitOverFilesAreReadFromBoth)
{
    // A z-stack split over files (as Micro-Manager splits at 4 GB): its planes from both.
    writeTiffPages(path("part_1.ome.tif"), Pages(2, {6, 4}), 30);
    const std::string part = writeOme(
        "part.ome.tif", Pages(2, {6, 4}),
        "<Image><Pixels SizeZ=\"4\"><TiffData IFD=\"0\" PlaneCount=\"2\"/><TiffData IFD=\"0\" "
        "FirstZ=\"2\" PlaneCount=\"2\"><UUID FileName=\"part_1.ome.tif\">urn:uuid:2</UUID>"
        "</TiffData></Pixels></Image>");
    expectPages(*openTiffSource(part), {6, 4, 4}, {0, 1, 30, 31});
    // A plane placed beyond the other file's pages is refused there.
    expectTiffRefused(
        writeOme(
            "part2.ome.tif", Pages(2, {6, 4}),
            "<Image><Pixels SizeZ=\"4\"><TiffData IFD=\"0\" PlaneCount=\"2\"/><TiffData IFD=\"1\" "
            "FirstZ=\"2\" PlaneCount=\"2\"><UUID FileName=\"part_1.ome.tif\">urn:uuid:2</UUID>"
            "</TiffData></Pixels></Image>"),
        {},
        "part_1.ome.tif page 2: is beyond its 2 pages (the OME-XML of " + path("part2.ome.tif") +
            " places a plane there)");
    // Beyond the file's pages, a stack must lie partly in other files, and within 2^20 planes
    // more (an absurd SizeZ is not allocated).
    expectTiffRefused(
        writeOme("huge.ome.tif", Pages(2, {6, 4}),
                 "<Image><Pixels SizeZ=\"100000000000\"><TiffData IFD=\"0\" PlaneCount=\"2\"/>"
                 "<TiffData IFD=\"0\" FirstZ=\"2\"><UUID "
                 "FileName=\"part_1.ome.tif\">urn:uuid:2</UUID></TiffData></Pixels></Image>"),
        {},
        "huge.ome.tif: its OME-XML gives SizeZ 100000000000, but the file has 2 pages and other "
        "files may hold 1048576 planes more");
}

TEST_F(OmeTiff, BoundsAndChecksWhatItsXmlGives)
{
    // The last of 100,000 series is chosen (of the others, only their count is kept).
    std::string many;
    for (int i = 0; i < 99999; ++i) many += "<Image/>";
    many += "<Image><Pixels><TiffData IFD=\"0\"/></Pixels></Image>";
    expectPages(*openTiffSource(writeOme("many.ome.tif", Pages(1, {6, 4}), many),
                                VolumeChoice{99999, {}, {}}),
                {6, 4, 1}, {0});
    // XML nested without end is refused as XML, and the pages taken as they are.
    std::string deep;
    for (int i = 0; i < 5000; ++i) deep += "<a>";
    auto nested = openTiffSource(writeOme("deep.ome.tif", Pages(1, {6, 4}), deep));
    expectOneWarning(*nested, "its OME-XML cannot be read (elements nested deeper than 4096)");
    // ... but a choice given where the XML cannot say which pages are which is refused.
    expectTiffRefused(path("deep.ome.tif"), VolumeChoice{{}, 0, {}},
                      "its OME-XML cannot be read (elements nested deeper than 4096), so no "
                      "series, channel or frame can be chosen in it");
    // Numbers may have white space around them (XML Schema's integers), nothing else.
    expectPages(*openTiffSource(writeOme("space.ome.tif", Pages(3, {6, 4}),
                                         "<Image><Pixels SizeZ=\" 3\"><TiffData IFD=\"0\" "
                                         "PlaneCount=\"3 \"/></Pixels></Image>")),
                {6, 4, 3}, {0, 1, 2});
    expectOneWarning(*openTiffSource(writeOme("minus.ome.tif", Pages(3, {6, 4}),
                                              "<Image><Pixels SizeZ=\"3\"><TiffData IFD=\"0\" "
                                              "PlaneCount=\" -1\"/></Pixels></Image>")),
                     "TiffData PlaneCount=\" -1\" is no whole number below 2^64");
    // A second Pixels (an Image has one) changes nothing.
    expectPages(*openTiffSource(writeOme("twice.ome.tif", Pages(4, {6, 4}),
                                         "<Image><Pixels SizeZ=\"4\"><TiffData/></Pixels><Pixels "
                                         "SizeZ=\"1\"/></Image>")),
                {6, 4, 4}, {0, 1, 2, 3});
    // UUIDs without names while the root gives none: where there are several, which is this
    // file's is not known.
    expectTiffRefused(
        writeOme(
            "unnamed.ome.tif", Pages(1, {6, 4}),
            "<Image><Pixels SizeZ=\"1\" SizeC=\"2\"><TiffData IFD=\"0\" FirstC=\"0\"><UUID>"
            "urn:uuid:A</UUID></TiffData><TiffData IFD=\"0\" FirstC=\"1\"><UUID>urn:uuid:B</UUID>"
            "</TiffData></Pixels></Image>"),
        VolumeChoice{{}, 1, {}},
        "its OME-XML places plane z 0 of channel 1 and time point 0 under UUID urn:uuid:B, one of "
        "several UUIDs without file names while the root gives none");
}

TEST_F(OmeTiff, SamplesOfItsPlanesAreChannels)
{
    // OME-TIFF: SizeC counts samples, and the first Channel's SamplesPerPixel says how many a
    // plane holds (SizeC 6 of 3: two planes of RGB a z, XYZCT: z fastest).
    const std::string six =
        writeOmeSamples("six.ome.tif", 4, 3,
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
    expectTiffRefused(
        writeOmeSamples("grey-xml.ome.tif", 2, 3, "SizeZ=\"2\" SizeC=\"1\"><TiffData/>"),
        VolumeChoice{{}, 0, {}},
        "grey-xml.ome.tif page 0: holds 3 samples a pixel, where its OME-XML "
        "(SamplesPerPixel, where it divides SizeC 1) gives 1");
    expectTiffRefused(
        writeOmeSamples("rgb-xml.ome.tif", 2, 1,
                        "SizeZ=\"2\" SizeC=\"3\"><Channel SamplesPerPixel=\"3\"/><TiffData/>"),
        VolumeChoice{{}, 0, {}},
        "rgb-xml.ome.tif page 0: holds 1 sample a pixel, where its OME-XML "
        "(SamplesPerPixel, where it divides SizeC 3) gives 3");

    // Where the XML cannot be read the pages are the slices, and a channel is still a sample
    // of their pixels (a frame or series cannot be chosen).
    const std::string broken =
        writeOmeSamples("broken-rgb.ome.tif", 2, 3, "SizeZ=\"x2\"><TiffData/>");
    auto red = openTiffSource(broken, VolumeChoice{{}, 1, {}});
    expectPages(*red, {6, 4, 2}, {1, 4});
    expectOneWarning(*red, "broken-rgb.ome.tif: its OME-XML cannot be read");
    expectTiffRefused(broken, VolumeChoice{{}, 1, 0},
                      "so no series, channel or frame can be chosen in it (only a sample of its "
                      "pixels, --channel)");
    // Of RGB planes, FirstC counts channels of planes (SizeC 3 of SamplesPerPixel 3: one).
    SampleLayout rgb;
    rgb.description = "<OME xmlns=\"" + kOmeNamespace +
                      "\"><Image><Pixels SizeZ=\"1\" SizeC=\"3\"><Channel SamplesPerPixel=\"3\"/>"
                      "<TiffData IFD=\"0\" FirstC=\"1\"/></Pixels></Image></OME>";
    writeSamplePages(path("firstc.ome.tif"), 6, 4, 1, 3, rgb);
    expectTiffRefused(path("firstc.ome.tif"), VolumeChoice{{}, 0, {}},
                      "firstc.ome.tif: its OME-XML gives a TiffData FirstC 1 where SizeC is 3 of "
                      "planes of SamplesPerPixel 3, 1 channel of planes (expected planes counted "
                      "from 0)");
}

TEST_F(OmeTiff, SetsOfManyFilesAreReadAFileAPlane)
{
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
                   "<OME xmlns=\"" + kOmeNamespace + "\"><Image><Pixels SizeZ=\"70\">" + tiffData +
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
                   "<OME xmlns=\"" + kOmeNamespace + "\" UUID=\"URN:UUID:AB\"></OME>");
    writeTiffPages(path("set/uu.ome.tif"), Pages(1, {6, 4}), 0, COMPRESSION_NONE, 1,
                   "<OME xmlns=\"" + kOmeNamespace +
                       "\" UUID=\"urn:uuid:1\"><Image><Pixels SizeZ=\"2\"><TiffData IFD=\"0\"/>"
                       "<TiffData FirstZ=\"1\" IFD=\"0\"><UUID FileName=\"u.ome.tif\">urn:uuid:ab"
                       "</UUID></TiffData></Pixels></Image></OME>");
    expectPages(*openTiffSource(path("set/uu.ome.tif")), {6, 4, 2}, {0, 7});
}

}  // namespace
}  // namespace brickcast
