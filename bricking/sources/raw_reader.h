// SPDX-License-Identifier: MIT
// Raw volume files: a header of `offset` bytes to skip, then dims.x*dims.y*dims.z values, x
// fastest.
#pragma once

#include "sources/volume.h"

#include <array>
#include <string>

namespace brickcast {

enum class RawType { U8, U16, I16, F32 };
enum class Endian { Little, Big };

struct RawSpec {
    std::string path;
    Dims dims;
    RawType type = RawType::U8;
    Endian endian = Endian::Little;
    std::size_t offset = 0;  ///< header bytes to skip
    std::array<double, 3> spacing{1, 1, 1};
};

/// "u8", "u16", "i16", "f32". @throw ValueError listing the choices.
RawType parseRawType(const std::string& name);

/// Reads a raw volume. i16 is stored as f32 (exact). The file must hold exactly
/// offset + voxels*size bytes.
/// @throw IoError if unreadable; FormatError naming expected and actual byte counts on a mismatch;
/// ValueError for zero or overflowing dims.
Volume readRaw(const RawSpec& spec);

}  // namespace brickcast
