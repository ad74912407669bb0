// SPDX-License-Identifier: MIT
#include "mesh/iso_mesher.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>

namespace brickcast::mesh {

namespace {

/// The six tetrahedra of a cell: corners named by bits (x = 1, y = 2, z = 4), each the path
/// 0 -> e_i -> e_i + e_j -> 7 for one order (i, j, k) of the axes. Every edge of these runs from a
/// corner to one whose bits include it, so its lower end is the corner with fewer bits.
constexpr unsigned kTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                                  {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};

double bit(unsigned corner, int axis) { return double((corner >> axis) & 1u); }

class BrickMesher {
public:
    BrickMesher(const float* values, int brickSize, int apron, const Dims& dims,
                const std::array<std::uint32_t, 3>& coord, const IsoOptions& options)
        : mValues(values), mB(brickSize), mA(apron), mEdge(brickSize + 2 * apron),
          mDims{dims.x, dims.y, dims.z}, mLevelDims(dims), mOpt(options)
    {
        for (int a = 0; a < 3; ++a) mOrigin[a] = std::size_t(coord[a]) * std::size_t(brickSize);
        const std::size_t side = std::size_t(brickSize) + 1;
        mSlab = side * side * 7;
        mSlots.assign(2 * mSlab, -1);
    }

    BrickMesh run()
    {
        std::size_t last[3];
        for (int a = 0; a < 3; ++a) {
            // Cells c..c+1 exist for c <= n - 2; this brick owns those with c in [o, o + B).
            if (mDims[a] < 2 || mOrigin[a] > mDims[a] - 2) return std::move(mOut);
            last[a] = std::min(mOrigin[a] + std::size_t(mB) - 1, mDims[a] - 2);
        }
        for (std::size_t z = mOrigin[2]; z <= last[2]; ++z) {
            // Vertices of the cells at z lie on voxels of planes z and z + 1: two slabs of
            // slots, the upper one becoming the lower for the next layer of cells.
            if (z > mOrigin[2]) {
                std::copy(mSlots.begin() + std::ptrdiff_t(mSlab), mSlots.end(), mSlots.begin());
                std::fill(mSlots.begin() + std::ptrdiff_t(mSlab), mSlots.end(), -1);
            }
            mZ = z;
            for (std::size_t y = mOrigin[1]; y <= last[1]; ++y)
                for (std::size_t x = mOrigin[0]; x <= last[0]; ++x) cell({x, y, z});
        }
        return std::move(mOut);
    }

private:
    /// Level voxel @p p's value as the renderer reads it.
    double value(std::size_t x, std::size_t y, std::size_t z) const
    {
        const std::size_t lx = x + std::size_t(mA) - mOrigin[0], ly = y + std::size_t(mA) - mOrigin[1],
                          lz = z + std::size_t(mA) - mOrigin[2];
        const float v = mValues[lx + std::size_t(mEdge) * (ly + std::size_t(mEdge) * lz)];
        if (std::isnan(v)) return mOpt.finiteMin;
        if (std::isinf(v)) return v > 0 ? mOpt.finiteMax : mOpt.finiteMin;
        return v;
    }

    void cell(const std::array<std::size_t, 3>& c)
    {
        unsigned mask = 0;
        for (unsigned k = 0; k < 8; ++k) {
            mF[k] = value(c[0] + (k & 1u), c[1] + ((k >> 1) & 1u), c[2] + ((k >> 2) & 1u));
            if (mF[k] >= mOpt.iso) mask |= 1u << k;
        }
        if (mask == 0 || mask == 255) return;
        mCell = c;
        for (const auto& tet : kTets) {
            unsigned in[4], out[4], ni = 0, no = 0;
            for (unsigned k : tet) (mask >> k & 1u ? in[ni++] : out[no++]) = k;
            if (ni == 0 || no == 0) continue;
            if (ni == 1) {
                triangle({{{in[0], out[0]}, {in[0], out[1]}, {in[0], out[2]}}}, in, ni, out, no);
            } else if (ni == 3) {
                triangle({{{in[0], out[0]}, {in[1], out[0]}, {in[2], out[0]}}}, in, ni, out, no);
            } else {
                // A quad on the edges a-c, a-d, b-d, b-c (in that cyclic order), cut along ac-bd.
                triangle({{{in[0], out[0]}, {in[0], out[1]}, {in[1], out[1]}}}, in, ni, out, no);
                triangle({{{in[0], out[0]}, {in[1], out[1]}, {in[1], out[0]}}}, in, ni, out, no);
            }
        }
    }

    using CornerEdge = std::array<unsigned, 2>;  ///< (inside corner, outside corner)

