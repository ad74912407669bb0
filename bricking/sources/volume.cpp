// SPDX-License-Identifier: MIT
#include "sources/volume.h"

#include "core/error.h"

#include <cmath>
#include <cstring>
#include <limits>

namespace brickcast {

ValueType parseValueType(const std::string& name)
{
    if (name == "u8") return ValueType::U8;
    if (name == "u16") return ValueType::U16;
    if (name == "f32") return ValueType::F32;
    throw ValueError("unknown value type '" + name + "' (expected u8, u16 or f32)");
}

const char* valueTypeName(ValueType t)
{
    switch (t) {
        case ValueType::U8:
            return "u8";
        case ValueType::U16:
            return "u16";
        case ValueType::F32:
            return "f32";
    }
    return "?";
}

std::size_t valueTypeSize(ValueType t)
{
    switch (t) {
        case ValueType::U8:
            return 1;
        case ValueType::U16:
            return 2;
        case ValueType::F32:
            return 4;
    }
    return 0;
}

double roundToType(ValueType t, double v)
{
    switch (t) {
    case ValueType::U8: return std::isnan(v) ? 0.0 : std::fmin(255.0, std::fmax(0.0, std::nearbyint(v)));
    case ValueType::U16: return std::isnan(v) ? 0.0 : std::fmin(65535.0, std::fmax(0.0, std::nearbyint(v)));
    case ValueType::F32: return double(float(v));
    }
    return v;
}

std::string dimsText(const Dims& d)
{
    return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

std::size_t checkedVoxelCount(const Dims& d, std::size_t bytesPerVoxel, const std::string& what)
{
    if (d.x == 0 || d.y == 0 || d.z == 0)
        throw ValueError(what + ": dims " + dimsText(d) + " must all be at least 1");
    const std::size_t maxv = std::numeric_limits<std::size_t>::max();
    std::size_t n = d.x;
    if (d.y > maxv / n)
        throw ValueError(what + ": dims " + dimsText(d) + " overflow the voxel count");
    n *= d.y;
    if (d.z > maxv / n)
        throw ValueError(what + ": dims " + dimsText(d) + " overflow the voxel count");
    n *= d.z;
    if (bytesPerVoxel && n > maxv / bytesPerVoxel)
        throw ValueError(what + ": dims " + dimsText(d) + " overflow the byte count");
    return n;
}

Volume::Volume(Dims dims, ValueType type, std::array<double, 3> spacing)
    : mDims(dims), mType(type), mSpacing(spacing)
{
    std::size_t n = checkedVoxelCount(dims, valueTypeSize(type), "volume");
    for (double s : spacing)
        if (!(s > 0) || !std::isfinite(s))
            throw ValueError("volume: voxel spacing must be positive and finite, got " +
                             std::to_string(s));
    mData.assign(n * valueTypeSize(type), 0);
}

double Volume::value(std::size_t index) const
{
    switch (mType) {
        case ValueType::U8:
            return mData[index];
        case ValueType::U16: {
            std::uint16_t v;
            std::memcpy(&v, mData.data() + 2 * index, 2);
            return v;
        }
        case ValueType::F32: {
            float v;
            std::memcpy(&v, mData.data() + 4 * index, 4);
            return v;
        }
    }
    return 0;
}

void Volume::set(std::size_t index, double v)
{
    switch (mType) {
        case ValueType::U8: {
            double c = std::isnan(v) ? 0.0 : std::fmin(255.0, std::fmax(0.0, std::nearbyint(v)));
            mData[index] = static_cast<std::uint8_t>(c);
            break;
        }
        case ValueType::U16: {
            double c = std::isnan(v) ? 0.0 : std::fmin(65535.0, std::fmax(0.0, std::nearbyint(v)));
            auto u = static_cast<std::uint16_t>(c);
            std::memcpy(mData.data() + 2 * index, &u, 2);
            break;
        }
        case ValueType::F32: {
            auto f = static_cast<float>(v);
            std::memcpy(mData.data() + 4 * index, &f, 4);
            break;
        }
    }
}

ValueStats Volume::stats() const
{
    ValueStats s;
    bool any = false;
    const std::size_t n = voxelCount();
    for (std::size_t i = 0; i < n; ++i) {
        double v = value(i);
        if (std::isnan(v)) {
            ++s.nan;
            continue;
        }
        if (std::isinf(v)) {
            ++(v > 0 ? s.posInf : s.negInf);
            continue;
        }
        if (!any) {
            s.min = s.max = v;
            any = true;
        }
        s.min = std::fmin(s.min, v);
        s.max = std::fmax(s.max, v);
    }
    return s;
}

}  // namespace brickcast
