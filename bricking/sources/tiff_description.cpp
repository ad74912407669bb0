// SPDX-License-Identifier: MIT
// What a TIFF's first page's description says of the stack (tiff_source.h): ImageJ's fields
// (hyperstack channels and frames, voxel size, value calibration, the images of a stack written
// in one directory) and an OME-TIFF's OME-XML (the series, channel and time point chosen, the
// pages and files of their planes, the voxel size).
#include "sources/tiff_source.h"

#include "core/error.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace brickcast::detail {

namespace {

/// Whether key @p key of ImageJ description @p field is a number, then in @p v.
bool imageJNumber(const std::map<std::string, std::string>& field, const std::string& key,
                  double& v)
{
    const auto it = field.find(key);
    return it != field.end() && wholeTextNumber(it->second, v);
}

}  // namespace

SliceMap TiffSource::applyDescription(TIFF* tif, const std::string& where, std::size_t pages,
                                      bool folder)
{
    const char* text = descriptionOf(tif);
    if (text && std::strncmp(text, "ImageJ=", 7) == 0)
        return applyImageJ(tif, text, where, pages, folder);
    if (text && std::strstr(text, kOmeNamespace)) return applyOme(text, where, pages, folder);
    return onlyOne(where, pages, folder);
}

SliceMap TiffSource::applyImageJ(TIFF* tif, const char* text, const std::string& where,
                                 std::size_t pages, bool folder)
{
    if (!folder) check(tif, where + " page 0", 0);  // the pages of a hyperstack are alike
    std::map<std::string, std::string> field = imageJFields(text);
    const std::uint64_t channels = imageJCount(field, "channels", 1, where),
                        frames = imageJCount(field, "frames", 1, where);
    if (folder && (channels > 1 || frames > 1))
        throw FormatError(where + ": an ImageJ hyperstack of " + std::to_string(channels) +
                          (channels == 1 ? " channel" : " channels") + " and " +
                          std::to_string(frames) + (frames == 1 ? " frame" : " frames") +
                          ", but a folder of TIFF slices takes one image a file");
    const std::uint64_t images = folder ? 1 : imageJCount(field, "images", pages, where);
    if (images > pages) {
        if (pages != 1)
            throw FormatError(where + ": its ImageJ description says " + std::to_string(images) +
                              " images, but it has " + std::to_string(pages) + " pages");
        openContiguous(tif, where, images);
    }
    // A stack's images are its slices. A hyperstack's interleave its channels and frames
    // with them, channels fastest, then slices, then frames (ImageJ's only order, "xyczt").
    const SliceMap slices = folder || (channels == 1 && frames == 1)
                                ? onlyOne(where, std::max<std::uint64_t>(images, pages), folder)
                                : imageJHyperstack(field, where, channels, frames, images);
    imageJSpacing(tif, field, where, folder);
    imageJCalibration(field, where);
    return slices;
}

std::uint64_t TiffSource::imageJCount(std::map<std::string, std::string>& field, const char* key,
                                      std::uint64_t fallback, const std::string& where)
{
    double v = double(fallback);
    if (!field.count(key)) return fallback;
    if (imageJNumber(field, key, v) && v >= 1 && v <= 1e15 && v == std::floor(v))
        return std::uint64_t(v);
    mWarnings.push_back({where + ": its ImageJ description gives " + key + "=" + field[key] +
                         " (expected a whole number of at least 1); " + std::to_string(fallback) +
                         " taken"});
    return fallback;
}

SliceMap TiffSource::imageJHyperstack(std::map<std::string, std::string>& field,
                                      const std::string& where, std::uint64_t channels,
                                      std::uint64_t frames, std::uint64_t images)
{
    const std::string subject = where + ": an ImageJ hyperstack";
    choose(subject, {{mPlanes.series, 1, "series", "--series"}});
    std::uint64_t z = 0, each = 0, planes = 0;  // each: the images of one slice
    const bool sized = field.count("slices") != 0;
    const bool overflow = __builtin_mul_overflow(channels, frames, &each);
    if (sized)
        z = imageJCount(field, "slices", 1, where);
    else if (!overflow && images % each == 0)
        z = images / each;
    if (z == 0 || overflow || __builtin_mul_overflow(each, z, &planes) || planes != images)
        throw FormatError(subject + " of " + detail::counted(channels, "channel") + ", " +
                          (sized ? detail::counted(z, "slice") : std::string("some slices")) +
                          " and " + detail::counted(frames, "frame") + " in " +
                          detail::counted(images, "image") +
                          " (expected channels x slices x frames images)");
    // Of pixels of several samples (RGB), a channel is a sample of a page's pixels.
    const std::vector<std::uint64_t> ct =
        choose(subject, {{mPlanes.channel, channels * mSamples, "channel", "--channel"},
                         {mPlanes.frame, frames, "frame", "--frame"}});
    const std::uint64_t c = ct[0] / mSamples, t = ct[1];
    mSample = ct[0] % mSamples;
    SliceMap slices;
    slices.slices = z;
    slices.first = c + channels * z * t;
    slices.stride = channels;
    return slices;
}