    /// Emits one triangle on three edges of a tetrahedron, turned so that its front faces the
    /// outside corners. The turn is decided on the edges' midpoints (never a degenerate
    /// triangle), which the vertices only slide along their edges from.
    void triangle(std::array<CornerEdge, 3> e, const unsigned* in, unsigned ni, const unsigned* out,
                  unsigned no)
    {
        double m[3][3], ci[3] = {0, 0, 0}, co[3] = {0, 0, 0};
        for (int v = 0; v < 3; ++v)
            for (int a = 0; a < 3; ++a) m[v][a] = 0.5 * (bit(e[v][0], a) + bit(e[v][1], a));
        for (int a = 0; a < 3; ++a) {
            for (unsigned k = 0; k < ni; ++k) ci[a] += bit(in[k], a) / ni;
            for (unsigned k = 0; k < no; ++k) co[a] += bit(out[k], a) / no;
        }
        const double u[3] = {m[1][0] - m[0][0], m[1][1] - m[0][1], m[1][2] - m[0][2]};
        const double w[3] = {m[2][0] - m[0][0], m[2][1] - m[0][1], m[2][2] - m[0][2]};
        const double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                             u[0] * w[1] - u[1] * w[0]};
        if (n[0] * (co[0] - ci[0]) + n[1] * (co[1] - ci[1]) + n[2] * (co[2] - ci[2]) < 0)
            std::swap(e[1], e[2]);
        for (const CornerEdge& ce : e) mOut.triangles.push_back(vertex(ce[0], ce[1]));
    }

    /// The vertex on the edge between cell corners @p a and @p b, made on first use.
    std::uint32_t vertex(unsigned a, unsigned b)
    {
        const unsigned lo = (a & b) == a ? a : b, hi = lo == a ? b : a, dir = lo ^ hi;
        std::array<std::size_t, 3> p;
        for (int ax = 0; ax < 3; ++ax) p[ax] = mCell[ax] + ((lo >> ax) & 1u);
        const std::size_t side = std::size_t(mB) + 1;
        const std::size_t slot = (p[2] - mZ) * mSlab +
                                 ((p[1] - mOrigin[1]) * side + (p[0] - mOrigin[0])) * 7 + dir - 1;
        std::int32_t& s = mSlots[slot];
        if (s >= 0) return std::uint32_t(s);
        s = std::int32_t(mOut.vertexCount());
        const double fa = mF[lo], fb = mF[hi];
        const double t = std::clamp((mOpt.iso - fa) / (fb - fa), 0.0, 1.0);
        double pos[3];
        for (int ax = 0; ax < 3; ++ax) {
            pos[ax] = double(p[ax]) + t * bit(dir, ax);
            mOut.positions.push_back(float(pos[ax]));
        }
        mOut.edgeKeys.push_back(edgeKey(mLevelDims, p, dir));
        if (mOpt.normals) normal(p, dir, pos, fa >= mOpt.iso);
        return std::uint32_t(s);
    }

    /// The normal at @p pos on the edge from voxel @p p along @p dir: minus the gradient of the
    /// trilinear interpolant of one cell holding the edge, the same cell in every brick (the
    /// lowest: one voxel below p along the axes the edge does not run along), so the bricks on
    /// both sides of a face agree. Where the gradient vanishes, the edge's own direction, from
    /// its inside end to its outside end.
    void normal(const std::array<std::size_t, 3>& p, unsigned dir, const double pos[3], bool loInside)
    {
        std::size_t c[3];
        double w[3];
        for (int a = 0; a < 3; ++a) {
            c[a] = (dir >> a & 1u) || p[a] == 0 ? p[a] : p[a] - 1;
            c[a] = std::min(c[a], mDims[a] - 2);
            w[a] = pos[a] - double(c[a]);
        }
        double f[8];
        for (unsigned k = 0; k < 8; ++k)
            f[k] = value(c[0] + (k & 1u), c[1] + ((k >> 1) & 1u), c[2] + ((k >> 2) & 1u));
        double g[3] = {0, 0, 0};
        for (unsigned k = 0; k < 8; ++k)
            for (int a = 0; a < 3; ++a) {
                double weight = (k >> a & 1u) ? 1.0 : -1.0;
                for (int b = 0; b < 3; ++b)
                    if (b != a) weight *= (k >> b & 1u) ? w[b] : 1.0 - w[b];
                g[a] += weight * f[k];
            }
        const double len = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        if (!(len > 0) || !std::isfinite(len)) {
            const double s = (loInside ? 1.0 : -1.0) / std::sqrt(double(__builtin_popcount(dir)));
            for (int a = 0; a < 3; ++a) mOut.normals.push_back(float(s * bit(dir, a)));
            return;
        }
        for (int a = 0; a < 3; ++a) mOut.normals.push_back(float(-g[a] / len));
    }

    const float* mValues;
    int mB, mA, mEdge;
    std::size_t mDims[3], mOrigin[3];
    Dims mLevelDims;
    IsoOptions mOpt;
    /// Per (voxel - origin, direction) of planes mZ and mZ + 1: vertex index or -1.
    std::vector<std::int32_t> mSlots;
    std::size_t mSlab = 0, mZ = 0;
    std::array<std::size_t, 3> mCell{};
    double mF[8] = {};
    BrickMesh mOut;
};

}  // namespace

std::uint64_t edgeKey(const Dims& dims, const std::array<std::size_t, 3>& p, unsigned direction)
{
    return ((std::uint64_t(p[2]) * dims.y + p[1]) * dims.x + p[0]) * 8 + direction;
}

BrickMesh meshBrick(const float* values, int brickSize, int apron, const Dims& levelDims,
                    const std::array<std::uint32_t, 3>& coord, const IsoOptions& options)
{
    if (apron < 1)
        throw InvariantError("meshBrick: a brick needs an apron of 1 voxel or more, not " +
                             std::to_string(apron));
    return BrickMesher(values, brickSize, apron, levelDims, coord, options).run();
}

}  // namespace brickcast::mesh
