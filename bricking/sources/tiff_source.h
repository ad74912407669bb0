// SPDX-License-Identifier: MIT
// The TIFF source (openTiffSource), private to bricking/sources. Its parts: opening the file or
// the folder's files and their pages (tiff_source.cpp), what the first page's description says
// of the stack: ImageJ's fields, OME-XML's series, channels and time points, the voxel size
// (tiff_description.cpp), and reading the pixels of rows, strips and tiles (tiff_pixels.cpp).
#pragma once

#include "sources/slice_source.h"
#include "sources/source_common.h"
#include "sources/tiff_page.h"
#include "sources/tiff_stack.h"

#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace brickcast::detail {

/// The page of each slice of a multi-page file (of a stack ImageJ wrote in one directory, the
/// image): first + stride * z, or listed (an OME-TIFF's TiffData place planes on any page).
struct SliceMap {
    std::uint64_t slices = 0, first = 0, stride = 1;
    std::vector<std::uint64_t> listed;  ///< where not empty, the page of each slice
    /// Where not empty, the file of each slice: 0 this one, k the other file k of its OME set.
    std::vector<std::uint32_t> file;
    std::uint64_t operator[](std::uint64_t z) const
    {
        return listed.empty() ? first + stride * z : listed[z];
    }
    std::uint32_t fileOf(std::uint64_t z) const { return file.empty() ? 0 : file[z]; }
};

class TiffSource final : public SliceSource {
public:
    TiffSource(const std::string& path, const VolumeChoice& planes);
    Dims dims() const override { return mDims; }
    ValueType type() const override
    {
        return mScaled ? ValueType::F32 : detail::storeType(mFormat.type);
    }
    std::array<double, 3> spacing() const override { return mSpacing; }
    std::string description() const override
    {
        return "tiff " + mPath + mChosen +
               (mOthers.empty()
                    ? ""
                    : " and " + detail::counted(mOthers.size(), "other file") + " of its set");
    }
    ConversionLoss loss() const override { return mLoss; }
    std::vector<SourceWarning> warnings() const override { return mWarnings; }

    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        readRows(z0, count, 0, mDims.y, out);
    }

    /// Rows of a page are read on their own where the page is uncompressed in strips (libtiff
    /// seeks to a row), or in strips or tiles of at most 16 rows (each strip or row of tiles a
    /// band touches is decoded); only for samples that are exact floats (a band's apron rows are
    /// read twice, so no loss may be counted twice). Judged by the first page; any page reads its
    /// rows either way.
    bool readsRows() const override;

    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override;

