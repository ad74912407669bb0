// SPDX-License-Identifier: MIT
// The levels' differences from level 0 (LodErrorInfo), measured on a finished store: for each
// brick of level k >= 1, the largest |I_k - I_{k-1}| over the points a renderer samples in it
// (I_j: level j's trilinear reconstruction, clamped to its outermost voxel centres, as the
// kernels read it), plus the largest bound of the level-(k-1) bricks it covers. By the triangle
// inequality that bounds |I_k - I_0| there.
//
// Why a finite set of points gives the largest difference: along an axis, I_{k-1} is linear
// between its voxel centres and I_k between its own (level-(k-1) coordinate 2i + 1/2), both
// constant beyond their outermost ones. Between consecutive points of the union of both sets of
// centres and the volume's faces both are linear, so on each box of that lattice the difference
// is trilinear and takes its extremes at the box's corners.
#include "store/convert_steps.h"
#include "store/store_layout.h"

#include "core/atomic_file.h"
#include "core/interrupt.h"
#include "core/parallel.h"
#include "core/progress.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

namespace brickcast::convert {

namespace {

/// Where the lattice points of one axis of a brick's region read both levels: voxel indices
/// (relative to the dense arrays' origins) and weights of the finer (f) and the coarser (c).
struct AxisLattice {
    std::vector<int> f0, f1, c0, c1;
    std::vector<double> fw, cw;
    std::size_t size() const { return fw.size(); }
};

/// The lattice of the coarse brick at @p b (brick size @p B) along an axis of @p nFine finer and
/// @p nCoarse coarser voxels, whose volume face lies at finer coordinate @p face. The dense arrays
/// start at finer voxel 2bB - 1 and coarser voxel bB - 1.
AxisLattice latticeOf(long b, long B, long nFine, long nCoarse, double face)
{
    // The brick owns coarser coordinates [bB - 1/2, (b+1)B - 1/2): finer 2u + 1/2.
    const double lo = 2.0 * b * B - 0.5, hi = std::min(2.0 * (b + 1) * B - 0.5, face);
    std::vector<double> xs{lo, hi};
    for (long i = long(std::ceil(lo)); i <= long(std::floor(hi)); ++i)
        if (i >= 0 && i < nFine) xs.push_back(double(i));
    for (long i = b * B - 1; i <= (b + 1) * B; ++i)
        if (i >= 0 && i < nCoarse && 2.0 * i + 0.5 >= lo && 2.0 * i + 0.5 <= hi)
            xs.push_back(2.0 * i + 0.5);
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    AxisLattice a;
    auto place = [](double u, long n, long origin, std::vector<int>& i0, std::vector<int>& i1,
                    std::vector<double>& w) {
        u = std::clamp(u, 0.0, double(n - 1));
        const long k = long(std::floor(u));
        i0.push_back(int(k - origin));
        i1.push_back(int(std::min(k + 1, n - 1) - origin));
        w.push_back(u - double(k));
    };
    for (double x : xs) {
        place(x, nFine, 2 * b * B - 1, a.f0, a.f1, a.fw);
        place(0.5 * (x - 0.5), nCoarse, b * B - 1, a.c0, a.c1, a.cw);
    }
    return a;
}

/// Level values of a dense array (x fastest, @p n per axis) interpolated at every lattice point:
/// one axis at a time, z last, calling @p row(pz, values over (py, px)) for each lattice plane.
template <typename Row>
void interpolate(const std::vector<double>& v, const std::array<int, 3>& n,
                 const std::array<const AxisLattice*, 3>& L, bool fine, Row&& row)
{
    auto pick = [fine](const AxisLattice& a, std::size_t p, int& i0, int& i1, double& w) {
        i0 = fine ? a.f0[p] : a.c0[p];
        i1 = fine ? a.f1[p] : a.c1[p];
        w = fine ? a.fw[p] : a.cw[p];
    };
    const std::size_t px = L[0]->size(), py = L[1]->size(), pz = L[2]->size();
    std::vector<double> tx(std::size_t(n[2]) * n[1] * px), txy(std::size_t(n[2]) * py * px),
        plane(py * px);
    for (int z = 0; z < n[2]; ++z)
        for (int y = 0; y < n[1]; ++y) {
            const double* src = &v[(std::size_t(z) * n[1] + y) * n[0]];
            double* dst = &tx[(std::size_t(z) * n[1] + y) * px];
            for (std::size_t p = 0; p < px; ++p) {
                int i0, i1;
                double w;
                pick(*L[0], p, i0, i1, w);
                dst[p] = src[i0] + w * (src[i1] - src[i0]);
            }
        }
    for (int z = 0; z < n[2]; ++z)
        for (std::size_t q = 0; q < py; ++q) {
            int j0, j1;
            double w;
            pick(*L[1], q, j0, j1, w);
            const double* a = &tx[(std::size_t(z) * n[1] + j0) * px];
            const double* b = &tx[(std::size_t(z) * n[1] + j1) * px];
            double* dst = &txy[(std::size_t(z) * py + q) * px];
            for (std::size_t p = 0; p < px; ++p) dst[p] = a[p] + w * (b[p] - a[p]);
        }
    for (std::size_t r = 0; r < pz; ++r) {
        int k0, k1;
        double w;
        pick(*L[2], r, k0, k1, w);
        const double* a = &txy[std::size_t(k0) * py * px];
        const double* b = &txy[std::size_t(k1) * py * px];
        for (std::size_t i = 0; i < py * px; ++i) plane[i] = a[i] + w * (b[i] - a[i]);
        row(r, plane);
    }
}

/// One level k >= 1 over the level k-1 below it, as the measure of a brick of level k sees them.
struct LevelPair {
    const BrickStore& store;
    const LevelInfo &fine, &coarse;
    long B, A, E;       ///< brick size, apron, brick edge
    long nf[3], nc[3];  ///< voxels of the finer and the coarser level
    long fb[3];         ///< bricks of the finer level
    double face[3];     ///< the volume's far faces in finer-level coordinates

