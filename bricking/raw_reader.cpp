// SPDX-License-Identifier: MIT
#include "bricking/raw_reader.h"

#include "core/error.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <vector>

namespace brickcast {

RawType parseRawType(const std::string& name)
{
    if (name == "u8") return RawType::U8;
    if (name == "u16") return RawType::U16;
    if (name == "i16") return RawType::I16;
    if (name == "f32") return RawType::F32;
    throw ValueError("unknown raw type '" + name + "' (expected u8, u16, i16 or f32)");
}

Volume readRaw(const RawSpec& spec)
{
    const std::size_t size = spec.type == RawType::U8 ? 1 : spec.type == RawType::F32 ? 4 : 2;
    const std::size_t n = checkedVoxelCount(spec.dims, size, spec.path);
    std::ifstream in(spec.path, std::ios::binary | std::ios::ate);
    if (!in) throw IoError(spec.path + ": cannot open raw volume for reading");
    const auto actual = static_cast<unsigned long long>(in.tellg());
    const unsigned long long expected = static_cast<unsigned long long>(spec.offset) + n * size;
    if (actual != expected)
        throw FormatError(spec.path + ": expected " + std::to_string(expected) + " bytes (header " +
                          std::to_string(spec.offset) + " + " + std::to_string(spec.dims.x) + "x" +
                          std::to_string(spec.dims.y) + "x" + std::to_string(spec.dims.z) +
                          " voxels x " + std::to_string(size) + " bytes), file has " +
                          std::to_string(actual));
    in.seekg(std::streamoff(spec.offset));
    std::vector<std::uint8_t> raw(n * size);
    in.read(reinterpret_cast<char*>(raw.data()), std::streamsize(raw.size()));
    if (!in) throw IoError(spec.path + ": read failed");

    const bool swap = spec.endian == Endian::Big;
    auto bswap = [&](std::uint8_t* p, std::size_t bytes) {
        if (swap) std::reverse(p, p + bytes);
    };
    ValueType vt = spec.type == RawType::U8    ? ValueType::U8
                   : spec.type == RawType::U16 ? ValueType::U16
                                               : ValueType::F32;
    Volume vol(spec.dims, vt, spec.spacing);
    if (spec.type == RawType::I16) {
        for (std::size_t i = 0; i < n; ++i) {
            bswap(&raw[2 * i], 2);
            std::int16_t v;
            std::memcpy(&v, &raw[2 * i], 2);
            vol.set(i, double(v));
        }
    } else {
        for (std::size_t i = 0; swap && size > 1 && i < n; ++i) bswap(&raw[size * i], size);
        std::memcpy(vol.bytes(), raw.data(), raw.size());
    }
    vol.setDescription("raw " + spec.path);
    return vol;
}

}  // namespace brickcast
