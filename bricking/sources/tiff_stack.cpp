// SPDX-License-Identifier: MIT
// What a TIFF stack's file names and descriptions say of it (tiff_stack.h): the order of a
// folder's slices, ImageJ's description fields, and OME-XML read with expat.
#include "sources/tiff_stack.h"

#include "sources/source_common.h"

#include "core/error.h"

#include <expat.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <new>
#include <optional>
#include <set>
#include <sstream>
#include <string.h>  // strverscmp

namespace brickcast::detail {

std::string lowered(std::string s)
{
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

namespace {

/// A slice's file name split around the last run of digits before its extension: "CT_0042.tif"
/// is number 42 of pattern "ct_#" (the text without case; .tif and .tiff alike).
struct SliceName {
    std::string name, lower;  ///< lower: the name in lower case
    std::string pattern;      ///< the lower-case name with its number as a '#'
    bool numbered = false;
    std::uint64_t number = 0;
};

SliceName sliceName(const std::string& name)
{
    SliceName n{name, lowered(name), lowered(std::filesystem::path(name).stem().string())};
    const std::size_t end = n.pattern.find_last_of("0123456789");
    if (end == std::string::npos) return n;
    std::size_t begin = end;
    while (begin > 0 && std::isdigit(static_cast<unsigned char>(n.pattern[begin - 1]))) --begin;
    const std::string digits = n.pattern.substr(begin, end + 1 - begin);
    const std::size_t first = digits.find_first_not_of('0');
    if (first != std::string::npos && digits.size() - first > 18) return n;  // not a slice number
    n.numbered = true;
    n.number = first == std::string::npos ? 0 : std::stoull(digits.substr(first));
    n.pattern.replace(begin, end + 1 - begin, "#");
    return n;
}

}  // namespace

std::vector<std::string> orderSlices(const std::string& folder,
                                     const std::vector<std::string>& files,
                                     std::vector<SourceWarning>& warnings)
{
    std::vector<SliceName> names;
    for (const std::string& f : files) names.push_back(sliceName(f));
    const bool onePattern = std::all_of(names.begin(), names.end(), [&](const SliceName& n) {
        return n.numbered && n.pattern == names.front().pattern;
    });
    std::sort(names.begin(), names.end(), [&](const SliceName& a, const SliceName& b) {
        if (onePattern && a.number != b.number) return a.number < b.number;
        const int c = strverscmp(a.lower.c_str(), b.lower.c_str());
        return c != 0 ? c < 0 : strverscmp(a.name.c_str(), b.name.c_str()) < 0;
    });
    std::vector<std::string> ordered;
    for (const SliceName& n : names)
        ordered.push_back((std::filesystem::path(folder) / n.name).string());
    if (!onePattern || names.size() < 2) return ordered;
    std::vector<std::string> skips;
    std::uint64_t missing = 0, gaps = 0;
    std::set<std::uint64_t> steps;
    for (std::size_t i = 1; i < names.size(); ++i) {
        const SliceName &a = names[i - 1], &b = names[i];
        if (a.number == b.number)
            throw FormatError(folder + ": slices " + a.name + " and " + b.name +
                              " have the same number, " + std::to_string(a.number) +
                              " (expected one file a slice)");
        steps.insert(b.number - a.number);
        if (b.number - a.number == 1) continue;
        missing += b.number - a.number - 1;
        if (++gaps <= 4)
            skips.push_back(b.number - a.number == 2 ? std::to_string(a.number + 1)
                                                     : std::to_string(a.number + 1) + "-" +
                                                           std::to_string(b.number - 1));
    }
    if (steps.size() == 1 && *steps.begin() > 1)
        warnings.push_back(
            {folder + ": the slices are numbered in steps of " + std::to_string(*steps.begin()) +
                 " (" + names[0].name + ", " + names[1].name +
                 ", ...); they are stacked one z spacing apart, so where "
                 "slices were left out between them, give the z spacing with --spacing",
             true});
    else if (missing > 0) {
        std::string list;
        for (const std::string& n : skips) list += (list.empty() ? "" : ", ") + n;
        warnings.push_back({folder + ": " + std::to_string(missing) + " slice " +
                            (missing == 1 ? "number is" : "numbers are") + " missing between " +
                            names.front().name + " and " + names.back().name + " (" + list +
                            (gaps > skips.size() ? ", ..." : "") +
                            "); the slices are stacked as they are, so each one after a gap lies "
                            "nearer the first than its number says"});
    }
    return ordered;
}

bool wholeTextNumber(const std::string& text, double& value)
{
    char* end = nullptr;
    value = std::strtod(text.c_str(), &end);
    return end != text.c_str() && *end == '\0';
}

std::map<std::string, std::string> imageJFields(const char* text)
{
    std::map<std::string, std::string> field;
    if (!text || std::strncmp(text, "ImageJ=", 7) != 0) return field;
    std::istringstream lines(text);
    auto trim = [](std::string v) {
        const auto first = v.find_first_not_of(" \t\r");
        if (first == std::string::npos) return std::string();
        return v.substr(first, v.find_last_not_of(" \t\r") - first + 1);
    };
    for (std::string line; std::getline(lines, line);)
        if (const auto eq = line.find('='); eq != std::string::npos)
            field[trim(line.substr(0, eq))] = trim(line.substr(eq + 1));
    return field;
}

const char* const kOmeNamespace = "http://www.openmicroscopy.org/Schemas/OME/";

namespace {

/// The OME elements the reader looks at, by their place under the root.
enum class OmeNode { Other, Ome, Image, Pixels, Channel, TiffData, Uuid, BinaryOnly };

constexpr std::size_t kOmeDepth = 4096;  ///< elements nested deeper stop the parse
/// TiffData kept beyond twice the file's pages, for planes in the other files of a set
/// (Micro-Manager writes a TiffData a plane), and planes beyond the file's pages a set may hold.
constexpr std::uint64_t kOtherRuns = std::uint64_t(1) << 18, kOtherPlanes = std::uint64_t(1) << 20;

/// The name of an element of OME's namespace, of expat's "namespace|name" @p qualified (the
/// parsers are made with '|'); nullptr for other namespaces' elements and those of none.
const char* omeName(const char* qualified)
{
    const char* bar = std::strrchr(qualified, '|');
    return bar && std::strncmp(qualified, kOmeNamespace, std::strlen(kOmeNamespace)) == 0 ? bar + 1
                                                                                          : nullptr;
}

/// @p v without the white space around it.
std::string trimmed(const std::string& v)
{
    const auto first = v.find_first_not_of(" \t\r\n");
    return first == std::string::npos ? std::string()
                                      : v.substr(first, v.find_last_not_of(" \t\r\n") - first + 1);
}

/// The chosen planes' strides and base, once the image's sizes and its first Channel are known.
void placeChosen(OmeImage& im, const OmeChoice& choice)
{
    if (im.samplesPerPixel > 1 && im.sizeC % im.samplesPerPixel == 0)
        im.sizeC /= im.samplesPerPixel;
    else
        im.samplesPerPixel = 1;
    const std::string& order = im.order;
    std::array<std::uint64_t, 3> stride{};
    bool letters = order.size() == 5 && order.compare(0, 2, "XY") == 0;
    std::uint64_t planes = 1;
    bool overflow = false;
    for (std::size_t i = 2; letters && i < 5; ++i) {
        const std::size_t axis = std::string("ZCT").find(order[i]);
        if (axis == std::string::npos || stride[axis] != 0) {
            letters = false;
            break;
        }
        stride[axis] = planes;
        const std::uint64_t size = axis == 0 ? im.sizeZ : axis == 1 ? im.sizeC : im.sizeT;
        overflow = overflow || __builtin_mul_overflow(planes, size, &planes);
    }
    if (!letters)
        im.invalid = "its OME-XML gives DimensionOrder \"" + order +
                     "\" (expected XY and then Z, C and T in some order)";
    else if (im.sizeZ == 0 || im.sizeC == 0 || im.sizeT == 0)
        im.invalid = "its OME-XML gives SizeZ " + std::to_string(im.sizeZ) + ", SizeC " +
                     std::to_string(im.sizeC * im.samplesPerPixel) + " and SizeT " +
                     std::to_string(im.sizeT) + " (expected at least 1 each)";
    else if (overflow)
        im.invalid = "its OME-XML gives SizeZ " + std::to_string(im.sizeZ) + ", SizeC " +
                     std::to_string(im.sizeC * im.samplesPerPixel) + " and SizeT " +
                     std::to_string(im.sizeT) + ", 2^64 planes or more";
    // Of RGB planes, the channel is one sample of a plane's pixels.
    const std::uint64_t c = choice.channel / im.samplesPerPixel;
    im.sample = choice.channel % im.samplesPerPixel;
    if (!im.invalid.empty() || c >= im.sizeC || choice.timePoint >= im.sizeT) return;
    im.planeBase = c * stride[1] + choice.timePoint * stride[2];
    im.zStride = stride[0];
    im.planeStride = stride;
    im.planes = planes;
}

/// What the parse keeps while expat walks the OME-XML: the user data of its handlers.
struct OmeParse {
    XML_Parser parser = nullptr;
    const OmeChoice* choice = nullptr;
    const std::string* fileName = nullptr;
    OmeInfo info;
    std::size_t depth = 0;
    std::array<OmeNode, 6> path{};  ///< the elements down to depth 6
    std::string rootUuid;
    bool chosen = false;  ///< inside the chosen <Image>
    bool placed = false;  ///< placeChosen ran for it
    bool channelSeen = false;
    long run = -1;              ///< the run of the <TiffData> open, if it placed chosen planes
    bool tiffDataUuid = false;  ///< the open <TiffData> has a <UUID>
    bool inUuid = false;
    std::string uuidFile, uuidText;
    bool self = false;                  ///< a TiffData is this file's by its name, or has no UUID
    std::vector<std::string> names;     ///< other files' names judged by name (up to 2)
    std::vector<std::string> unjudged;  ///< UUIDs of no name while the root has none (up to 2)
    bool pixelsSeen = false;            ///< the chosen image's first <Pixels> was read

    /// Whether the element open is at @p nodes from the root down.
    bool at(std::initializer_list<OmeNode> nodes) const
    {
        if (depth != nodes.size()) return false;
        std::size_t i = 0;
        for (OmeNode n : nodes)
            if (path[i++] != n) return false;
        return true;
    }

    /// Ends the parse, keeping @p why as what was malformed where nothing was before.
    void stop(const std::string& why)
    {
        if (info.error.empty()) info.error = why;
        XML_StopParser(parser, XML_FALSE);
    }
};

/// The local names of the OmeNode values, in their order.
const char* const kOmeNodeNames[] = {"",        "OME",      "Image", "Pixels",
                                     "Channel", "TiffData", "UUID",  "BinaryOnly"};

/// The node of the element of expat's name @p qualified.
OmeNode omeNode(const char* qualified)
{
    const char* local = omeName(qualified);
    OmeNode node = OmeNode::Other;
    if (local)
        for (int k = 1; k < 8; ++k)
            if (std::strcmp(local, kOmeNodeNames[k]) == 0) node = OmeNode(k);
    return node;
}

/// The attributes of the element @p node that starts, as expat gives them (name, value, ...).
struct OmeAttributes {
    OmeParse& s;
    OmeNode node;
    const XML_Char** list;

    /// The value of @p key, or nullptr.
    const char* operator()(const char* key) const
    {
        for (const XML_Char** a = list; *a; a += 2)
            if (std::strcmp(a[0], key) == 0) return a[1];
        return nullptr;
    }

    /// XML Schema's nonNegativeInteger: digits, white space around them allowed. @p fallback
    /// where @p key is not given, or where it is no such number, which stops the parse.
    std::uint64_t whole(const char* key, std::uint64_t fallback) const
    {
        const char* v = (*this)(key);
        if (!v) return fallback;
        const std::string digits = trimmed(v);
        std::uint64_t n = 0;
        bool ok = !digits.empty();
        for (char c : digits)
            ok = ok && c >= '0' && c <= '9' && !__builtin_mul_overflow(n, 10, &n) &&
                 !__builtin_add_overflow(n, std::uint64_t(c - '0'), &n);
        if (!ok) {
            s.stop(std::string(kOmeNodeNames[int(node)]) + " " + key + "=\"" + v +
                   "\" is no whole number below 2^64");
            return fallback;
        }
        return n;
    }
};

/// The root element: OME's <OME> (else the parse stops), and its UUID.
void startRoot(OmeParse& s, const OmeAttributes& attribute)
{
    s.info.ome = attribute.node == OmeNode::Ome;
    if (!s.info.ome) {
        XML_StopParser(s.parser, XML_FALSE);
        return;
    }
    if (const char* u = attribute("UUID")) s.rootUuid = u;
    s.rootUuid = trimmed(s.rootUuid);
}

/// The chosen image's first <Pixels>: its sizes, order and physical sizes.
void readPixels(OmeParse& s, const OmeAttributes& attribute)
{
    s.pixelsSeen = true;  // (an Image has one; another would not resize its runs)
    OmeImage& im = s.info.image;
    im.sizeX = attribute.whole("SizeX", 0);
    im.sizeY = attribute.whole("SizeY", 0);
    im.sizeZ = attribute.whole("SizeZ", 1);
    im.sizeC = attribute.whole("SizeC", 1);
    im.sizeT = attribute.whole("SizeT", 1);
    if (const char* v = attribute("DimensionOrder")) im.order = v;
    const char* axes[3] = {"X", "Y", "Z"};
    for (std::size_t a = 0; a < 3; ++a) {
        const std::string key = std::string("PhysicalSize") + axes[a];
        if (const char* v = attribute(key.c_str())) im.physical[a] = v;
        if (const char* u = attribute((key + "Unit").c_str())) im.unit[a] = u;
    }
}

/// The chosen planes among planes [q0, q0 + n) of @p im, which a TiffData places on the pages
/// from @p ifd on (@p openEnded: without IFD and PlaneCount), in a file of @p pages pages;
/// nullopt where it places none of them.
std::optional<OmeRun> chosenRun(const OmeImage& im, std::uint64_t q0, std::uint64_t n,
                                std::uint64_t ifd, bool openEnded, std::uint64_t pages)
{
    OmeRun r;
    r.openEnded = openEnded;
    // The chosen planes are base + z * step: those in [q0, q0 + n) are a run of z.
    const std::uint64_t base = im.planeBase, step = im.zStride;
    const std::uint64_t last = base + (im.sizeZ - 1) * step;
    if (n == 0 || last < q0 || base >= q0 + n) return std::nullopt;
    r.zFirst = base >= q0 ? 0 : (q0 - base - 1) / step + 1;
    r.zLast = std::min(im.sizeZ - 1, (q0 + n - 1 - base) / step);
    if (r.zFirst > r.zLast) return std::nullopt;
    const std::uint64_t here = std::min(n, pages);
    r.hereNone = here == 0 || base >= q0 + here;
    if (!r.hereNone) r.zLastHere = std::min(r.zLast, (q0 + here - 1 - base) / step);
    r.hereNone = r.hereNone || r.zLastHere < r.zFirst;
    r.beyond = __builtin_add_overflow(ifd, base + r.zFirst * step - q0, &r.page);
    r.step = step;
    return r;
}

/// A <TiffData> of the chosen image: the run of chosen planes it places, if any.
void startTiffData(OmeParse& s, const OmeAttributes& attribute)
{
    s.run = -1;
    s.tiffDataUuid = false;
    if (!s.chosen) return;
    OmeImage& im = s.info.image;
    im.hasTiffData = true;
    if (!s.placed) {
        placeChosen(im, *s.choice);
        s.placed = true;
    }
    const std::uint64_t first[3] = {attribute.whole("FirstZ", 0), attribute.whole("FirstC", 0),
                                    attribute.whole("FirstT", 0)};
    const std::uint64_t sizes[3] = {im.sizeZ, im.sizeC, im.sizeT};
    const bool ifdGiven = attribute("IFD") != nullptr;
    const bool countGiven = attribute("PlaneCount") != nullptr;
    const std::uint64_t ifd = attribute.whole("IFD", 0), count = attribute.whole("PlaneCount", 0);
    if (!im.invalid.empty() || !s.info.error.empty() || im.planes == 0) return;
    const char* names[3] = {"FirstZ", "FirstC", "FirstT"};
    for (int a = 0; a < 3; ++a)
        if (first[a] >= sizes[a]) {
            // (FirstC counts channels of planes: of RGB, SizeC over 3)
            const bool rgb = a == 1 && im.samplesPerPixel > 1;
            im.invalid =
                std::string("its OME-XML gives a TiffData ") + names[a] + " " +
                std::to_string(first[a]) + " where Size" + "ZCT"[a] + " is " +
                (rgb ? std::to_string(sizes[a] * im.samplesPerPixel) +
                           " of planes of SamplesPerPixel " + std::to_string(im.samplesPerPixel) +
                           ", " + counted(sizes[a], "channel") + " of planes"
                     : std::to_string(sizes[a])) +
                " (expected planes counted from 0)";
            return;
        }
    const std::uint64_t q0 =
        first[0] * im.planeStride[0] + first[1] * im.planeStride[1] + first[2] * im.planeStride[2];
    // Without IFD and PlaneCount: every page of its file from IFD 0 on, so in another file
    // every plane on (decided at its UUID), in this one its pages.
    const std::uint64_t n = std::min(countGiven ? count : ifdGiven ? 1 : im.planes, im.planes - q0);
    const std::optional<OmeRun> r =
        chosenRun(im, q0, n, ifd, !countGiven && !ifdGiven, s.choice->pages);
    if (!r) return;
    if (im.runs.size() >= 2 * s.choice->pages + kOtherRuns) {
        im.tooManyRuns = true;
        return;
    }
    im.runs.push_back(*r);
    s.run = long(im.runs.size() - 1);
}

/// A <UUID> of a <TiffData>: its FileName, and its text from here on.
void startUuid(OmeParse& s, const OmeAttributes& attribute)
{
    s.tiffDataUuid = true;
    s.inUuid = true;
    const char* file = attribute("FileName");
    s.uuidFile = file ? file : "";
    if (s.uuidFile.size() > 4096) {
        s.stop("a UUID FileName of " + std::to_string(s.uuidFile.size()) +
               " characters (expected a file name)");
        return;
    }
    s.uuidText.clear();
}

/// expat's start-element handler: the elements the reader looks at, by their place.
void startElement(void* data, const XML_Char* qualified, const XML_Char** attributes)
{
    OmeParse& s = *static_cast<OmeParse*>(data);
    try {
        if (++s.depth > kOmeDepth) {
            s.stop("elements nested deeper than " + std::to_string(kOmeDepth));
            return;
        }
        const OmeNode node = omeNode(qualified);
        if (s.depth <= s.path.size()) s.path[s.depth - 1] = node;
        const OmeAttributes attribute{s, node, attributes};
        using N = OmeNode;
        if (s.depth == 1) {
            startRoot(s, attribute);
        } else if (s.at({N::Ome, N::Image})) {
            s.chosen = s.info.images++ == s.choice->series;
        } else if (s.at({N::Ome, N::BinaryOnly})) {
            if (const char* f = attribute("MetadataFile")) s.info.binaryOnly = f;
        } else if (s.at({N::Ome, N::Image, N::Pixels}) && s.chosen && !s.pixelsSeen) {
            readPixels(s, attribute);
        } else if (s.at({N::Ome, N::Image, N::Pixels, N::Channel}) && s.chosen && !s.channelSeen) {
            s.channelSeen = true;
            s.info.image.samplesPerPixel =
                std::max<std::uint64_t>(1, attribute.whole("SamplesPerPixel", 1));
        } else if (s.at({N::Ome, N::Image, N::Pixels, N::TiffData})) {
            startTiffData(s, attribute);
        } else if (s.at({N::Ome, N::Image, N::Pixels, N::TiffData, N::Uuid})) {
            startUuid(s, attribute);
        }
    } catch (...) {  // nothing may cross expat's C frames
        s.stop("out of memory");
    }
}

/// The end of a <TiffData>'s <UUID>: which file the TiffData's planes are in.
void endUuid(OmeParse& s)
{
    s.inUuid = false;
    // A UUID pretty-printed over lines is the same UUID; a FileName that is this file's own is
    // this file, whatever its UUID says.
    const std::string text = trimmed(s.uuidText);
    OmeRun* r = s.run >= 0 ? &s.info.image.runs[std::size_t(s.run)] : nullptr;
    if (s.uuidFile == *s.fileName) {
        s.self = true;
    } else if (!s.rootUuid.empty() && (!text.empty() || !s.uuidFile.empty())) {
        // Under the root's UUID, another UUID (or a UUID of no text naming another file) is
        // another file.
        // (UUIDs' hex digits in either case, as RFC 4122 reads them)
        if (lowered(text) != lowered(s.rootUuid) && r) {
            r->file = s.uuidFile.empty() ? text : s.uuidFile;
            r->fileName = s.uuidFile;
            r->uuid = text;
        }
    } else if (!text.empty() && s.uuidFile.empty()) {
        // No root UUID and no name: this file's UUID where it is the only one.
        if (s.unjudged.size() < 2 &&
            std::find(s.unjudged.begin(), s.unjudged.end(), text) == s.unjudged.end())
            s.unjudged.push_back(text);
        if (r) r->unsure = text;
    } else if (!s.uuidFile.empty()) {
        if (s.names.size() < 2 &&
            std::find(s.names.begin(), s.names.end(), s.uuidFile) == s.names.end())
            s.names.push_back(s.uuidFile);
        if (r) {
            r->file = r->fileName = s.uuidFile;
            r->uuid = text;
            r->byName = true;
        }
    }
}

/// expat's end-element handler.
void endElement(void* data, const XML_Char*)
{
    OmeParse& s = *static_cast<OmeParse*>(data);
    const OmeNode node = s.depth <= s.path.size() ? s.path[s.depth - 1] : OmeNode::Other;
    const std::size_t depth = s.depth--;
    if (depth > s.path.size()) return;
    try {
        if (node == OmeNode::Uuid && depth == 5 && s.inUuid) {
            endUuid(s);
        } else if (node == OmeNode::TiffData && depth == 4) {
            if (!s.tiffDataUuid) s.self = true;
            s.run = -1;
        } else if (node == OmeNode::Pixels && depth == 3 && s.chosen && !s.placed) {
            placeChosen(s.info.image, *s.choice);
            s.placed = true;
        }
    } catch (...) {
        if (s.info.error.empty()) s.info.error = "out of memory";
        XML_StopParser(s.parser, XML_FALSE);
    }
}

/// expat's character-data handler: the text of a <UUID> open.
void uuidText(void* data, const XML_Char* text, int length)
{
    OmeParse& s = *static_cast<OmeParse*>(data);
    if (!s.inUuid || s.uuidText.size() > 4096) return;  // a UUID is 45 characters
    try {
        s.uuidText.append(text, std::size_t(length));
    } catch (...) {
        s.info.error = "out of memory";
        XML_StopParser(s.parser, XML_FALSE);
    }
}

/// Parses @p xml with @p s.parser, in pieces, so that expat's buffer holds a piece (and a token
/// cut by one), not the text; what does not parse is kept as the error.
void parseInPieces(OmeParse& s, const char* xml)
{
    const std::size_t length = std::strlen(xml), piece = std::size_t(1) << 20;
    bool parsed = true;
    for (std::size_t at = 0; parsed;) {
        const std::size_t n = std::min(piece, length - at);
        parsed = XML_Parse(s.parser, xml + at, int(n), at + n == length) != XML_STATUS_ERROR;
        at += n;
        if (at == length || XML_GetErrorCode(s.parser) != XML_ERROR_NONE) break;
    }
    if (!parsed && s.info.error.empty() && XML_GetErrorCode(s.parser) != XML_ERROR_ABORTED)
        s.info.error = std::string(XML_ErrorString(XML_GetErrorCode(s.parser))) + " at line " +
                       std::to_string(XML_GetCurrentLineNumber(s.parser));
}

/// Decides, once the whole XML is read, the files of the runs judged by name or by a UUID
/// without a name, and how far the open-ended runs of this file reach.
void judgeRunFiles(OmeParse& s)
{
    // Names of files judged by name: one other name and not this one is this file, renamed;
    // otherwise each names another file. UUIDs without names, with no root UUID: the file's
    // own where there is one, unknown where there are several.
    const bool renamed = !(s.names.size() > 1 || (s.names.size() == 1 && s.self));
    for (OmeRun& r : s.info.image.runs) {
        if (r.byName && renamed) r.file.clear();
        if (s.unjudged.size() < 2) r.unsure.clear();
        if (r.openEnded && r.file.empty()) {
            r.none = r.hereNone;
            r.zLast = r.zLastHere;
        }
    }
}

}  // namespace

OmeInfo parseOme(const char* xml, const std::string& fileName, const OmeChoice& choice)
{
    OmeParse st;
    st.choice = &choice;
    st.fileName = &fileName;
    OmeInfo& result = st.info;
    if (std::strlen(xml) > (std::size_t(1) << 30)) {
        result.ome = true;
        result.error = "longer than 1 GiB";
        return result;
    }
    st.parser = XML_ParserCreateNS(nullptr, '|');
    if (!st.parser) throw std::bad_alloc();
    XML_SetUserData(st.parser, &st);
    XML_SetElementHandler(st.parser, startElement, endElement);
    XML_SetCharacterDataHandler(st.parser, uuidText);
    parseInPieces(st, xml);
    XML_ParserFree(st.parser);
    if (result.images > choice.series && !st.placed) placeChosen(result.image, choice);
    judgeRunFiles(st);
    return result;
}

OmePlanes omePlanePages(const OmeInfo& info, const OmeChoice& choice)
{
    const OmeImage& im = info.image;
    if (!im.invalid.empty()) throw FormatError(im.invalid);
    if (choice.channel >= im.sizeC * im.samplesPerPixel || choice.timePoint >= im.sizeT)
        throw FormatError("its OME-XML gives " + counted(im.sizeC * im.samplesPerPixel, "channel") +
                          " and " + counted(im.sizeT, "time point") + ", so no channel " +
                          std::to_string(choice.channel) + " at time point " +
                          std::to_string(choice.timePoint));
    auto plane = [&](std::uint64_t z) {
        return "plane z " + std::to_string(z) + " of channel " + std::to_string(choice.channel) +
               " and time point " + std::to_string(choice.timePoint);
    };
    const std::uint64_t count = im.sizeZ, pages = choice.pages;
    if (!im.hasTiffData && info.images > 1)
        throw FormatError("its OME-XML gives series " + std::to_string(choice.series) + " of " +
                          std::to_string(info.images) +
                          " no TiffData, so which pages hold its planes is not known (expected "
                          "TiffData in a file of several series)");
    if (im.tooManyRuns)
        throw FormatError("its OME-XML has more TiffData for the planes of channel " +
                          std::to_string(choice.channel) + " and time point " +
                          std::to_string(choice.timePoint) + " than a file of " +
                          counted(pages, "page") + " (and " + std::to_string(kOtherRuns) +
                          " more for other files) can use");
    // A stack beyond the file's pages must lie partly in other files, and is bounded there too.
    const bool elsewhere = std::any_of(im.runs.begin(), im.runs.end(),
                                       [](const OmeRun& r) { return !r.none && !r.file.empty(); });
    if (count > pages && (!elsewhere || count - pages > kOtherPlanes))
        throw FormatError("its OME-XML gives SizeZ " + std::to_string(count) +
                          ", but the file has " + counted(pages, "page") +
                          (elsewhere ? " and other files may hold " + std::to_string(kOtherPlanes) +
                                           " planes more"
                                     : " and puts none in other files (expected a page a plane)"));
    constexpr std::size_t kNone = ~std::size_t(0);
    OmePlanes out;
    std::map<std::pair<std::string, std::string>, std::size_t> otherIndex;  ///< into out.others
    std::vector<std::uint64_t>& page = out.pages;
    page.resize(count);
    if (!im.hasTiffData) {
        // The only image, without TiffData: its planes a page each, as Bio-Formats reads it.
        for (std::uint64_t z = 0; z < count; ++z) {
            page[z] = im.planeBase + z * im.zStride;
            if (page[z] >= pages)
                throw FormatError("its OME-XML has no TiffData, and " + plane(z) + ", its plane " +
                                  std::to_string(page[z]) + ", is beyond the file's " +
                                  counted(pages, "page"));
        }
        return out;
    }
    // The last run that places a plane decides: runs taken from the last, each placing the
    // planes no later one placed (next[z]: the first such plane at or after z).
    std::vector<std::size_t> owner(count, kNone);
    std::vector<std::uint64_t> next(count + 1);
    for (std::uint64_t z = 0; z <= count; ++z) next[z] = z;
    auto unplaced = [&](std::uint64_t z) {
        while (next[z] != z) z = next[z] = next[next[z]];
        return z;
    };
    for (std::size_t i = im.runs.size(); i-- > 0;) {
        const OmeRun& r = im.runs[i];
        if (r.none || r.zFirst >= count) continue;
        const std::uint64_t zLast = std::min(r.zLast, count - 1);
        for (std::uint64_t z = unplaced(r.zFirst); z <= zLast; z = unplaced(z + 1)) {
            next[z] = z + 1;
            owner[z] = i;
        }
    }
    for (std::uint64_t z = 0; z < count; ++z) {
        if (owner[z] == kNone) throw FormatError("its OME-XML places " + plane(z) + " on no page");
        const OmeRun& r = im.runs[owner[z]];
        std::uint32_t in = 0;  // the file: this one, or others[in - 1]
        if (!r.file.empty()) {
            if (r.fileName.empty())
                throw FormatError("its OME-XML puts " + plane(z) + " in another file, UUID " +
                                  r.uuid +
                                  ", without its FileName (expected a FileName, as "
                                  "the file is found by it)");
            // (one file, whatever the case of its UUID's hex digits)
            const auto known =
                otherIndex.try_emplace({r.fileName, lowered(r.uuid)}, out.others.size());
            if (known.second) {
                if (out.others.size() >= 4096)
                    throw FormatError("its OME-XML puts the planes of channel " +
                                      std::to_string(choice.channel) + " and time point " +
                                      std::to_string(choice.timePoint) +
                                      " in more than 4096 other files");
                out.others.push_back({r.fileName, r.uuid});
            }
            in = std::uint32_t(known.first->second + 1);
            if (out.file.empty()) out.file.assign(count, 0);
        }
        if (!r.unsure.empty())
            throw FormatError("its OME-XML places " + plane(z) + " under UUID " + r.unsure +
                              ", one of several UUIDs without file names while the root gives "
                              "none, so which file holds it is not known");
        std::uint64_t p = 0;
        const bool beyond = r.beyond || __builtin_mul_overflow(z - r.zFirst, r.step, &p) ||
                            __builtin_add_overflow(r.page, p, &p);
        if (beyond || (in == 0 && p >= pages))
            throw FormatError(
                "its OME-XML places " + plane(z) + " on page " +
                (beyond ? std::string("2^64 or beyond") : std::to_string(p)) +
                (in == 0 ? ", but the file has " + counted(pages, "page") : " of " + r.fileName));
        page[z] = p;
        if (!out.file.empty()) out.file[z] = in;
    }
    return out;
}

std::string omeRootUuid(const char* xml)
{
    struct Root {
        XML_Parser parser = nullptr;
        std::string uuid;
    } root;
    root.parser = XML_ParserCreateNS(nullptr, '|');
    if (!root.parser) throw std::bad_alloc();
    XML_SetUserData(root.parser, &root);
    XML_SetStartElementHandler(
        root.parser, [](void* data, const XML_Char* qualified, const XML_Char** attributes) {
            Root& r = *static_cast<Root*>(data);
            const char* local = omeName(qualified);
            if (local && std::strcmp(local, "OME") == 0)
                for (const XML_Char** a = attributes; *a; a += 2)
                    if (std::strcmp(a[0], "UUID") == 0) {
                        try {
                            r.uuid = trimmed(a[1]);
                        } catch (...) {  // nothing may cross expat's C frames
                        }
                    }
            XML_StopParser(r.parser, XML_FALSE);  // the root is all it needs
        });
    // In pieces, as parseOme reads; the root element comes first.
    const std::size_t length = std::strlen(xml), piece = std::size_t(1) << 16;
    for (std::size_t at = 0; at < length || at == 0;) {
        const std::size_t n = std::min(piece, length - at);
        at += n;
        if (XML_Parse(root.parser, xml + at - n, int(n), at == length) == XML_STATUS_ERROR ||
            XML_GetErrorCode(root.parser) != XML_ERROR_NONE || n == 0)
            break;
    }
    XML_ParserFree(root.parser);
    return root.uuid;
}

double metresPer(const std::string& unit)
{
    static const std::map<std::string, double> units = {{"Ym", 1e24},
                                                        {"Zm", 1e21},
                                                        {"Em", 1e18},
                                                        {"Pm", 1e15},
                                                        {"Tm", 1e12},
                                                        {"Gm", 1e9},
                                                        {"Mm", 1e6},
                                                        {"km", 1e3},
                                                        {"hm", 1e2},
                                                        {"dam", 1e1},
                                                        {"m", 1},
                                                        {"dm", 1e-1},
                                                        {"cm", 1e-2},
                                                        {"mm", 1e-3},
                                                        {"µm", 1e-6},
                                                        {"\u03bcm", 1e-6},
                                                        {"um", 1e-6},
                                                        {"nm", 1e-9},
                                                        {"pm", 1e-12},
                                                        {"fm", 1e-15},
                                                        {"am", 1e-18},
                                                        {"zm", 1e-21},
                                                        {"ym", 1e-24},
                                                        {"Å", 1e-10},
                                                        {"thou", 2.54e-5},
                                                        {"li", 0.0254 / 12},
                                                        {"in", 0.0254},
                                                        {"ft", 0.3048},
                                                        {"yd", 0.9144},
                                                        {"mi", 1609.344},
                                                        {"ua", 1.495978707e11},
                                                        {"ly", 9.4607304725808e15},
                                                        {"pc", 3.0856775814913673e16},
                                                        {"pt", 0.0254 / 72}};
    const auto it = units.find(unit);
    return it == units.end() ? 0 : it->second;
}

}  // namespace brickcast::detail
