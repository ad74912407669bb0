// SPDX-License-Identifier: MIT
#include "bricking/tiff_stack.h"

#include "core/error.h"

#include <expat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <new>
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

OmeInfo parseOme(const char* xml, const std::string& fileName)
{
    struct Uuid {
        std::string file, text;
        OmeTiffData* of = nullptr;  ///< its TiffData (the images' vectors are complete by then)
        std::size_t image = 0, index = 0;
    };
    struct State {
        XML_Parser parser = nullptr;
        OmeInfo info;
        std::vector<std::string> path;  ///< local names, "" for other namespaces
        std::string rootUuid;
        std::vector<Uuid> uuids;
        bool inUuid = false;
    } state;
    OmeInfo& result = state.info;
    if (std::strlen(xml) > (std::size_t(1) << 30)) {
        result.ome = true;
        result.error = "longer than 1 GiB";
        return result;
    }
    state.parser = XML_ParserCreateNS(nullptr, '|');
    if (!state.parser) throw std::bad_alloc();
    XML_SetUserData(state.parser, &state);
    XML_SetElementHandler(
        state.parser,
        [](void* data, const XML_Char* qualified, const XML_Char** attributes) {
            State& st = *static_cast<State*>(data);
            OmeInfo& o = st.info;
            try {
                const char* bar = std::strrchr(qualified, '|');
                const bool inOme =
                    bar && std::strncmp(qualified, kOmeNamespace, std::strlen(kOmeNamespace)) == 0;
                st.path.push_back(inOme ? std::string(bar + 1) : std::string());
                auto attribute = [&](const char* key) -> const char* {
                    for (const XML_Char** a = attributes; *a; a += 2)
                        if (std::strcmp(a[0], key) == 0) return a[1];
                    return nullptr;
                };
                auto at = [&](std::initializer_list<const char*> names) {
                    if (st.path.size() != names.size()) return false;
                    std::size_t i = 0;
                    for (const char* n : names)
                        if (st.path[i++] != n) return false;
                    return true;
                };
                if (st.path.size() == 1) {
                    o.ome = at({"OME"});
                    if (!o.ome) {
                        XML_StopParser(st.parser, XML_FALSE);
                        return;
                    }
                    if (const char* u = attribute("UUID")) st.rootUuid = u;
                }
                if (at({"OME", "Image"})) o.images.emplace_back();
                if (at({"OME", "BinaryOnly"}))
                    if (const char* f = attribute("MetadataFile")) o.binaryOnly = f;
                if (o.images.empty() || !o.error.empty()) return;
                OmeImage& image = o.images.back();
                auto whole = [&](const char* key, std::uint64_t fallback) -> std::uint64_t {
                    const char* v = attribute(key);
                    if (!v) return fallback;
                    char* end = nullptr;
                    errno = 0;
                    const unsigned long long n = std::strtoull(v, &end, 10);
                    if (end == v || *end != '\0' || errno != 0 || *v == '-') {
                        o.error = st.path.back() + " " + key + "=\"" + v + "\" is no whole number";
                        return fallback;
                    }
                    return n;
                };
                if (at({"OME", "Image", "Pixels"})) {
                    image.sizeZ = whole("SizeZ", 1);
                    image.sizeC = whole("SizeC", 1);
                    image.sizeT = whole("SizeT", 1);
                    if (const char* v = attribute("DimensionOrder")) image.order = v;
                    const char* axes[3] = {"X", "Y", "Z"};
                    for (std::size_t a = 0; a < 3; ++a) {
                        const std::string key = std::string("PhysicalSize") + axes[a];
                        if (const char* v = attribute(key.c_str())) image.physical[a] = v;
                        if (const char* u = attribute((key + "Unit").c_str())) image.unit[a] = u;
                    }
                } else if (at({"OME", "Image", "Pixels", "TiffData"})) {
                    OmeTiffData d;
                    d.ifdGiven = attribute("IFD") != nullptr;
                    d.countGiven = attribute("PlaneCount") != nullptr;
                    d.ifd = whole("IFD", 0);
                    d.planeCount = whole("PlaneCount", 0);
                    d.firstZ = whole("FirstZ", 0);
                    d.firstC = whole("FirstC", 0);
                    d.firstT = whole("FirstT", 0);
                    image.tiffData.push_back(d);
                } else if (at({"OME", "Image", "Pixels", "TiffData", "UUID"})) {
                    const char* file = attribute("FileName");
                    st.uuids.push_back({file ? file : "", "", nullptr, o.images.size() - 1,
                                        image.tiffData.size() - 1});
                    st.inUuid = true;
                }
            } catch (...) {  // nothing may cross expat's C frames
                o.error = "out of memory";
                XML_StopParser(st.parser, XML_FALSE);
            }
        },
        [](void* data, const XML_Char*) {
            State& st = *static_cast<State*>(data);
            st.inUuid = false;
            if (!st.path.empty()) st.path.pop_back();
        });
    XML_SetCharacterDataHandler(state.parser, [](void* data, const XML_Char* text, int length) {
        State& st = *static_cast<State*>(data);
        if (!st.inUuid) return;
        try {
            st.uuids.back().text.append(text, std::size_t(length));
        } catch (...) {
            st.info.error = "out of memory";
            XML_StopParser(st.parser, XML_FALSE);
        }
    });
    const bool parsed = XML_Parse(state.parser, xml, int(std::strlen(xml)), 1) != XML_STATUS_ERROR;
    if (!parsed && result.error.empty() && XML_GetErrorCode(state.parser) != XML_ERROR_ABORTED)
        result.error = std::string(XML_ErrorString(XML_GetErrorCode(state.parser))) + " at line " +
                       std::to_string(XML_GetCurrentLineNumber(state.parser));
    XML_ParserFree(state.parser);
    // A UUID pretty-printed over lines is the same UUID; a FileName that is this file's own is
    // this file, whatever its UUID says.
    auto trim = [](const std::string& v) {
        const auto first = v.find_first_not_of(" \t\r\n");
        return first == std::string::npos
                   ? std::string()
                   : v.substr(first, v.find_last_not_of(" \t\r\n") - first + 1);
    };
    const std::string root = trim(state.rootUuid);
    std::set<std::string> named;  ///< other names than this file's, of UUIDs judged by name
    bool self = false;            ///< a UUID names this file by its name
    for (Uuid& u : state.uuids) {
        const std::string text = trim(u.text);
        u.of = &result.images[u.image].tiffData[u.index];
        if (u.file == fileName) {
            self = true;
        } else if (!root.empty() && !text.empty()) {
            if (text != root) u.of->otherFile = u.file.empty() ? text : u.file;
        } else if (!u.file.empty()) {
            named.insert(u.file);
        }
    }
    // One other name and not this one: this file, renamed. Otherwise each names another file.
    if (!named.empty() && (self || named.size() > 1))
        for (const Uuid& u : state.uuids)
            if (u.of->otherFile.empty() && named.count(u.file)) u.of->otherFile = u.file;
    return result;
}

