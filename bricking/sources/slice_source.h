// SPDX-License-Identifier: MIT
// Sources a conversion streams from: each delivers the volume as z-slabs, in order, so no source
// ever needs the whole volume in memory. Readers for raw, NRRD (Teem), NIfTI-1 (nifti2), TIFF
// (libtiff: a multi-page file or a folder of slices), OpenVDB grids, generators and in-core volumes.
#pragma once

#include "sources/raw_reader.h"
#include "sources/volume.h"
#include "core/error.h"

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace brickcast {

/// Voxels whose value the store cannot hold exactly: f32 stores round 32-bit integers beyond 2^24
/// and doubles to the nearest float. Sources count them as their slabs are read.
struct ConversionLoss {
    std::uint64_t inexactVoxels = 0;
    double maxError = 0;  ///< the largest |stored - source| among the voxels that stay finite
    /// Finite source values beyond the range of f32 (doubles, or integers times a scaling
    /// slope), stored as +-Inf; counted in inexactVoxels too.
    std::uint64_t overflowVoxels = 0;
    /// @p count voxels of value @p source, stored as @p stored.
    void add(double source, float stored, std::uint64_t count = 1);
};

/// Where a volume sits in its source's physical space: world = origin + axes * (index * spacing).
struct Orientation {
    std::array<double, 9> axes{1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< unit column vectors, row-major
    std::array<double, 3> origin{0, 0, 0};
};

/// What a source's header held that could not be taken as it stands, and what was taken instead
/// (a NIfTI dim of 0 read as 1, a pixdim of NaN as spacing 1), or a doubt about the slices a
/// folder holds (numbers that skip). The conversion goes on; convert prints each one.
struct SourceWarning {
    std::string text;      ///< names the file and the field or files, and what was taken
    bool spacing = false;  ///< about the voxel spacing only (moot where --spacing replaces it)
};

class SliceSource {
public:
    virtual ~SliceSource() = default;
    virtual Dims dims() const = 0;
    /// The value type the store keeps (u8, u16 or f32; other source types become f32).
    virtual ValueType type() const = 0;
    virtual std::array<double, 3> spacing() const { return {1, 1, 1}; }
    virtual Orientation orientation() const { return {}; }
    virtual std::string description() const = 0;
    /// What was taken in place of header values that could not be used, known once opened.
    virtual std::vector<SourceWarning> warnings() const { return {}; }
    /// What the slabs read so far lost in the conversion to the store's type.
    virtual ConversionLoss loss() const { return {}; }
    /// Writes slices [z0, z0 + count) to @p out (nx*ny*count values, x fastest). Slabs are asked
    /// for in increasing z. @throw IoError / FormatError naming the file.
    virtual void readSlab(std::size_t z0, std::size_t count, float* out) = 0;
    /// Whether readRows reads only the rows it is asked for, in any order: a conversion that
    /// cannot hold whole slices then reads such a source band by band, where it copies any other
    /// source to a temporary file first (docs/brick-store.md, Memory).
    virtual bool readsRows() const { return false; }
    /// Writes rows [y0, y1) of slices [z0, z0 + count) to @p out (nx*(y1-y0)*count values, x
    /// fastest); only where readsRows(). @throw IoError / FormatError naming the file.
    virtual void readRows(std::size_t /*z0*/, std::size_t /*count*/, std::size_t /*y0*/,
                          std::size_t /*y1*/, float* /*out*/)
    {
        throw InvariantError(description() + ": reads whole slices only, in order");
    }
};

/// "marschner-lobb:1024", "ct-solid:256x256x128", "sdf" (default size); optional ":u8"/":u16"/":f32" last.
/// @throw ValueError naming the spec and what was expected.
std::unique_ptr<SliceSource> openGeneratorSource(const std::string& spec);
std::unique_ptr<SliceSource> openRawSource(const RawSpec& spec);
/// Which volume of a file of several series, channels or time points to convert: numbers from
/// 0, as Bio-Formats counts them. One left unset is the only one there is: a file of several is
/// refused, naming the option that chooses (--series, --channel, --frame).
struct VolumeChoice {
    std::optional<std::uint64_t> series;   ///< an OME-TIFF's <Image>
    /// OME's C, an ImageJ hyperstack's channel, a sample of RGB pixels, a NIfTI vector's
    /// component (dim[5]), a NRRD's component (its vector, colour or list axis)
    std::optional<std::uint64_t> channel;
    /// OME's T, an ImageJ hyperstack's frame, a NIfTI time point (dim[4]), a NRRD's time point
    std::optional<std::uint64_t> frame;
    bool any() const { return series || channel || frame; }
};

/// .nrrd / .nhdr with raw or gzip encoding: a 3D NRRD, or of one with vector (or colour, list,
/// tensor) and time axes besides its three of space, the volume of the component and time point
/// @p choice gives (--channel and --frame).
/// @throw FormatError for other encodings or types, for axes that cannot be told apart, and for a
/// file of several components or time points without a choice.
std::unique_ptr<SliceSource> openNrrdSource(const std::string& path,
                                            const VolumeChoice& choice = {});
/// .nii / .nii.gz (NIfTI-1 or -2): of a 4D or 5D file, the 3D volume of the time point (dim[4])
/// and vector component (dim[5]) @p choice gives. @throw FormatError for unsupported datatypes,
/// for a file of several time points or components without a choice, or beyond dim[5].
std::unique_ptr<SliceSource> openNiftiSource(const std::string& path,
                                             const VolumeChoice& choice = {});

/// A multi-page TIFF, or a folder whose .tif/.tiff files are the slices, in the order of the
/// numbers in their names (slice2 before slice10). A file's pages are its slices, or, for an
/// ImageJ hyperstack or an OME-TIFF, the z planes of the series, channel and time point
/// @p planes chooses.
/// @throw FormatError when pages differ in size or sample format, or @p planes chooses planes
/// the file does not have; ValueError when @p planes chooses any for a folder.
std::unique_ptr<SliceSource> openTiffSource(const std::string& path,
                                            const VolumeChoice& planes = {});
/// A float or double grid of an OpenVDB file (fog volume or level set), over its active bounding box.
/// @throw FormatError listing the grids the file has when @p grid is absent.
std::unique_ptr<SliceSource> openVdbSource(const std::string& path, const std::string& grid);
/// An in-core volume (tests, and the render path's dense volumes).
std::unique_ptr<SliceSource> volumeSource(const Volume& volume);
/// The kind of source openSourceFile opens for a path (by its name; a folder holds TIFF slices).
enum class SourceKind { Raw, Nrrd, Nifti, Tiff, TiffFolder, Vdb };
SourceKind sourceKind(const std::string& path);
/// For messages: "a NRRD file", "a folder of TIFF slices", ...; "a raw file".
const char* sourceKindText(SourceKind kind);
/// Whether a source of @p kind may hold several volumes, which a VolumeChoice (--series,
/// --channel, --frame) chooses among: TIFF files and folders, NIfTI and NRRD.
bool choosesVolumes(SourceKind kind);
/// A source chosen by the file name: .nrrd/.nhdr, .nii/.nii.gz/.hdr, .tif/.tiff or a folder of
/// TIFF slices, .vdb (with @p grid); nullptr for any other name (raw files need their layout).
/// @p planes: for a TIFF file (openTiffSource).
/// @throw ValueError for a .vdb without a grid name, or @p planes for a source not a TIFF, and
/// whatever the reader throws.
std::unique_ptr<SliceSource> openSourceFile(const std::string& path, const std::string& grid = {},
                                            const VolumeChoice& planes = {});

/// Reads a whole source into a Volume (small sources only: tests and in-core rendering).
Volume readWholeSource(SliceSource& source);

}  // namespace brickcast
