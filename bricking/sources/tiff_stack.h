// SPDX-License-Identifier: MIT
// What a TIFF stack's file names and descriptions say of it, apart from libtiff: the order of a
// folder's slices by the numbers in their names, ImageJ's description, and OME-TIFF's OME-XML
// (read with expat). The TIFF source (tiff_source.h) decides what to take from them.
#pragma once

#include "sources/slice_source.h"

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace brickcast::detail {

/// @p s in lower case (ASCII letters).
std::string lowered(std::string s);

/// The slices of folder @p folder (file names @p files) in their order, as paths. Names of one
/// pattern (the same text around the last run of digits before the extension, letters compared
/// without case) are ordered by that number, so that slice9 comes before slice010, and two names
/// of one number are an error; numbers that skip are reported in @p warnings (a slice left out
/// moves every later one). Other names are ordered as versions are (strverscmp: slice2 before
/// slice10), letters compared without case. @throw FormatError naming two files of one number.
std::vector<std::string> orderSlices(const std::string& folder,
                                     const std::vector<std::string>& files,
                                     std::vector<SourceWarning>& warnings);

/// Whether @p text is a number and nothing else (strtod's syntax), then in @p value.
bool wholeTextNumber(const std::string& text, double& value);

/// The key=value lines of an ImageJ description ("ImageJ=1.54f\nimages=120\n..."), values
/// trimmed of white space (a description written with CR LF line ends); empty for any other.
std::map<std::string, std::string> imageJFields(const char* text);

/// OME's XML namespaces (one a schema version) all begin so.
extern const char* const kOmeNamespace;

/// The planes of an OME-TIFF a reader wants (numbers from 0): parseOme keeps what places them,
/// and of the other series no more than their count. A channel counts samples, as SizeC does:
/// channel c of planes of SamplesPerPixel s is sample c % s of the planes of channel c / s.
struct OmeChoice {
    std::size_t series = 0;
    std::uint64_t channel = 0, timePoint = 0;
    std::uint64_t pages = 0;  ///< the file's (a TiffData without IFD or PlaneCount covers them)
};

/// The chosen planes one <TiffData> places: z planes zFirst to zLast on pages page,
/// page + step, ... of this file or of another.
struct OmeRun {
    std::uint64_t zFirst = 0, zLast = 0, page = 0, step = 1;
    bool none = false;    ///< it places no chosen plane (zFirst, zLast mean nothing)
    bool beyond = false;  ///< its pages would pass 2^64
    std::string file;     ///< the other file (its name, or its UUID) they are in; "" for this one
    std::string fileName, uuid;  ///< of that file, as its <UUID> gives them ("" where not given)
    std::string unsure;   ///< a UUID of a set whose root gives none: which file is not known
    // While parsing: a run without IFD and PlaneCount reaches to the last plane, but in this
    // file no further than its pages (zLastHere; hereNone where that leaves no chosen plane).
    bool openEnded = false, hereNone = false, byName = false;
    std::uint64_t zLastHere = 0;
};

/// The chosen <Image> (series), as its <Pixels> describe it.
struct OmeImage {
    std::uint64_t sizeX = 0, sizeY = 0;  ///< as given (0 where not)
    std::uint64_t sizeZ = 1, sizeT = 1;
    std::uint64_t sizeC =
        1;  ///< channels of planes: SizeC over the first Channel's SamplesPerPixel
    std::uint64_t samplesPerPixel = 1;  ///< where that divides SizeC (an RGB plane holds three)
    std::uint64_t sample = 0;           ///< the chosen channel's sample in a pixel of its planes
    std::string order = "XYZCT";        ///< DimensionOrder, first fastest
    std::array<std::string, 3> physical;                ///< PhysicalSizeX/Y/Z ("": absent)
    std::array<std::string, 3> unit{"µm", "µm", "µm"};  ///< their units (OME's default: µm)
    bool hasTiffData = false;
    std::vector<OmeRun> runs;  ///< in the document's order; where several place a plane, the last
    bool tooManyRuns = false;  ///< more TiffData placed chosen planes than runs can keep
    std::uint64_t planeBase = 0, zStride = 1;    ///< the chosen planes: planeBase + z * zStride
    std::array<std::uint64_t, 3> planeStride{};  ///< of z, c and t in the planes' order
    std::uint64_t planes = 0;                    ///< SizeZ x SizeC x SizeT (0: not placed)
    std::string invalid;  ///< why the planes cannot be placed ("" where they can)
};

/// What an OME-TIFF's OME-XML (the first page's ImageDescription) says of the chosen planes.
struct OmeInfo {
    bool ome = false;        ///< the root element is OME's <OME>
    std::size_t images = 0;  ///< <Image> elements: series
    OmeImage image;          ///< the chosen series (where images > its number)
    std::string binaryOnly;  ///< the metadata file a <BinaryOnly> stub names
    std::string error;       ///< what was malformed ("" where all was read)
};

/// Reads the root <OME>, the chosen <Image>'s <Pixels>, <Channel> and <TiffData>, and
/// <BinaryOnly>, by their place in the tree and OME's namespace (elements of others, as in
/// annotations, are passed over), in memory that grows with the file's pages, not with the XML.
/// A <TiffData> places PlaneCount planes from (FirstZ, FirstC, FirstT) on, in DimensionOrder,
/// on the pages from IFD on; without PlaneCount, one where IFD is given, else all the pages (as
/// OME's schema says). Its <UUID> names another file where it is not the root's UUID, or,
/// without one, where the UUIDs name more than one file, or another and this one (a TiffData
/// without UUID is this file's; a file renamed keeps its old name inside, and Bio-Formats reads
/// it as itself). @p fileName: this file's name.
OmeInfo parseOme(const char* xml, const std::string& fileName, const OmeChoice& choice = {});

/// Where the chosen planes lie: a page of this file, or of another file of a multi-file set.
struct OmePlanes {
    std::vector<std::uint64_t> pages;  ///< of planes z = 0 .. SizeZ-1, each in its file
    std::vector<std::uint32_t> file;   ///< of each plane: 0 this file, k others[k - 1]
    struct Other {
        std::string name;  ///< its FileName, beside this file
        std::string uuid;  ///< the UUID the TiffData give it ("" where none)
    };
    std::vector<Other> others;
};

/// The pages of planes z = 0 .. SizeZ-1 of the chosen channel and time point of @p info's image:
/// for each, the last TiffData that places it decides (as Bio-Formats and tifffile read them);
/// an image without TiffData, the only one of its file, has its planes a page each. A plane in
/// another file is on a page of that file, named by its FileName (pages checked where it is
/// read).
/// @throw FormatError (what is wrong, without the file) naming a plane that no TiffData places,
/// one placed beyond the file's pages or in another file known by its UUID alone, a TiffData's
/// First beyond its size, a DimensionOrder other than XY and Z, C and T in some order, and a
/// series without TiffData among several.
OmePlanes omePlanePages(const OmeInfo& info, const OmeChoice& choice);

/// The root UUID of the OME-XML @p xml ("" where it gives none or is no OME-XML).
std::string omeRootUuid(const char* xml);

/// Metres per OME length unit (OME's UnitsLength); 0 for the others (pixel, reference frame).
double metresPer(const std::string& unit);

}  // namespace brickcast::detail