std::vector<std::uint64_t> omePlanePages(const OmeInfo& info, std::size_t image, std::uint64_t c,
                                         std::uint64_t t, std::uint64_t pages)
{
    const OmeImage& im = info.images.at(image);
    // The planes' index: the letters after XY, first fastest.
    const std::string& order = im.order;
    std::array<std::uint64_t, 3> size{}, stride{};
    bool valid = order.size() == 5 && order.compare(0, 2, "XY") == 0;
    std::uint64_t planes = 1;
    for (std::size_t i = 2; valid && i < 5; ++i) {
        const std::size_t axis = std::string("ZCT").find(order[i]);
        if (axis == std::string::npos || stride[axis] != 0) {
            valid = false;
            break;
        }
        size[axis] = axis == 0 ? im.sizeZ : axis == 1 ? im.sizeC : im.sizeT;
        stride[axis] = planes;
        if (size[axis] == 0 || __builtin_mul_overflow(planes, size[axis], &planes)) valid = false;
    }
    if (!valid)
        throw FormatError("its OME-XML gives DimensionOrder \"" + order + "\" for SizeZ " +
                          std::to_string(im.sizeZ) + ", SizeC " + std::to_string(im.sizeC) +
                          " and SizeT " + std::to_string(im.sizeT) +
                          " (expected XY and then Z, C and T in some order, each of at least "
                          "one plane, and fewer than 2^64 planes)");
    if (c >= im.sizeC || t >= im.sizeT)
        throw FormatError("its OME-XML gives " + std::to_string(im.sizeC) + " channels and " +
                          std::to_string(im.sizeT) + " time points, so no channel " +
                          std::to_string(c) + " at time point " + std::to_string(t));
    if (im.sizeZ > pages)
        throw FormatError("its OME-XML gives SizeZ " + std::to_string(im.sizeZ) +
                          ", but the file has " + std::to_string(pages) +
                          (pages == 1 ? " page" : " pages") + " (expected a page a plane)");
    auto index = [&](std::uint64_t z, std::uint64_t cc, std::uint64_t tt) {
        return z * stride[0] + cc * stride[1] + tt * stride[2];
    };
    auto plane = [&](std::uint64_t z) {
        return "plane z " + std::to_string(z) + " of channel " + std::to_string(c) +
               " and time point " + std::to_string(t);
    };
    const std::uint64_t base = index(0, c, t), count = im.sizeZ;
    constexpr std::uint64_t kNone = ~std::uint64_t(0), kBeyond = kNone - 1;
    std::vector<std::uint64_t> page(count, kNone);
    // The next plane at or after z that no TiffData has placed yet (the first to cover a plane
    // decides), so that TiffData over the same planes cost no more than their count.
    std::vector<std::uint64_t> next(count + 1);
    for (std::uint64_t z = 0; z <= count; ++z) next[z] = z;
    auto unplaced = [&](std::uint64_t z) {
        while (next[z] != z) z = next[z] = next[next[z]];
        return z;
    };
    if (im.tiffData.empty()) {
        // Without TiffData the images' planes follow one another, a page each.
        std::uint64_t first = 0;
        for (std::size_t i = 0; i < image; ++i) {
            const OmeImage& o = info.images[i];
            std::uint64_t n = 0;
            if (__builtin_mul_overflow(o.sizeZ, o.sizeC, &n) ||
                __builtin_mul_overflow(n, o.sizeT, &n) || __builtin_add_overflow(first, n, &first))
                first = kNone;
        }
        for (std::uint64_t z = 0; z < count; ++z)
            if (first == kNone || __builtin_add_overflow(first, base + z * stride[0], &page[z]))
                page[z] = kBeyond;
    } else {
        // Each TiffData places a run of planes; the planes of this channel and time point are
        // base + z * stride[0], so the run's part of them is a range of z.
        for (const OmeTiffData& d : im.tiffData) {
            if (d.firstZ >= im.sizeZ || d.firstC >= im.sizeC || d.firstT >= im.sizeT) continue;
            const std::uint64_t q0 = index(d.firstZ, d.firstC, d.firstT);
            std::uint64_t n = d.countGiven ? d.planeCount : d.ifdGiven ? 1 : pages;
            n = std::min(n, planes - q0);
            if (n == 0 || base + (count - 1) * stride[0] < q0 || base >= q0 + n) continue;
            const std::uint64_t s = stride[0];
            const std::uint64_t zFirst = base >= q0 ? 0 : (q0 - base - 1) / s + 1;
            const std::uint64_t zLast = std::min(count - 1, (q0 + n - 1 - base) / s);
            for (std::uint64_t z = unplaced(zFirst); z <= zLast; z = unplaced(z + 1)) {
                next[z] = z + 1;
                const std::uint64_t q = base + z * s;
                if (!d.otherFile.empty())
                    throw FormatError("its OME-XML puts " + plane(z) + " in another file (" +
                                      d.otherFile + "); expected its planes in this file");
                if (__builtin_add_overflow(d.ifd, q - q0, &page[z])) page[z] = kBeyond;
            }
        }
    }
    for (std::uint64_t z = 0; z < count; ++z) {
        if (page[z] == kNone) throw FormatError("its OME-XML places " + plane(z) + " on no page");
        if (page[z] >= pages)
            throw FormatError(
                "its OME-XML places " + plane(z) + " on page " +
                (page[z] == kBeyond ? std::string("2^64 or beyond") : std::to_string(page[z])) +
                ", but the file has " + std::to_string(pages) + (pages == 1 ? " page" : " pages"));
    }
    return page;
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