    LevelPair(const BrickStore& s, std::size_t k)
        : store(s),
          fine(s.info().levels[k - 1]),
          coarse(s.info().levels[k]),
          B(s.info().brickSize),
          A(s.info().apron),
          E(s.info().edge())
    {
        const StoreInfo& info = s.info();
        const double dims0[3] = {double(info.dims.x), double(info.dims.y), double(info.dims.z)};
        const std::size_t f[3] = {fine.dims.x, fine.dims.y, fine.dims.z};
        const std::size_t c[3] = {coarse.dims.x, coarse.dims.y, coarse.dims.z};
        for (int a = 0; a < 3; ++a) {
            nf[a] = long(f[a]);
            nc[a] = long(c[a]);
            fb[a] = long(fine.bricks[std::size_t(a)]);
            face[a] = std::ldexp(dims0[a], -int(k - 1)) - 0.5;  // level-0 box edge in level k-1
        }
    }

    /// Calls @p f(record) for each level-(k-1) brick below the level-k brick at @p b.
    template <typename F>
    void forChildren(const long b[3], F&& f) const
    {
        for (long cz = 2 * b[2]; cz <= std::min(2 * b[2] + 1, fb[2] - 1); ++cz)
            for (long cy = 2 * b[1]; cy <= std::min(2 * b[1] + 1, fb[1] - 1); ++cy)
                for (long cx = 2 * b[0]; cx <= std::min(2 * b[0] + 1, fb[0] - 1); ++cx) {
                    const long cc[3] = {cx, cy, cz};
                    f(fine.firstRecord + std::size_t(cx + fb[0] * (cy + fb[1] * cz)), cc);
                }
    }

    /// Level k's voxels bB - 1 .. (b+1)B around the brick at @p b, from its own brick (its apron
    /// holds the first and the last).
    std::vector<double> coarseVoxels(const BrickRecord& parent) const
    {
        const BrickData pd = store.read(parent);
        const long n = B + 2;
        std::vector<double> v(std::size_t(n * n * n));
        for (long z = 0; z < n; ++z)
            for (long y = 0; y < n; ++y)
                for (long x = 0; x < n; ++x)
                    v[std::size_t((z * n + y) * n + x)] =
                        pd.values[std::size_t(((z + A - 1) * E + (y + A - 1)) * E + (x + A - 1))];
        return v;
    }

    /// Level k-1's voxels 2bB - 1 .. 2(b+1)B under the brick at @p b, from the (up to 8) bricks
    /// below it. @return false where one holds NaN or Inf values.
    bool fineVoxels(const long b[3], std::vector<double>& v) const
    {
        const long n = 2 * B + 2;
        v.assign(std::size_t(n * n * n), 0.0);
        bool finite = true;
        forChildren(b, [&](std::size_t r, const long cc[3]) {
            const BrickRecord& child = store.records()[r];
            if (child.flags & BrickRecord::kNonFinite) finite = false;
            const BrickData cd = store.read(child);
            // The dense voxels this child holds: those whose clamped index falls in it, or beyond
            // it on the parent's outer side.
            long from[3], to[3];
            for (int a = 0; a < 3; ++a) {
                const long lo0 = 2 * b[a] * B - 1;
                from[a] = cc[a] == 2 * b[a] ? 0 : cc[a] * B - lo0;
                to[a] = cc[a] == std::min(2 * b[a] + 1, fb[a] - 1) ? n : (cc[a] + 1) * B - lo0;
            }
            for (long z = from[2]; z < to[2]; ++z)
                for (long y = from[1]; y < to[1]; ++y)
                    for (long x = from[0]; x < to[0]; ++x) {
                        const long g[3] = {x, y, z};
                        long l[3];
                        for (int a = 0; a < 3; ++a)
                            l[a] =
                                std::clamp(2 * b[a] * B - 1 + g[a], 0L, nf[a] - 1) - cc[a] * B + A;
                        v[std::size_t((z * n + y) * n + x)] =
                            cd.values[std::size_t((l[2] * E + l[1]) * E + l[0])];
                    }
        });
        return finite;
    }