void TiffSource::imageJSpacing(TIFF* tif, std::map<std::string, std::string>& field,
                               const std::string& where, bool folder)
{
    // Pixels per unit. A resolution in pixels per centimetre of a stack whose unit is "um"
    // ImageJ converts to microns (FileOpener.decodeDescriptionString: 1e4 um a cm); so does
    // this reader, for that unit only, as ImageJ does.
    std::uint16_t resolutionUnit = RESUNIT_INCH;
    TIFFGetFieldDefaulted(tif, TIFFTAG_RESOLUTIONUNIT, &resolutionUnit);
    const bool micronsInCm =
        resolutionUnit == RESUNIT_CENTIMETER && field.count("unit") && field["unit"] == "um";
    bool sized = false;
    auto resolution = [&](ttag_t tag, const char* name, std::size_t axis) {
        float r = 0;
        if (!TIFFGetField(tif, tag, &r)) return;
        if (std::isfinite(r) && r > 0) {
            mSpacing[axis] = (micronsInCm ? 1e4 : 1.0) / double(r);
            sized = true;
        } else {
            mWarnings.push_back({where + ": " + name + " is " + numberText(r) +
                                     " (expected pixels per unit); spacing 1 taken along "
                                     "axis " +
                                     std::to_string(axis),
                                 true});
        }
    };
    resolution(TIFFTAG_XRESOLUTION, "XResolution", 0);
    resolution(TIFFTAG_YRESOLUTION, "YResolution", 1);
    double z = 1;
    if (field.count("spacing")) {
        if (imageJNumber(field, "spacing", z) && std::isfinite(z) && z != 0)
            mSpacing[2] = std::fabs(z);
        else
            mWarnings.push_back({where +
                                     ": its ImageJ description gives spacing=" + field["spacing"] +
                                     " (expected the z step); spacing 1 taken along axis 2",
                                 true});
    } else if (folder && sized) {
        // ImageJ writes spacing= for stacks only: a slice of its own gives x and y alone.
        mWarnings.push_back({where + ": its ImageJ description gives the pixel size but no "
                                     "z step (ImageJ writes one in stacks only); spacing 1 "
                                     "taken along axis 2 (give it with --spacing)",
                             true});
    }
}

void TiffSource::imageJCalibration(std::map<std::string, std::string>& field,
                                   const std::string& where)
{
    // ImageJ applies a calibration function only with a value unit and to 8- and 16-bit
    // images (FileOpener.setCalibration); this reader applies the straight line, cf=0.
    const std::string cf = field.count("cf") ? field["cf"] : "20";  // 20: none
    const bool applies = field.count("vunit") && detail::sampleSize(mFormat.type) <= 2;
    double c0 = 0, c1 = 1;
    if (cf == "20" || (!applies && cf == "0")) {
        // none, or one ImageJ itself does not apply
    } else if (cf == "0" && imageJNumber(field, "c0", c0) && imageJNumber(field, "c1", c1) &&
               std::isfinite(c0) && std::isfinite(c1) && c1 != 0) {
        // zeroclip=true: calibrated values below 0 are 0, as ImageJ reports a pixel's value
        // (Calibration.getCValue).
        const bool clip = field.count("zeroclip") && field["zeroclip"] == "true";
        mScaling = {c1, c0, clip};
        mScaled = c1 != 1 || c0 != 0;
    } else {
        mWarnings.push_back({where + ": its ImageJ value calibration (cf=" + cf +
                             ") is not applied (only a straight line, cf=0 with c0 and c1, "
                             "is); the store keeps the file's values"});
    }
}

