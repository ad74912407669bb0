// SPDX-License-Identifier: MIT
// A volume written out as one raw file: dims.x*dims.y*dims.z values, x fastest, little endian,
// no header, in the source's value type (u8, u16 or f32). It is what a raw scene volume
// (docs/scenes.md) or another program reads, and holds the voxels a store of the same source
// holds at level 0. The file is streamed slab by slab and written atomically.
#pragma once

#include "sources/slice_source.h"

#include <string>

namespace brickcast {

struct RawWriteOptions {
    bool force = false;                             ///< replace an existing file
    bool progress = true;                           ///< show progress for long writes
    std::size_t slabBytes = std::size_t(64) << 20;  ///< floats read at a time (at least a slice)
};

struct RawWriteReport {
    std::string source;  ///< the source's description
    Dims dims;
    ValueType type = ValueType::F32;
    std::array<double, 3> spacing{1, 1, 1};
    double valueMin = 0, valueMax = 0;  ///< over finite voxels (0, 0 when none is)
    std::uint64_t nonFinite = 0;        ///< NaN and +-Inf voxels, written as they are
    std::uint64_t bytes = 0;
    double seconds = 0;
    ConversionLoss loss;  ///< source voxels f32 does not hold exactly
};

/// Streams @p source into the raw file @p path.
/// @throw ValueError when @p path exists and force is not set; IoError when it cannot be written
/// (or is a folder); whatever reading the source throws.
RawWriteReport writeRaw(SliceSource& source, const std::string& path,
                        const RawWriteOptions& options = {});

}  // namespace brickcast