    /// The largest |I_k - I_{k-1}| over the coordinates the level-k brick @p parent owns.
    /// @return nullopt where either level holds NaN or Inf values there.
    std::optional<double> largestDifference(const BrickRecord& parent) const
    {
        const long b[3] = {long(parent.coord[0]), long(parent.coord[1]), long(parent.coord[2])};
        AxisLattice lat[3];
        for (int a = 0; a < 3; ++a) lat[a] = latticeOf(b[a], B, nf[a], nc[a], face[a]);
        std::vector<double> fv;
        if (!fineVoxels(b, fv) || (parent.flags & BrickRecord::kNonFinite)) return std::nullopt;
        const std::vector<double> cv = coarseVoxels(parent);
        const std::array<const AxisLattice*, 3> L{&lat[0], &lat[1], &lat[2]};
        const std::size_t planeSize = lat[0].size() * lat[1].size();
        std::vector<double> coarseAt(planeSize * lat[2].size());
        const int nC = int(B + 2), nF = int(2 * B + 2);
        interpolate(cv, {nC, nC, nC}, L, false,
                    [&](std::size_t r, const std::vector<double>& plane) {
                        std::copy(plane.begin(), plane.end(),
                                  coarseAt.begin() + std::ptrdiff_t(r * planeSize));
                    });
        double diff = 0;
        interpolate(fv, {nF, nF, nF}, L, true,
                    [&](std::size_t r, const std::vector<double>& plane) {
                        const double* cp = &coarseAt[r * planeSize];
                        for (std::size_t i = 0; i < planeSize; ++i)
                            diff = std::max(diff, std::abs(plane[i] - cp[i]));
                    });
        return diff;
    }

    /// The bound of the level-k brick @p parent, given the bounds @p bound of level k-1's.
    float boundOf(const BrickRecord& parent, const std::vector<float>& bound) const
    {
        const long b[3] = {long(parent.coord[0]), long(parent.coord[1]), long(parent.coord[2])};
        // Constant everywhere it reads, with one value: both levels are that value.
        bool same = parent.constant() && !(parent.flags & BrickRecord::kNonFinite);
        double below = 0;
        forChildren(b, [&](std::size_t r, const long*) {
            const BrickRecord& child = store.records()[r];
            same = same && child.constant() && !(child.flags & BrickRecord::kNonFinite) &&
                   child.min == parent.min;
            below = std::max(below, double(bound[r]));
        });
        if (same) return float(below);
        const std::optional<double> diff = largestDifference(parent);
        // Non-finite voxels are replaced by values in the store's range when they are read.
        const double e = diff ? *diff + below : store.info().valueMax - store.info().valueMin;
        // Rounded up to the float the file keeps, so it stays a bound.
        float f = float(e);
        if (double(f) < e) f = std::nextafter(f, std::numeric_limits<float>::infinity());
        return f;
    }
};

}  // namespace

LodErrorInfo writeLodErrors(const BrickStore& store, const std::string& folder, bool progress)
{
    const StoreInfo& info = store.info();
    std::vector<float> bound(store.records().size(), 0.0f);
    LodErrorInfo out;
    out.file = store::kLodErrors;
    out.levelMax.assign(info.levels.size(), 0.0);
    std::size_t total = 0;
    for (std::size_t k = 1; k < info.levels.size(); ++k) total += info.levels[k].brickCount();
    Progress shown("convert: the levels' differences from level 0", "bricks", total, progress);
    std::size_t done = 0;
    for (std::size_t k = 1; k < info.levels.size(); ++k) {
        const LevelPair pair(store, k);
        const std::size_t count = pair.coarse.brickCount(), first = pair.coarse.firstRecord,
                          chunk = 16;
        for (std::size_t c0 = 0; c0 < count; c0 += chunk) {
            checkInterrupt();
            const std::size_t n = std::min(chunk, count - c0);
            parallelFor(0, n, [&](std::size_t c) {
                const std::size_t r = first + c0 + c;
                bound[r] = pair.boundOf(store.records()[r], bound);
            });
            done += n;
            shown.update(done);
        }
        for (std::size_t i = 0; i < count; ++i)
            out.levelMax[k] = std::max(out.levelMax[k], double(bound[first + i]));
    }
    shown.finish();
    const std::string bytes(reinterpret_cast<const char*>(bound.data()),
                            bound.size() * sizeof(float));
    out.hash = store::hashOf(bytes.data(), bytes.size());
    const std::string path = (std::filesystem::path(folder) / out.file).string();
    writeBytes(path, bytes, path + ": cannot write");
    syncToDisk(path);
    return out;
}

}  // namespace brickcast::convert
