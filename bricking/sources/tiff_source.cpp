// SPDX-License-Identifier: MIT
// TIFF stacks via libtiff: a multi-page file (one directory per slice) or a folder whose
// .tif/.tiff files, in the order of the numbers in their names, are the slices. Every page must
// have the size, sample format and samples a pixel of the first, in strips or tiles. Of pixels of
// several samples (RGB), the one the chosen channel names is read. Slices are read one at a
// time, whole or (for a conversion in bands) some of their rows. This file opens the file or the
// folder's files and finds their pages; tiff_source.h names the files of the other parts.
#include "sources/tiff_source.h"

#include "core/error.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

namespace brickcast {

namespace detail {

TiffSource::TiffSource(const std::string& path, const VolumeChoice& planes)
    : mPath(path), mPlanes(planes)
{
    TIFFSetWarningHandler(quietTiff);
    TIFFSetErrorHandler(quietTiff);
    namespace fs = std::filesystem;
    if (fs::is_directory(path)) {
        // Hidden files are no slices (macOS writes "._name.tif" beside each file it copies).
        std::vector<std::string> names;
        for (const auto& e : fs::directory_iterator(path)) {
            const std::string name = e.path().filename().string();
            const std::string ext = lowered(e.path().extension().string());
            if ((ext == ".tif" || ext == ".tiff") && name[0] != '.') names.push_back(name);
        }
        if (names.empty()) throw FormatError(path + ": folder holds no .tif or .tiff slices");
        mFiles = orderSlices(path, names, mWarnings);
        for (std::size_t i = 0; i < mFiles.size(); ++i) {
            TiffPtr slice = openTiff(mFiles[i]);
            check(slice.get(), mFiles[i], i);
            // A folder holds one slice a file: the later pages of a stack would be lost,
            // and so would the images of a stack ImageJ wrote with one directory.
            const auto ij = imageJFields(descriptionOf(slice.get()));
            const auto images = ij.find("images");
            const bool stack = TIFFReadDirectory(slice.get());
            if (stack || (images != ij.end() && std::strtod(images->second.c_str(), nullptr) > 1))
                throw FormatError(mFiles[i] +
                                  (stack ? ": holds more than one page"
                                         : ": an ImageJ stack of " + images->second + " images") +
                                  ", but a folder of TIFF slices takes one page a file "
                                  "(convert each stack file on its own)");
        }
        // Of slices of several samples a pixel (RGB), a channel is one of them.
        if (planes.series || planes.frame ||
            (planes.channel.value_or(0) > 0 && mFormat.samples == 1))
            throw ValueError(path +
                             ": is a folder of TIFF slices, one a file; a series, channel or "
                             "frame is chosen in one TIFF file (--series, --channel, "
                             "--frame), and a channel also among the samples of a pixel of "
                             "slices of several (RGB)");
        mSamples = mFormat.samples;
        mDims.z = mFiles.size();
        applyDescription(openTiff(mFiles[0]).get(), mFiles[0], mFiles.size(), true);
        // (a folder's slices are its files)
    } else {
        // Where each page's directory lies, so that a page is read from there: libtiff finds
        // page k by walking the k directories before it.
        mMulti = openTiff(path);
        mDirectories = directoriesOf(mMulti.get(), path);
        const std::size_t pages = mDirectories.size();
        mSamples = samplesOf(page(0));
        mPages = applyDescription(mMulti.get(), path, pages, false);
        // The pages of the slices must match the first (those of other series, channels
        // or frames may differ).
        if (!mContiguous)
            for (std::uint64_t z = 0; z < mPages.slices; ++z)
                check(page(mPages[z], mPages.fileOf(z)), pageName(z), z);
        // The XML's size of a plane is said where the pages (of another file of its set,
        // it may be) differ from it; the pages' is taken, as they hold the data.
        if (mOmeSize[0] && mOmeSize[1] &&
            (mFormat.width != mOmeSize[0] || mFormat.height != mOmeSize[1]))
            mWarnings.push_back({pageName(0) + ": is " + std::to_string(mFormat.width) + "x" +
                                 std::to_string(mFormat.height) + ", but its OME-XML gives SizeX " +
                                 std::to_string(mOmeSize[0]) + " and SizeY " +
                                 std::to_string(mOmeSize[1]) + "; the pages' size is taken"});
        // The channel was chosen for pixels of mSamples samples.
        if (mFormat.samples != mSamples)
            throw FormatError(pageName(0) + ": holds " +
                              detail::counted(mFormat.samples, "sample") + " a pixel, where " +
                              mSamplesFrom + " gives " + std::to_string(mSamples));
        mDims.z = std::size_t(mPages.slices);
    }
    if (!mChosen.empty()) mChosen += ")";
    mDims.x = mFormat.width;
    mDims.y = mFormat.height;
    checkedVoxelCount(mDims, detail::sampleSize(mFormat.type), path);
}

void TiffSource::check(TIFF* tif, const std::string& where, std::size_t index)
{
    const PageFormat f = pageFormat(tif, where);
    if (index == 0) {
        mFormat = f;
    } else if (f.width != mFormat.width || f.height != mFormat.height || f.type != mFormat.type ||
               f.samples != mFormat.samples || f.separate != mFormat.separate) {
        const std::string other = f.type != mFormat.type           ? "sample type"
                                  : f.samples != mFormat.samples   ? "samples a pixel"
                                  : f.separate != mFormat.separate ? "planar configuration"
                                                                   : "";
        throw FormatError(where + ": page is " + std::to_string(f.width) + "x" +
                          std::to_string(f.height) + " but the first is " +
                          std::to_string(mFormat.width) + "x" + std::to_string(mFormat.height) +
                          (other.empty() ? "" : " (and its " + other + " differs)"));
    }
}

std::vector<std::uint64_t> TiffSource::directoriesOf(TIFF* tif, const std::string& path)
{
    std::vector<std::uint64_t> directories;
    do directories.push_back(TIFFCurrentDirOffset(tif));
    while (TIFFReadDirectory(tif));
    if (nextDirectory(tif, path, directories.back()) != 0)
        mWarnings.push_back({path + ": the directory after page " +
                             std::to_string(directories.size() - 1) +
                             " cannot be read (or is one read before); the file is taken to "
                             "end with that page"});
    return directories;
}

TIFF* TiffSource::page(std::uint64_t p, std::uint32_t file)
{
    TIFF* tif = mMulti.get();
    const std::vector<std::uint64_t>* directories = &mDirectories;
    const std::string* path = &mPath;
    if (file > 0) {
        OtherFile& o = other(file);
        tif = o.tif.get();
        directories = &o.directories;
        path = &o.path;
        if (p >= directories->size())
            throw FormatError(o.path + " page " + std::to_string(p) + ": is beyond its " +
                              detail::counted(directories->size(), "page") + " (the OME-XML of " +
                              mPath + " places a plane there)");
    }
    if (p >= directories->size() || !TIFFSetSubDirectory(tif, (*directories)[p]))
        throw FormatError(*path + " page " + std::to_string(p) + ": cannot be read");
    asRgb(tif);
    return tif;
}

std::string TiffSource::pageName(std::uint64_t z) const
{
    const std::uint32_t file = mPages.fileOf(z);
    return (file ? mOthers[file - 1].path : mPath) + " page " + std::to_string(mPages[z]);
}

TiffSource::OtherFile& TiffSource::other(std::uint32_t file)
{
    OtherFile& o = mOthers.at(file - 1);
    o.used = ++mUses;
    if (o.tif) return o;
    // A set may hold a file a plane: of the files open, the one least recently read is
    // closed, so that no more than mOpenOthers are (it is opened again where read again).
    std::size_t open = 0;
    OtherFile* oldest = nullptr;
    for (OtherFile& k : mOthers)
        if (k.tif) {
            ++open;
            if (!oldest || k.used < oldest->used) oldest = &k;
        }
    if (open >= mOpenOthers) oldest->tif.reset();
    // Opened again: its header only ("h"; its pages' directories are known).
    const bool again = !o.directories.empty();
    errno = 0;
    TiffPtr tif(TIFFOpen(o.path.c_str(), again ? "rDh" : "rD"));  // as openTiff() does
    if (!tif) {
        // (libtiff sets errno of its own for a file that is no TIFF)
        const int cause = errno;
        std::error_code ec;
        const bool system = cause == EMFILE || cause == ENFILE || cause == EACCES || cause == EIO ||
                            cause == ENOMEM;
        throw IoError(mPath + ": its OME-XML puts planes in " + o.path +
                      ", which cannot be opened as a TIFF (" +
                      (!std::filesystem::exists(o.path, ec) ? "no such file"
                       : system                             ? std::strerror(cause)
                                                            : "not a TIFF libtiff reads") +
                      "; expected the files of the set side by side)");
    }
    if (again) {
        o.tif = std::move(tif);
        return o;  // checked when first opened
    }
    if (!o.uuid.empty()) {
        const char* text = descriptionOf(tif.get());
        const std::string own =
            text && std::strstr(text, kOmeNamespace) ? detail::omeRootUuid(text) : "";
        if (!own.empty() && lowered(own) != lowered(o.uuid))
            throw FormatError(o.path + ": its OME-XML gives it UUID " + own + ", but " + mPath +
                              "'s puts planes in it as " + o.uuid +
                              " (expected the files of one set)");
    }
    o.directories = directoriesOf(tif.get(), o.path);
    o.tif = std::move(tif);
    return o;
}

}  // namespace detail

std::unique_ptr<SliceSource> openTiffSource(const std::string& path, const VolumeChoice& planes)
{
    return std::make_unique<detail::TiffSource>(path, planes);
}

}  // namespace brickcast
