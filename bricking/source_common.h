// SPDX-License-Identifier: MIT
// Shared by the format readers: converting a slab of typed samples to float, and a reader of a
// contiguous stream of voxels (plain file or gzip) that slabs are taken from in order.
#pragma once

#include "bricking/slice_source.h"

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace brickcast::detail {

/// The sample types the readers understand.
enum class SampleType { U8, I8, U16, I16, U32, I32, F32, F64 };
std::size_t sampleSize(SampleType t);
/// u8 and u16 are kept; every other type is stored as f32.
ValueType storeType(SampleType t);
/// A linear map applied to samples before they become floats (NIfTI's scl_slope, scl_inter).
struct Scaling {
    double slope = 1, intercept = 0;
};
/// Converts @p n samples at @p in (byte-swapped first when @p swap), mapped by @p scaling when
/// given, to float, rounding once, and counts in @p loss the values that do not convert exactly.
void toFloat(SampleType t, bool swap, std::uint8_t* in, std::size_t n, float* out,
             ConversionLoss& loss, const Scaling* scaling = nullptr);

/// A sequential voxel stream: plain (FILE*) or gzip (zlib), read in slab-sized chunks.
class VoxelStream {
public:
    /// Takes ownership of @p file, already positioned at the first voxel.
    VoxelStream(std::FILE* file, bool gzip, std::string name);
    ~VoxelStream();
    VoxelStream(const VoxelStream&) = delete;
    VoxelStream& operator=(const VoxelStream&) = delete;
    /// @throw FormatError naming the file when fewer than @p bytes remain.
    void read(void* out, std::size_t bytes);

private:
    std::FILE* mFile;
    void* mGz = nullptr;
    std::string mName;
};

}  // namespace brickcast::detail
