// SPDX-License-Identifier: MIT
// Making one brick: its gathered values turned into what the store keeps (half floats or
// quantised integers where asked), its value range and checksum, and its OpenVDB grid.
#include "store/convert_steps.h"
#include "store/store_layout.h"

#include "core/error.h"

#include <Imath/half.h>
#include <openvdb/tools/Dense.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace brickcast::convert {

namespace {

/// Sets, active, the voxels of @p grid whose dense value (an e^3 brick, x fastest) satisfies
/// @p pick: the ones copyFromDense drops although they differ from the background.
template <typename GridT, typename T, typename Pick>
void setVoxelsWhere(GridT& grid, const std::vector<T>& values, int e, Pick pick)
{
    auto acc = grid.getAccessor();
    const std::size_t n = std::size_t(e);
    for (std::size_t i = 0; i < values.size(); ++i)
        if (pick(values[i]))
            acc.setValueOn(openvdb::Coord(int(i % n), int((i / n) % n), int(i / (n * n))),
                           values[i]);
}

}  // namespace

openvdb::math::Transform::Ptr brickTransform(const std::array<double, 3>& spacing,
                                             std::uint32_t level,
                                             const std::array<std::uint32_t, 3>& coord,
                                             const ConvertOptions& opt)
{
    const double scale = double(1u << level);
    openvdb::Vec3d vs(spacing[0] * scale, spacing[1] * scale, spacing[2] * scale);
    openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
    m.setToScale(vs);
    openvdb::Vec3d t;
    for (int a = 0; a < 3; ++a)
        t[a] =
            spacing[std::size_t(a)] *
            ((double(coord[std::size_t(a)]) * opt.brickSize - opt.apron) * scale + (scale - 1) / 2);
    m.setTranslation(t);
    return openvdb::math::Transform::createLinearTransform(m);
}