SliceMap TiffSource::applyOme(const char* text, const std::string& where, std::size_t pages,
                              bool folder)
{
    // The planes wanted (a choice not given is the first; choose refuses it where there are
    // more), so that the parse keeps what places them only.
    detail::OmeChoice want;
    want.series = std::size_t(mPlanes.series.value_or(0));
    want.channel = mPlanes.channel.value_or(0);
    want.timePoint = mPlanes.frame.value_or(0);
    want.pages = pages;
    const OmeInfo info = parseOme(text, std::filesystem::path(where).filename().string(), want);
    const std::string plain = "; its pages are taken as the slices, at spacing 1";
    // Where the XML cannot say which planes are which, a choice given cannot be honoured
    // (its pages might be channels and frames): refused, where without one it is a warning.
    // (A channel of pages of several samples is one of those samples, as in any TIFF.)
    auto unreadable = [&](const std::string& why) {
        if (mPlanes.series || mPlanes.frame || (mPlanes.channel && mSamples == 1))
            throw FormatError(where + ": its OME-XML " + why +
                              ", so no series, channel or frame can be chosen in it" +
                              (mSamples > 1 ? " (only a sample of its pixels, --channel)" : ""));
        mWarnings.push_back({where + ": its OME-XML " + why + plain});
        return onlyOne(where, pages, folder);
    };
    if (!info.error.empty()) return unreadable("cannot be read (" + info.error + ")");
    if (!info.ome) return onlyOne(where, pages, folder);  // in OME's namespace, not OME's
    if (info.images == 0)
        return unreadable(info.binaryOnly.empty() ? std::string("describes no image")
                                                  : "keeps its metadata in " + info.binaryOnly +
                                                        " (BinaryOnly), which is not read");
    const OmeImage& o = info.image;
    SliceMap slices;
    if (folder) {
        if (o.sizeC > 1 || o.sizeT > 1)
            mWarnings.push_back({where + ": its OME-XML describes " +
                                 detail::counted(o.sizeC, "channel") + " and " +
                                 detail::counted(o.sizeT, "time point") +
                                 "; the folder's files are stacked in the order of their "
                                 "names, as slices of one volume"});
        slices = onlyOne(where, pages, folder);
    } else {
        const std::string subject = where + ": an OME-TIFF";
        choose(subject, {{mPlanes.series, info.images, "series", "--series"}});
        // SizeC counts samples: of RGB planes, a channel is a sample of their pixels.
        choose(info.images > 1 ? subject + "'s series " + std::to_string(want.series) : subject,
               {{mPlanes.channel, o.sizeC * o.samplesPerPixel, "channel", "--channel"},
                {mPlanes.frame, o.sizeT, "time point", "--frame"}});
        mSamples = o.samplesPerPixel;
        mSample = o.sample;
        mOmeSize = {o.sizeX, o.sizeY};
        mSamplesFrom = "its OME-XML (SamplesPerPixel, where it divides SizeC " +
                       std::to_string(o.sizeC * o.samplesPerPixel) + ")";
        detail::OmePlanes planes;
        try {
            planes = detail::omePlanePages(info, want);
        } catch (const FormatError& e) {
            throw FormatError(where + ": " + e.what());
        }
        slices.listed = std::move(planes.pages);
        slices.file = std::move(planes.file);
        slices.slices = slices.listed.size();
        addOtherFiles(planes.others, where);
    }
    omeSpacing(o, where, folder);
    return slices;
}

void TiffSource::addOtherFiles(const std::vector<OmePlanes::Other>& others,
                               const std::string& where)
{
    // The other files of a set lie beside this one, named by their FileName.
    for (const detail::OmePlanes::Other& file : others) {
        if (file.name.find_first_of("/\\") != std::string::npos || file.name == "." ||
            file.name == "..")
            throw FormatError(where + ": its OME-XML puts planes in \"" + file.name +
                              "\" (expected the name of a file beside it)");
        // Beside the path as given, or, where it is a link and the file is not beside
        // it, beside the file it links to.
        namespace fs = std::filesystem;
        fs::path beside = fs::path(mPath).parent_path() / file.name;
        std::error_code ec;
        if (!fs::exists(beside, ec) && fs::is_symlink(mPath, ec)) {
            const fs::path target = fs::canonical(mPath, ec);
            if (!ec) beside = target.parent_path() / file.name;
        }
        mOthers.push_back({beside.string(), file.uuid, {}, {}, 0});
    }
}

void TiffSource::omeSpacing(const OmeImage& o, const std::string& where, bool folder)
{
    // The sizes given, in the unit of the first of them where their units differ; an axis
    // of no size among axes of one (z of a stack, for a folder every z) is said.
    const char* axes[3] = {"X", "Y", "Z"};
    std::string base;
    const bool anySize = !o.physical[0].empty() || !o.physical[1].empty() || !o.physical[2].empty();
    for (std::size_t a = 0; a < 3; ++a) {
        if (o.physical[a].empty()) {
            if (anySize && (a < 2 || o.sizeZ > 1 || folder))
                mWarnings.push_back({where + ": its OME-XML gives no PhysicalSize" + axes[a] +
                                         "; spacing 1 taken along axis " + std::to_string(a),
                                     true});
            continue;
        }
        double v = 0;
        const double metres = metresPer(o.unit[a]);
        if (!wholeTextNumber(o.physical[a], v) || !(v > 0) || !std::isfinite(v) || !(metres > 0)) {
            mWarnings.push_back({where + ": its OME-XML gives PhysicalSize" + axes[a] + " " +
                                     o.physical[a] + " " + o.unit[a] +
                                     " (expected a positive length in a unit of length); "
                                     "spacing 1 taken along axis " +
                                     std::to_string(a),
                                 true});
            continue;
        }
        const double spacing = v * (metres / metresPer(base.empty() ? o.unit[a] : base));
        if (!(spacing > 0) || !std::isfinite(spacing)) {
            mWarnings.push_back({where + ": its OME-XML gives PhysicalSize" + axes[a] + " " +
                                     o.physical[a] + " " + o.unit[a] + ", which is " +
                                     numberText(spacing) + " " + base +
                                     " (expected a positive finite length); spacing 1 taken "
                                     "along axis " +
                                     std::to_string(a),
                                 true});
            continue;
        }
        if (base.empty()) base = o.unit[a];
        mSpacing[a] = spacing;
    }
}