private:
    // The file or files and their pages (tiff_source.cpp).

    /// Takes the format of page @p index (@p where) where it is the first, or refuses one that
    /// differs from the first's.
    void check(TIFF* tif, const std::string& where, std::size_t index);

    /// Where each page's directory of @p tif (file @p path) lies, so that a page is read from
    /// there (libtiff finds page k by walking the k directories before it). libtiff ends the
    /// pages where a directory cannot be read, or one repeats: said.
    std::vector<std::uint64_t> directoriesOf(TIFF* tif, const std::string& path);

    /// The multi-page file (@p file 0), or the other file @p file of its OME set, at page @p p.
    /// @throw FormatError where that directory cannot be read or is beyond the file's pages.
    TIFF* page(std::uint64_t p, std::uint32_t file = 0);

    /// "FILE page P" of slice @p z of a multi-page file (FILE: this one or the other of its set
    /// that holds it).
    std::string pageName(std::uint64_t z) const;

    /// A file of a multi-file OME-TIFF set that holds chosen planes.
    struct OtherFile {
        std::string path;  ///< beside mPath
        std::string uuid;  ///< the UUID the TiffData give it ("" where none)
        TiffPtr tif;       ///< open while planes are read from it (see other())
        std::vector<std::uint64_t> directories;  ///< found the first time it is opened
        std::uint64_t used = 0;                  ///< when it was last read (mUses)
    };
    /// Other files open at once, at most: half the descriptors the process may open, and 64 at
    /// least.
    const std::size_t mOpenOthers = [] {
        rlimit limit{};
        const bool known = getrlimit(RLIMIT_NOFILE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY;
        return std::max<std::size_t>(64, known ? std::size_t(limit.rlim_cur / 2) : 512);
    }();

    /// Other file @p file (from 1), opened the first time. @throw IoError where it cannot be
    /// opened, FormatError where its own OME-XML gives it another UUID than the TiffData do.
    OtherFile& other(std::uint32_t file);

    // What the first page's description says (tiff_description.cpp).

    /// Takes what the first page's description says of the stack, where it is ImageJ's or
    /// OME-XML: any other description (and any other TIFF's resolution, a print size) says
    /// nothing of the voxel size, nor of channels. @p pages: those of the file, or the files of
    /// folder @p folder. @return the page (of a stack ImageJ wrote in one directory, the image)
    /// of each slice: the pages in order, or the z planes mPlanes chooses.
    SliceMap applyDescription(TIFF* tif, const std::string& where, std::size_t pages, bool folder);

    /// Takes what an ImageJ description states (ImageJ and Fiji write it, and tifffile for
    /// ImageJ): the voxel size (XResolution and YResolution are pixels per unit, spacing= the z
    /// step, in the same unit), a straight-line value calibration (cf=0: c0 + c1 * value, as
    /// ImageJ keeps signed 16-bit data), and the counts: of a hyperstack's channels and frames
    /// (its pages interleave them with the slices; mPlanes chooses one of each), and of the
    /// images, which finds those of a stack ImageJ wrote with one directory only (over 4 GiB:
    /// the images follow the first one).
    SliceMap applyImageJ(TIFF* tif, const char* text, const std::string& where, std::size_t pages,
                         bool folder);

    /// The value of count @p key of ImageJ description @p field, where it is a whole number of at
    /// least 1; else @p fallback, said where the key is given (ImageJ ignores a count it cannot
    /// use, taking 1).
    std::uint64_t imageJCount(std::map<std::string, std::string>& field, const char* key,
                              std::uint64_t fallback, const std::string& where);

    /// The slices of an ImageJ hyperstack of @p channels channels and @p frames frames in
    /// @p images images: the z planes of the channel and frame mPlanes chooses.
    SliceMap imageJHyperstack(std::map<std::string, std::string>& field, const std::string& where,
                              std::uint64_t channels, std::uint64_t frames, std::uint64_t images);

    /// The voxel size an ImageJ description and the page's resolution give.
    void imageJSpacing(TIFF* tif, std::map<std::string, std::string>& field,
                       const std::string& where, bool folder);

    /// The straight-line value calibration (cf=0) an ImageJ description gives, where ImageJ
    /// applies one.
    void imageJCalibration(std::map<std::string, std::string>& field, const std::string& where);

    /// Takes what an OME-TIFF's OME-XML says: for a file, the z planes of the series, channel
    /// and time point mPlanes chooses (a file of several is refused without a choice), on the
    /// pages its TiffData give, and the voxel size (PhysicalSizeX/Y/Z, in one unit: the x unit
    /// where they differ). A folder's files each describe the whole set: there channels or
    /// time points are a warning. XML that does not parse is a warning too.
    SliceMap applyOme(const char* text, const std::string& where, std::size_t pages, bool folder);

    /// The voxel size an OME-XML's PhysicalSizeX/Y/Z give, in one unit (the first's where their
    /// units differ); an axis of no size among axes of one is said.
    void omeSpacing(const OmeImage& o, const std::string& where, bool folder);

    /// Takes the other files of an OME set that hold chosen planes, beside this one.
    /// @throw FormatError for a name that is not a file's beside it.
    void addOtherFiles(const std::vector<OmePlanes::Other>& others, const std::string& where);

    /// A file whose description says nothing of series, channels or frames holds one of each,
    /// or, of pixels of several samples, a channel a sample (as do the slices of a folder).
    SliceMap onlyOne(const std::string& where, std::uint64_t pages, bool folder);

    using Pick = detail::VolumePick;
    std::vector<std::uint64_t> choose(const std::string& subject, std::initializer_list<Pick> picks)
    {
        return detail::chooseVolume(subject, picks, mChosen);
    }

    /// The images of a stack ImageJ wrote with one directory: uncompressed, each right after
    /// the one before, from the first page's data on. @throw FormatError where the first page's
    /// data are compressed or not one block, as no other layout says where the rest lie.
    void openContiguous(TIFF* tif, const std::string& where, std::uint64_t images);

    // Reading pixels (tiff_pixels.cpp).

    /// Whether the calibration maps every 8- or 16-bit sample to a float exactly (ImageJ's
    /// signed 16-bit: c0 = -32768, c1 = 1), so that a band's rows read twice count no loss.
    bool exactScaling() const;

    /// Rows [y0, y1) of a tiled page into @p page: each tile of the rows of tiles they touch is
    /// decoded whole (libtiff decodes a tile at once), one at a time, and its part of the rows
    /// put in place. pageFormat bounds a tile (by the page, or 4096 a side).
    void readTiledRows(TIFF* tif, const std::string& where, std::size_t y0, std::size_t y1,
                       float* page, const detail::Scaling* scaling);

    /// Rows [y0, y1) of a page in strips into @p page: row by row where it is uncompressed or
    /// all its rows are read, else each strip the rows touch decoded whole.
    void readStripRows(TIFF* tif, const std::string& where, std::size_t y0, std::size_t y1,
                       float* page, const detail::Scaling* scaling);

    std::size_t sampleBytes() const { return detail::sampleSize(mFormat.type); }

    /// The plane libtiff reads a page's rows, strips or tiles from: the chosen sample's where
    /// each sample has a plane of its own, else the one plane.
    std::uint16_t chosenPlane() const { return mFormat.separate ? std::uint16_t(mSample) : 0; }

    /// The chosen sample of each of @p n pixels from @p pixels: @p pixels itself where a pixel
    /// is one sample (or a plane holds one sample of each), else copied out, one after another.
    std::uint8_t* chosen(std::uint8_t* pixels, std::size_t n);

    std::string mPath;
    VolumeChoice mPlanes;
    std::uint64_t mSamples = 1;  ///< of a pixel of the slices, as the channel was chosen for
    std::string mSamplesFrom = "page 0";      ///< what says mSamples
    std::array<std::uint64_t, 2> mOmeSize{};  ///< SizeX and SizeY of an OME-TIFF's (0: none)
    std::uint64_t mSample = 0;                ///< the chosen channel's sample of a pixel
    std::string mChosen;  ///< for description(): " (channel 1 of 3, ...)", as chosen
    SliceMap mPages;      ///< a multi-page file's
    std::vector<std::string> mFiles;
    std::vector<SourceWarning> mWarnings;
    TiffPtr mMulti;                           ///< a multi-page file, open for the source's life
    std::vector<std::uint64_t> mDirectories;  ///< where its pages' directories lie
    std::vector<OtherFile> mOthers;           ///< of its OME set, that hold chosen planes
    std::uint64_t mUses = 0;                  ///< reads of other files, for OtherFile::used
    /// The images of an ImageJ stack written with one directory (openContiguous).
    std::unique_ptr<detail::VoxelStream> mContiguous;
    bool mSwap = false;  ///< mContiguous's samples are of the other byte order
    std::array<double, 3> mSpacing{1, 1, 1};
    detail::Scaling mScaling;
    bool mScaled = false;
    PageFormat mFormat;
    ConversionLoss mLoss;
    Dims mDims;
    std::vector<std::uint8_t> mRow;
    std::vector<std::uint8_t> mTiles;   ///< one tile of a tiled page
    std::vector<std::uint8_t> mPicked;  ///< the chosen samples of a row's pixels
};

}  // namespace brickcast::detail
