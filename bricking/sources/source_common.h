// SPDX-License-Identifier: MIT
// Shared by the format readers: converting a slab of typed samples to float, and a reader of a
// contiguous stream of voxels (plain file or gzip) that slabs are taken from in order.
#pragma once

#include "sources/slice_source.h"

#include <array>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include <sys/types.h>

namespace brickcast::detail {

/// "2 channels", "1 time point": @p n and @p noun, plural but for 1 ("series" is its own).
std::string counted(std::uint64_t n, const std::string& noun);

/// One count a file's volume is chosen from: the channels, frames or series it holds.
struct VolumePick {
    const std::optional<std::uint64_t>& given;  ///< from a VolumeChoice
    std::uint64_t n;
    const char* noun;    ///< "channel"
    const char* option;  ///< "--channel"
};

/// The one of each of @p picks that the volume is: the one given, or the only one; appended to
/// @p chosen (" (channel 1 of 3, frame 0 of 2", for a description; the caller closes it) where
/// there are several. @throw FormatError (of @p subject, "FILE: an OME-TIFF") naming every
/// option that must choose, with its range, where there are several and none is given, or the
/// count where the one given is not there.
std::vector<std::uint64_t> chooseVolume(const std::string& subject,
                                        std::initializer_list<VolumePick> picks,
                                        std::string& chosen);

/// The sample types the readers understand.
enum class SampleType { U8, I8, U16, I16, U32, I32, F32, F64 };
std::size_t sampleSize(SampleType t);
/// Whether every sample of @p t is exactly a float (8/16-bit integers, f32): such samples can be
/// read twice without counting a loss twice.
bool exactInFloat(SampleType t);
/// u8 and u16 are kept; every other type is stored as f32.
ValueType storeType(SampleType t);
/// A linear map applied to samples before they become floats (NIfTI's scl_slope, scl_inter),
/// its results below 0 made 0 where clipped (ImageJ's zeroclip).
struct Scaling {
    double slope = 1, intercept = 0;
    bool clipBelowZero = false;
};
/// Converts @p n samples at @p in (byte-swapped first when @p swap), mapped by @p scaling when
/// given, to float, rounding once, and counts in @p loss the values that do not convert exactly.
void toFloat(SampleType t, bool swap, std::uint8_t* in, std::size_t n, float* out,
             ConversionLoss& loss, const Scaling* scaling = nullptr);

/// A sequential voxel stream: plain (FILE*) or gzip (zlib), read in slab-sized chunks. It knows
/// how many bytes it must hold and where they sit in the volume, so a short stream is reported
/// by the slice where its data end.
class VoxelStream {
public:
    struct Layout {
        std::uint64_t bytes = 0;       ///< the voxel bytes this stream must hold
        std::uint64_t sliceBytes = 1;  ///< bytes of one z-slice of the volume
        std::uint64_t firstByte = 0;   ///< the volume byte its first byte is (detached parts)
        /// Bytes from a slice's first voxel to the end of its last, where other samples lie
        /// between slices (0: slices lie side by side, sliceBytes each).
        std::uint64_t sliceSpan = 0;
    };
    /// Takes ownership of @p file, positioned at the first byte of the (compressed) stream; on a
    /// throw it is closed. @throw IoError when gzip decoding cannot start.
    VoxelStream(std::FILE* file, bool gzip, std::string name, Layout layout);
    ~VoxelStream();
    VoxelStream(const VoxelStream&) = delete;
    VoxelStream& operator=(const VoxelStream&) = delete;
    /// Steps over @p bytes before the voxels (a header inside the decompressed data, the volumes
    /// before the one read): sought past in a plain file, read through in others.
    /// @throw FormatError naming the file when the stream ends first.
    void skip(std::uint64_t bytes);
    /// @throw FormatError naming the file and the slice where the data end when fewer than
    /// @p bytes remain, or what zlib or the system said when the data cannot be read.
    void read(void* out, std::size_t bytes);
    /// Steps over @p bytes of voxels that are not wanted (they count as read): small gaps are
    /// read through, larger ones in a plain file sought past.
    /// @throw FormatError as read does where the data end within them; Interrupted where an
    /// interrupt is asked for while a long gap is read.
    void pass(std::uint64_t bytes);
    /// The voxel bytes read (or passed) so far.
    std::uint64_t consumed() const { return mConsumed; }
    /// Whether readAt works: a regular file (gzip data, pipes and devices are read in order).
    bool seekable() const { return mSeekable; }
    /// Reads @p bytes from voxel byte @p at (counted from where the stream started), without
    /// moving the stream; only where seekable(). @throw FormatError naming the file and the slice
    /// where the data end when fewer remain.
    void readAt(std::uint64_t at, void* out, std::size_t bytes);

private:
    /// The error for data that end after @p found voxel bytes: the first slice they do not hold
    /// whole.
    FormatError endOfData(std::uint64_t found) const;
    /// The bytes of a plain file after the position it stands at; none where they are not known.
    std::optional<std::uint64_t> bytesLeft() const;
    /// Up to @p bytes into @p out; fewer only at the end of the data.
    std::size_t readSome(std::uint8_t* out, std::size_t bytes);

    std::FILE* mFile;
    void* mGz = nullptr;
    std::string mName;
    Layout mLayout;
    std::uint64_t mConsumed = 0;
    std::uint64_t mSkipped = 0;  ///< bytes stepped over before the voxels
    off_t mStart = 0;            ///< seekable files: where in the file the voxels start
    bool mSeekable = false;
};

/// Completes a frame of which only the columns @p usable marks are axes (unit vectors; row-major
/// as Orientation holds them): each other column becomes a unit vector perpendicular to the
/// axes before it, the cross product of the two others where both are axes and not parallel (a
/// right-handed frame), else the first index axis not in their span: the frame is singular only
/// where the axes given are parallel.
void completeAxes(std::array<double, 9>& axes, std::array<bool, 3> usable);

/// Rows [y0, y1) of slices [z0, z0 + count) of a seekable stream of @p t samples of a volume of
/// @p d, as floats (x fastest): one VoxelStream::readAt per slice, into @p buf, then toFloat
/// (mapped by @p scaling when given).
void readRowsAt(VoxelStream& stream, SampleType t, bool swap, const Dims& d, std::size_t z0,
                std::size_t count, std::size_t y0, std::size_t y1, std::vector<std::uint8_t>& buf,
                float* out, ConversionLoss& loss, const Scaling* scaling = nullptr);

}  // namespace brickcast::detail
