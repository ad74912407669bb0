// SPDX-License-Identifier: MIT
// A float or double grid of an OpenVDB file (fog volume, level set or any scalar grid), sampled
// over its active voxels' bounding box; outside the active set a voxel has the grid's background.
#include "bricking/slice_source.h"

#include "core/error.h"

#include <openvdb/openvdb.h>

#include <tbb/parallel_for.h>

#include <cmath>

namespace brickcast {

namespace {

class VdbSource final : public SliceSource {
public:
    VdbSource(const std::string& path, const std::string& gridName) : mPath(path)
    {
        openvdb::initialize();
        openvdb::io::File file(path);
        file.setCopyMaxBytes(0);
        try {
            file.open(false);
        } catch (const std::exception& e) {
            throw FormatError(path + ": not a readable OpenVDB file (" + std::string(e.what()) + ")");
        }
        if (!file.hasGrid(gridName)) {
            std::string names;
            for (auto it = file.beginName(); it != file.endName(); ++it) names += (names.empty() ? "" : ", ") + *it;
            throw FormatError(path + ": no grid named '" + gridName + "' (the file has: " + (names.empty() ? "none" : names) + ")");
        }
        // OpenVDB trusts the file: a damaged one throws whatever its parts throw (bad_alloc for a
        // size read from garbage, a map type it does not know, Blosc's own complaints).
        openvdb::GridBase::Ptr base;
        try {
            base = file.readGrid(gridName);
        } catch (const std::exception& e) {
            throw FormatError(path + ": grid '" + gridName + "' cannot be read (" + e.what() +
                              "); the file may be damaged");
        }
        if (auto d = openvdb::gridPtrCast<openvdb::DoubleGrid>(base)) {
            auto f = openvdb::FloatGrid::create(float(d->background()));
            f->setTransform(d->transform().copy());
            auto acc = f->getAccessor();
            // Counted here, where the doubles become floats: every active voxel, once.
            for (auto it = d->cbeginValueOn(); it; ++it) {
                acc.setValue(it.getCoord(), float(*it));
                mLoss.add(*it, float(*it));
            }
            mGrid = f;
        } else {
            mGrid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
        }
        if (!mGrid) throw FormatError(path + ": grid '" + gridName + "' is a " + base->valueType() + " grid (expected float or double)");
        mBox = mGrid->evalActiveVoxelBoundingBox();
        if (mBox.empty()) throw FormatError(path + ": grid '" + gridName + "' has no active voxels");
        openvdb::Coord dim = mBox.dim();
        mDims = {std::size_t(dim.x()), std::size_t(dim.y()), std::size_t(dim.z())};
        // A linear transform (scale, rotation, translation) is carried through: each index axis's
        // world step is its spacing times its direction. Frustum maps have no such form.
        const openvdb::math::Transform& xform = mGrid->transform();
        if (!xform.isLinear())
            throw FormatError(path + ": grid '" + gridName + "' has a " + xform.mapType() +
                              " transform (expected a linear one: scale, rotation, translation)");
        const openvdb::Vec3d o = xform.indexToWorld(openvdb::Vec3d(mBox.min().asVec3d()));
        for (int c = 0; c < 3; ++c) {
            openvdb::Vec3d step =
                xform.indexToWorld(mBox.min().asVec3d() + openvdb::Vec3d(c == 0, c == 1, c == 2)) -
                o;
            const double len = step.length();
            if (!(len > 0) || !std::isfinite(len))
                throw FormatError(path + ": grid '" + gridName +
                                  "' has a degenerate transform (index axis " + std::to_string(c) +
                                  " has no length)");
            mSpacing[std::size_t(c)] = len;
            for (int r = 0; r < 3; ++r) mOrientation.axes[std::size_t(r * 3 + c)] = step[r] / len;
        }
        mOrientation.origin = {o.x(), o.y(), o.z()};
        mDescription = "vdb " + path + " grid " + gridName + " (" + mGrid->gridClassToString(mGrid->getGridClass()) + ")";
    }

    Dims dims() const override { return mDims; }
    ValueType type() const override { return ValueType::F32; }
    std::array<double, 3> spacing() const override { return mSpacing; }
    Orientation orientation() const override { return mOrientation; }
    std::string description() const override { return mDescription; }
    ConversionLoss loss() const override { return mLoss; }

    void readSlab(std::size_t z0, std::size_t count, float* out) override
    {
        readRows(z0, count, 0, mDims.y, out);
    }
    /// The grid is in memory (a double grid already as floats, its loss counted once).
    bool readsRows() const override { return true; }
    void readRows(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        const std::size_t nx = mDims.x, ny = y1 - y0;
        tbb::parallel_for(std::size_t(0), count * ny, [&](std::size_t row) {
            auto acc = mGrid->getConstAccessor();
            int k = int(z0 + row / ny) + mBox.min().z(), j = int(y0 + row % ny) + mBox.min().y();
            for (std::size_t i = 0; i < nx; ++i)
                out[row * nx + i] = acc.getValue(openvdb::Coord(int(i) + mBox.min().x(), j, k));
        });
    }

private:
    std::string mPath, mDescription;
    openvdb::FloatGrid::Ptr mGrid;
    openvdb::CoordBBox mBox;
    Dims mDims;
    std::array<double, 3> mSpacing{1, 1, 1};
    Orientation mOrientation;
    ConversionLoss mLoss;
};

}  // namespace

std::unique_ptr<SliceSource> openVdbSource(const std::string& path, const std::string& grid)
{
    return std::make_unique<VdbSource>(path, grid);
}

}  // namespace brickcast