SliceMap TiffSource::onlyOne(const std::string& where, std::uint64_t pages, bool folder)
{
    const std::string subject =
        (folder ? mPath + ": a folder of slices" : where + ": the file") +
        (mSamples > 1 ? " (of " + std::to_string(mSamples) + " samples a pixel)" : "");
    mSample = choose(subject, {{mPlanes.series, 1, "series", "--series"},
                               {mPlanes.channel, mSamples, "channel", "--channel"},
                               {mPlanes.frame, 1, "frame", "--frame"}})[1];
    SliceMap all;
    all.slices = pages;
    return all;
}

void TiffSource::openContiguous(TIFF* tif, const std::string& where, std::uint64_t images)
{
    const std::string says = where + ": its ImageJ description says " + std::to_string(images) +
                             " images, but it has one page";
    std::uint64_t imageBytes = 0;
    if (__builtin_mul_overflow(std::uint64_t(mFormat.width), mFormat.height, &imageBytes) ||
        __builtin_mul_overflow(imageBytes, mFormat.samples * sampleBytes(), &imageBytes))
        throw FormatError(says + " of " + std::to_string(mFormat.width) + "x" +
                          std::to_string(mFormat.height) + " pixels of " +
                          std::to_string(mFormat.samples * sampleBytes()) +
                          " bytes, 2^64 bytes or more an image");
    std::uint64_t *offsets = nullptr, *counts = nullptr;
    const tstrip_t strips = TIFFNumberOfStrips(tif);
    if (mFormat.compression != COMPRESSION_NONE || mFormat.tileHeight > 0 || mFormat.separate)
        throw FormatError(says +
                          (mFormat.tileHeight > 0 ? ", in tiles"
                           : mFormat.separate     ? ", its samples in planes of their own"
                                                  : ", compressed") +
                          " (ImageJ writes the images after it only uncompressed, in "
                          "strips, a pixel's samples together)");
    if (!TIFFGetField(tif, TIFFTAG_STRIPOFFSETS, &offsets) ||
        !TIFFGetField(tif, TIFFTAG_STRIPBYTECOUNTS, &counts) || strips == 0)
        throw FormatError(says + " without strip offsets");
    std::uint64_t total = 0;
    for (tstrip_t i = 0; i < strips; ++i) {
        if (offsets[i] != offsets[0] + total)
            throw FormatError(says +
                              " whose strips are not one block, so where the other "
                              "images lie is not known");
        total += counts[i];
    }
    if (total != imageBytes)
        throw FormatError(says + " whose strips hold " + std::to_string(total) +
                          " bytes (expected " + std::to_string(imageBytes) + ")");
    checkedVoxelCount({mFormat.width, mFormat.height, std::size_t(images)},
                      mFormat.samples * sampleBytes(), where);
    // Said now rather than when a conversion reaches the slice where the data end.
    std::error_code ec;
    const std::uint64_t fileBytes = std::filesystem::file_size(mPath, ec);
    if (!ec && (fileBytes < offsets[0] || (fileBytes - offsets[0]) / imageBytes < images))
        throw FormatError(
            where + ": its ImageJ description says " + std::to_string(images) + " images of " +
            std::to_string(imageBytes) + " bytes from byte " + std::to_string(offsets[0]) +
            " on, but the file ends early: its " + std::to_string(fileBytes) + " bytes hold " +
            std::to_string(fileBytes < offsets[0] ? 0 : (fileBytes - offsets[0]) / imageBytes));
    std::FILE* file = std::fopen(mPath.c_str(), "rb");
    if (!file) throw IoError(mPath + ": cannot open: " + std::strerror(errno));
    if (fseeko(file, off_t(offsets[0]), SEEK_SET) != 0) {
        std::fclose(file);
        throw IoError(mPath + ": cannot seek to its image data");
    }
    mContiguous = std::make_unique<detail::VoxelStream>(
        file, false, mPath, detail::VoxelStream::Layout{imageBytes * images, imageBytes, 0});
    mSwap = TIFFIsByteSwapped(tif) != 0;
}

}  // namespace brickcast::detail