openvdb::GridBase::Ptr BrickMaker::make(BrickRecord& rec, std::vector<float>& v) const
{
    const int e = mOpt.brickSize + 2 * mOpt.apron;
    // Stored values first: everything below describes what a reader gets back.
    for (float& x : v)
        x += 0.0f;  // -0 -> +0: a sparse grid cannot keep the sign of a zero background
    const store::ValueRange source = store::rangeOf(v.data(), v.size());
    if (source.nonFinite) rec.flags |= BrickRecord::kNonFinite;
    const double lo = source.min, hi = source.max;
    std::vector<std::int32_t> q;
    const double step = 2 * mOpt.quantize;
    if (mOpt.half) {
        for (float& x : v) {
            const float h = float(Imath::half(x));
            // Half's largest finite value is 65504: anything that rounds beyond it would
            // become an infinity the source does not hold.
            if (std::isfinite(x) && !std::isfinite(h))
                throw OptionError(
                    "half", "brick " + brickName(rec) + " holds " + numberText(x) +
                                ", beyond the 65504 a half float can hold (store f32, or quantize)");
            x = h + 0.0f;  // a tiny negative value rounds to -0, which the grid keeps as +0
        }
    } else if (mOpt.quantize > 0) {
        if ((hi - lo) / step > 2147483000.0)
            throw OptionError("quantize", numberText(mOpt.quantize) + " is too fine for brick " +
                                              brickName(rec) + " whose values span " + numberText(hi - lo));
        q.resize(v.size());
        for (std::size_t i = 0; i < v.size(); ++i) {
            float x = v[i];
            if (std::isnan(x))
                q[i] = std::numeric_limits<std::int32_t>::min();
            else if (std::isinf(x))
                q[i] = x > 0 ? std::numeric_limits<std::int32_t>::max()
                             : std::numeric_limits<std::int32_t>::min() + 1;
            else
                q[i] = std::int32_t(std::llround((double(x) - lo) / step));
            v[i] = dequantize(q[i], lo, step);
        }
    }
    // The range of the values as read back (half floats and quantisation move them).
    const store::ValueRange stored =
        mOpt.half || mOpt.quantize > 0 ? store::rangeOf(v.data(), v.size()) : source;
    rec.min = stored.min;
    rec.max = stored.max;
    bool constant = true;
    for (std::size_t i = 1; i < v.size() && constant; ++i)
        constant = std::memcmp(&v[i], &v[0], sizeof(float)) == 0;
    rec.crc = store::crcOf(v.data(), v.size());

    openvdb::GridBase::Ptr grid;
    openvdb::CoordBBox box(openvdb::Coord(0), openvdb::Coord(e - 1));
    if (constant) {
        rec.flags |= BrickRecord::kConstant;
        rec.min = rec.max = v[0];
        grid = openvdb::FloatGrid::create(v[0]);
    } else if (!q.empty() || mType != ValueType::F32) {
        // Quantised values, and u8/u16 stores (whose integers compress far better as Int32
        // than as floats), are Int32 grids.
        if (q.empty()) q.assign(v.begin(), v.end());
        auto g = openvdb::Int32Grid::create(0);
        openvdb::tools::Dense<std::int32_t, openvdb::tools::LayoutXYZ> dense(box, q.data());
        openvdb::tools::copyFromDense(dense, *g, 0, true);
        // copyFromDense compares |q - background| with the tolerance, and |INT32_MIN| (the
        // code of NaN) overflows to a negative number there: set those voxels explicitly.
        if (rec.flags & BrickRecord::kNonFinite)
            setVoxelsWhere(*g, q, e, [](std::int32_t x) {
                return x == std::numeric_limits<std::int32_t>::min();
            });
        if (mOpt.quantize > 0) {
            g->insertMeta("bc:quant_offset", openvdb::DoubleMetadata(lo));
            g->insertMeta("bc:quant_step", openvdb::DoubleMetadata(step));
        }
        grid = g;
    } else {
        auto g = openvdb::FloatGrid::create(0.0f);
        openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box, v.data());
        openvdb::tools::copyFromDense(dense, *g, 0.0f, true);
        if (rec.flags & BrickRecord::kNonFinite) {
            // copyFromDense takes NaN for the background (NaN compares equal within any
            // tolerance there): set those voxels explicitly so they survive.
            setVoxelsWhere(*g, v, e, [](float x) { return std::isnan(x); });
        }
        g->setSaveFloatAsHalf(mOpt.half);
        grid = g;
    }
    grid->setName(store::gridName(rec));
    grid->setGridClass(openvdb::GRID_UNKNOWN);  // not fog/level set: OpenVDB keeps zip for these
    grid->setTransform(brickTransform(mSpacing, rec.level, rec.coord, mOpt));
    grid->insertMeta("bc:level", openvdb::Int32Metadata(int(rec.level)));
    grid->insertMeta("bc:brick", openvdb::Vec3IMetadata(openvdb::Vec3i(
                                     int(rec.coord[0]), int(rec.coord[1]), int(rec.coord[2]))));
    grid->insertMeta("bc:min", openvdb::DoubleMetadata(rec.min));
    grid->insertMeta("bc:max", openvdb::DoubleMetadata(rec.max));
    grid->insertMeta("bc:crc32", openvdb::Int64Metadata(std::int64_t(rec.crc)));
    grid->insertMeta("bc:constant", openvdb::BoolMetadata(constant));
    return grid;
}

float BrickMaker::dequantize(std::int32_t q, double offset, double step)
{
    if (q == std::numeric_limits<std::int32_t>::min())
        return std::numeric_limits<float>::quiet_NaN();
    if (q == std::numeric_limits<std::int32_t>::min() + 1)
        return -std::numeric_limits<float>::infinity();
    if (q == std::numeric_limits<std::int32_t>::max())
        return std::numeric_limits<float>::infinity();
    return float(offset + double(q) * step);
}

}  // namespace brickcast::convert
