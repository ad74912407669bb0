// SPDX-License-Identifier: MIT
// What a TIFF stack's file names and descriptions say of it, apart from libtiff: the order of a
// folder's slices by the numbers in their names, ImageJ's description, and OME-TIFF's OME-XML
// (read with expat). The TIFF source (tiff_source.cpp) decides what to take from them.
#pragma once

#include "bricking/slice_source.h"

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

/// One <TiffData> of an image: PlaneCount pages from page IFD hold the image's planes from
/// (FirstZ, FirstC, FirstT) on, in its DimensionOrder.
struct OmeTiffData {
    std::uint64_t ifd = 0, firstZ = 0, firstC = 0, firstT = 0;
    bool ifdGiven = false;
    bool countGiven = false;
    std::uint64_t planeCount = 0;  ///< where countGiven
    std::string otherFile;         ///< the file (or UUID) its pages are in, where not this one
};

/// One <Image> of an OME-XML document: a series.
struct OmeImage {
    std::uint64_t sizeZ = 1, sizeC = 1, sizeT = 1;
    std::string order = "XYZCT";                        ///< DimensionOrder, first fastest
    std::array<std::string, 3> physical;                ///< PhysicalSizeX/Y/Z ("": absent)
    std::array<std::string, 3> unit{"µm", "µm", "µm"};  ///< their units (OME's default: µm)
    std::vector<OmeTiffData> tiffData;
};

/// What an OME-TIFF's OME-XML (the first page's ImageDescription) says of its planes.
struct OmeInfo {
    bool ome = false;              ///< the root element is OME's <OME>
    std::vector<OmeImage> images;  ///< the series, in the document's order
    std::string binaryOnly;        ///< the metadata file a <BinaryOnly> stub names
    std::string error;             ///< what was malformed ("" where all was read)
};

/// Reads the root <OME>, its <Image>s' <Pixels> and their <TiffData>, and <BinaryOnly>, by
/// their place in the tree and OME's namespace (elements of others, as in annotations, are
/// passed over). A <TiffData>'s <UUID> names this file where it is the root's UUID, or, without
/// one, where every <UUID> names one file (a file renamed keeps its old name inside, and
/// Bio-Formats reads it as itself). @p fileName: this file's name.
OmeInfo parseOme(const char* xml, const std::string& fileName);

/// The pages of planes z = 0 .. SizeZ-1 of channel @p c and time point @p t of image @p image
/// of @p info, in a file of @p pages pages: by the image's TiffData (the first that covers a
/// plane decides; without PlaneCount, one page where IFD is given, else all that follow, as
/// OME's schema says), or, for an image without TiffData, its planes one a page, after those
/// of the images before it. @throw FormatError (what is wrong, without the file) naming a plane
/// that no TiffData places, one placed beyond the file's pages or in another file, and a
/// DimensionOrder other than XY and Z, C and T in some order.
std::vector<std::uint64_t> omePlanePages(const OmeInfo& info, std::size_t image, std::uint64_t c,
                                         std::uint64_t t, std::uint64_t pages);

/// Metres per OME length unit (OME's UnitsLength); 0 for the others (pixel, reference frame).
double metresPer(const std::string& unit);

}  // namespace brickcast::detail
