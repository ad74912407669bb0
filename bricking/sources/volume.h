// SPDX-License-Identifier: MIT
// A dense in-core volume: dims, voxel spacing, one scalar per voxel stored as u8, u16 or f32.
// Values are read in data units (u8 0..255, u16 0..65535, f32 as stored). Voxel (i,j,k) sits at
// index i + nx*(j + ny*k), x fastest.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace brickcast {

enum class ValueType { U8, U16, F32 };

/// "u8", "u16", "f32". @throw ValueError listing the choices.
ValueType parseValueType(const std::string& name);
const char* valueTypeName(ValueType t);
std::size_t valueTypeSize(ValueType t);
/// @p v as the type stores it: integer types round to nearest and clamp to their range (NaN -> 0).
double roundToType(ValueType t, double v);

struct Dims {
    std::size_t x = 0, y = 0, z = 0;
    bool operator==(const Dims& o) const { return x == o.x && y == o.y && z == o.z; }
};

/// "XxYxZ", as messages and descriptions name a volume's size.
std::string dimsText(const Dims& d);

/// Voxel count of @p d. @throw ValueError naming @p what when a dimension is 0 or the product
/// (times @p bytesPerVoxel) overflows 64 bits.
std::size_t checkedVoxelCount(const Dims& d, std::size_t bytesPerVoxel, const std::string& what);

/// Finite range and non-finite counts of a volume's values.
struct ValueStats {
    double min = 0, max = 0;  ///< over finite voxels; 0,0 when none is finite
    std::size_t nan = 0, posInf = 0, negInf = 0;
    bool allFinite() const { return nan + posInf + negInf == 0; }
};

class Volume {
public:
    Volume() = default;
    /// A zero-filled volume. @throw ValueError for zero dims, overflow, or non-positive spacing.
    Volume(Dims dims, ValueType type, std::array<double, 3> spacing = {1, 1, 1});

    const Dims& dims() const { return mDims; }
    ValueType type() const { return mType; }
    const std::array<double, 3>& spacing() const { return mSpacing; }
    std::size_t voxelCount() const { return mDims.x * mDims.y * mDims.z; }
    std::size_t index(std::size_t i, std::size_t j, std::size_t k) const
    {
        return i + mDims.x * (j + mDims.y * k);
    }

    const std::uint8_t* bytes() const { return mData.data(); }
    std::uint8_t* bytes() { return mData.data(); }
    std::size_t byteCount() const { return mData.size(); }

    double value(std::size_t index) const;
    double value(std::size_t i, std::size_t j, std::size_t k) const
    {
        return value(index(i, j, k));
    }
    /// Stores @p v; integer types round to nearest and clamp to their range (NaN stores 0).
    void set(std::size_t index, double v);
    void set(std::size_t i, std::size_t j, std::size_t k, double v) { set(index(i, j, k), v); }

    ValueStats stats() const;

    /// Where the volume came from ("generator marschner-lobb 64x64x64", "raw ct.raw"), for reports.
    const std::string& description() const { return mDescription; }
    void setDescription(std::string d) { mDescription = std::move(d); }

private:
    Dims mDims;
    ValueType mType = ValueType::F32;
    std::array<double, 3> mSpacing{1, 1, 1};
    std::vector<std::uint8_t> mData;
    std::string mDescription;
};

}  // namespace brickcast
