// SPDX-License-Identifier: MIT
// Streaming a level into bricks: the level is read in bands of brick rows, each slice by slice
// into a ring of slices; each full row of bricks along z (B slices plus the apron) is cut into
// bricks, and every pair of slices is averaged into one slice of the next level, which waits in
// a temporary file for its own turn.
#include "store/convert_steps.h"
#include "core/parallel.h"

#include "core/error.h"
#include "core/interrupt.h"


#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <fcntl.h>
#include <unistd.h>

namespace brickcast::convert {

namespace {

/// One level's voxels (store type T) in a temporary file of the store being written: the next
/// level, as the bands of this one average it, or level 0 copied from a source that can only be
/// read front to back. Rows of a slice are contiguous, so a band's rows are one read per slice.
template <typename T>
class TempLevel {
public:
    TempLevel(std::string path, Dims dims) : mPath(std::move(path)), mDims(dims)
    {
        mFd = ::open(mPath.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
        if (mFd < 0)
            throw IoError(mPath + ": cannot create a temporary level file (" +
                          std::strerror(errno) + ")");
        // Only the descriptor is used: unlinked now, the file goes with the process however it
        // ends (a second Ctrl-C, a kill, the out-of-memory killer), and is never left behind.
        ::unlink(mPath.c_str());
    }
    ~TempLevel() { ::close(mFd); }
    TempLevel(const TempLevel&) = delete;
    TempLevel& operator=(const TempLevel&) = delete;

    const Dims& dims() const { return mDims; }

    /// Rows [y0, y1) of slice @p z.
    void write(std::size_t z, std::size_t y0, std::size_t y1, const T* rows)
    {
        transfer(z, y0, y1, const_cast<T*>(rows), true);
    }
    /// Rows [y0, y1) of slices [z0, z0 + count), x fastest.
    void read(std::size_t z0, std::size_t count, std::size_t y0, std::size_t y1, T* out)
    {
        for (std::size_t k = 0; k < count; ++k)
            transfer(z0 + k, y0, y1, out + k * mDims.x * (y1 - y0), false);
    }

private:
    void transfer(std::size_t z, std::size_t y0, std::size_t y1, T* rows, bool writing)
    {
        auto* p = reinterpret_cast<char*>(rows);
        std::size_t left = mDims.x * (y1 - y0) * sizeof(T);
        auto at = off_t((z * mDims.y + y0) * mDims.x * sizeof(T));
        while (left > 0) {
            const ssize_t n = writing ? ::pwrite(mFd, p, left, at) : ::pread(mFd, p, left, at);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0)
                throw IoError(mPath + ": cannot " + (writing ? "write" : "read") + " slice " +
                              std::to_string(z) + " of a temporary level file (" +
                              (n < 0 ? std::strerror(errno) : "it ends early") + ")");
            p += n;
            left -= std::size_t(n);
            at += n;
        }
    }

    std::string mPath;
    Dims mDims;
    int mFd = -1;
};

/// Bricks of one band of brick rows (all of a level's bricks along x, rows [by0, by1) along y)
/// of one level, fed the band's window of each z-slice in order: the band's rows and A more on
/// either side (the aprons), clamped to the level. Each full row of bricks along z is cut as soon
/// as its last slice arrives; each pair of slices is averaged into the next level's rows of this
/// band.
template <typename T>
class BandStream {
public:
    BandStream(std::uint32_t level, Dims dims, std::uint32_t by0, std::uint32_t by1,
               ConvertState& s, TempLevel<T>* next)
        : mLevel(level), mDims(dims), mBy0(by0), mBy1(by1), mS(s), mNext(next)
    {
        const std::size_t b = std::size_t(s.opt.brickSize), a = std::size_t(s.opt.apron);
        mBricks = {bricksAlong(dims.x, s.opt.brickSize), bricksAlong(dims.z, s.opt.brickSize)};
        mY0 = by0 * b >= a ? by0 * b - a : 0;
        mY1 = std::min(dims.y, by1 * b + a);
    }

    /// The window's rows: [rowsFrom(), rowsTo()).
    std::size_t rowsFrom() const { return mY0; }
    std::size_t rowsTo() const { return mY1; }
    /// The band's own rows, counted from the window's first: [ownFrom(), ownTo()).
    std::size_t ownFrom() const { return mBy0 * std::size_t(mS.opt.brickSize) - mY0; }
    std::size_t ownTo() const
    {
        return std::min(mDims.y, mBy1 * std::size_t(mS.opt.brickSize)) - mY0;
    }

    void push(std::vector<T>&& slice)
    {
        checkInterrupt();
        std::size_t z = mFirst + mRing.size();
        mRing.push_back(std::move(slice));
        if (mNext && z % 2 == 1) averageInto(mRing[mRing.size() - 2], mRing.back(), z / 2);
        const std::size_t b = std::size_t(mS.opt.brickSize), a = std::size_t(mS.opt.apron);
        while (mRow < mBricks[1] && z >= std::min(mDims.z - 1, (mRow + 1) * b + a - 1)) {
            emitRow(mRow);
            ++mRow;
        }
        // Keep what the next brick row and the pending pair still need.
        std::size_t keepFrom = mRow * b >= a ? mRow * b - a : 0;
        keepFrom = std::min(keepFrom, z % 2 == 0 ? z : z + 1);
        while (mFirst < keepFrom && !mRing.empty()) {
            mRing.pop_front();
            ++mFirst;
        }
    }

    void finish()
    {
        if (mNext && mDims.z % 2 == 1) averageInto(mRing.back(), mRing.back(), mDims.z / 2);
    }

private:
    const std::vector<T>& at(std::size_t z) const { return mRing[z - mFirst]; }

    /// Slice @p nz of the next level, over this band's rows: the mean of each 2x2x2 block, the
    /// last voxel of an odd axis standing in for its missing partner. Bands start at even rows
    /// (B is even), so every block lies in one band.
    void averageInto(const std::vector<T>& s0, const std::vector<T>& s1, std::size_t nz) const
    {
        const Dims nd = mNext->dims();
        const std::size_t b = std::size_t(mS.opt.brickSize);
        const std::size_t j0 = mBy0 * b / 2, j1 = std::min(nd.y, (mBy1 * b + 1) / 2);
        std::vector<T> out(nd.x * (j1 - j0));
        const std::size_t nx = mDims.x;
        parallelFor(j0, j1, [&](std::size_t j) {
            std::size_t y0 = 2 * j - mY0, y1 = std::min(2 * j + 1, mDims.y - 1) - mY0;
            for (std::size_t i = 0; i < nd.x; ++i) {
                std::size_t i0 = 2 * i, i1 = std::min(2 * i + 1, mDims.x - 1);
                double sum = double(s0[y0 * nx + i0]) + double(s0[y0 * nx + i1]) +
                             double(s0[y1 * nx + i0]) + double(s0[y1 * nx + i1]) +
                             double(s1[y0 * nx + i0]) + double(s1[y0 * nx + i1]) +
                             double(s1[y1 * nx + i0]) + double(s1[y1 * nx + i1]);
                out[(j - j0) * nd.x + i] = T(roundToType(mS.type, sum / 8));
            }
        });
        mNext->write(nz, j0, j1, out.data());
    }

    void emitRow(std::size_t bz)
    {
        const int b = mS.opt.brickSize, a = mS.opt.apron, e = b + 2 * a;
        const std::size_t count = std::size_t(mBricks[0]) * (mBy1 - mBy0);
        const std::size_t chunk = 64;
        std::vector<BrickRecord> recs(chunk);
        std::vector<openvdb::GridBase::Ptr> grids(chunk);
        for (std::size_t first = 0; first < count; first += chunk) {
            checkInterrupt();
            std::size_t n = std::min(chunk, count - first);
            parallelFor(0, n, [&](std::size_t c) {
                std::size_t idx = first + c;
                BrickRecord r;
                r.level = mLevel;
                r.coord = {std::uint32_t(idx % mBricks[0]), mBy0 + std::uint32_t(idx / mBricks[0]),
                           std::uint32_t(bz)};
                std::vector<float> v(std::size_t(e) * e * e);
                auto clampTo = [](long long x, std::size_t size) {
                    return std::size_t(std::clamp<long long>(x, 0, (long long)size - 1));
                };
                for (int k = 0; k < e; ++k) {
                    const std::vector<T>& slice = at(clampTo((long long)bz * b - a + k, mDims.z));
                    for (int j = 0; j < e; ++j) {
                        std::size_t y = clampTo((long long)r.coord[1] * b - a + j, mDims.y) - mY0;
                        for (int i = 0; i < e; ++i) {
                            std::size_t x = clampTo((long long)r.coord[0] * b - a + i, mDims.x);
                            v[(std::size_t(k) * e + j) * e + i] = float(slice[y * mDims.x + x]);
                        }
                    }
                }
                grids[c] = mS.maker.make(r, v);
                recs[c] = r;
            });
            for (std::size_t c = 0; c < n; ++c) {
                mS.writer.add(recs[c], std::move(grids[c]));
                mS.records.push_back(recs[c]);
            }
            mS.bricksDone += n;
            mS.progress->update(mS.bricksDone);
        }
    }

    std::uint32_t mLevel;
    Dims mDims;
    std::uint32_t mBy0, mBy1;
    ConvertState& mS;
    TempLevel<T>* mNext;
    std::array<std::uint32_t, 2> mBricks{};  ///< along x and z
    std::size_t mY0 = 0, mY1 = 0;            ///< the window's rows
    std::deque<std::vector<T>> mRing;
    std::size_t mFirst = 0, mRow = 0;
};

/// Source floats -> store values, noting the value range and non-finite voxels of rows
/// [own0, own1) (the band's own rows: the apron rows are some other band's).
template <typename T>
void takeValues(const float* in, std::size_t nx, std::size_t rows, std::size_t own0,
                std::size_t own1, StoreInfo& info, bool& any, T* out)
{
    for (std::size_t r = 0; r < rows; ++r) {
        const bool own = r >= own0 && r < own1;
        for (std::size_t i = r * nx; i < (r + 1) * nx; ++i) {
            const float v = in[i];
            if (own) {
                if (std::isfinite(v)) {
                    if (!any) info.valueMin = info.valueMax = v, any = true;
                    info.valueMin = std::min(info.valueMin, double(v));
                    info.valueMax = std::max(info.valueMax, double(v));
                } else {
                    ++info.nonFinite;
                }
            }
            out[i] = T(v);
        }
    }
}

/// Slices (or windows of them) read at once: about 8 MiB of floats, at least one.
std::size_t slabSlices(std::size_t sliceValues, std::size_t depth)
{
    return std::max<std::size_t>(
        1, std::min<std::size_t>(depth, (std::size_t(8) << 20) / sizeof(float) /
                                            std::max<std::size_t>(1, sliceValues)));
}

/// Rows [y0, y1) of source slices [z0, z0 + n) as floats into @p buf: whole slices by readSlab,
/// others by readRows.
void readSource(SliceSource& src, const Dims& d, std::size_t z0, std::size_t n, std::size_t y0,
                std::size_t y1, std::vector<float>& buf)
{
    buf.resize(d.x * (y1 - y0) * n);
    if (y0 == 0 && y1 == d.y)
        src.readSlab(z0, n, buf.data());
    else
        src.readRows(z0, n, y0, y1, buf.data());
}

/// Level 0 of a source that reads whole slices only, copied to a temporary level file so that its
/// bands can be read in any order.
template <typename T>
std::unique_ptr<TempLevel<T>> copySource(SliceSource& src, const std::string& path, StoreInfo& info,
                                         bool& any, bool progress)
{
    const Dims d = src.dims();
    auto level = std::make_unique<TempLevel<T>>(path, d);
    Progress shown("convert: reading the source", "slices", d.z, progress);
    const std::size_t plane = d.x * d.y, slab = slabSlices(plane, d.z);
    std::vector<float> buf;
    std::vector<T> slice(plane);
    for (std::size_t z0 = 0; z0 < d.z; z0 += slab) {
        checkInterrupt();
        const std::size_t n = std::min(slab, d.z - z0);
        readSource(src, d, z0, n, 0, d.y, buf);
        for (std::size_t k = 0; k < n; ++k) {
            takeValues(buf.data() + k * plane, d.x, d.y, 0, d.y, info, any, slice.data());
            level->write(z0 + k, 0, d.y, slice.data());
        }
        shown.update(z0 + n);
    }
    shown.finish();
    return level;
}

template <typename T>
void streamLevelsOf(SliceSource& src, ConvertState& s, const std::vector<Plan>& plans,
                    const std::string& dir, StoreInfo& info)
{
    bool any = false;
    std::unique_ptr<TempLevel<T>> input;  // level k's voxels, where they are not read from src
    if (plans[0].copied) input = copySource<T>(src, dir + "/.level-0", info, any, s.opt.progress);
    // The bricks' progress starts now, so that its rate and time left do not include the copy.
    s.progress = std::make_unique<Progress>("convert", "bricks", s.bricksTotal, s.opt.progress);
    for (std::size_t k = 0; k < plans.size(); ++k) {
        const Dims d = plans[k].dims;
        std::unique_ptr<TempLevel<T>> next;
        if (k + 1 < plans.size())
            next = std::make_unique<TempLevel<T>>(dir + "/.level-" + std::to_string(k + 1),
                                                  plans[k + 1].dims);
        const std::uint32_t rows = bricksAlong(d.y, s.opt.brickSize);
        for (std::uint32_t by0 = 0; by0 < rows; by0 += plans[k].bandRows) {
            BandStream<T> band(std::uint32_t(k), d, by0, std::min(rows, by0 + plans[k].bandRows), s,
                               next.get());
            const std::size_t y0 = band.rowsFrom(), y1 = band.rowsTo(), window = d.x * (y1 - y0);
            const std::size_t slab = slabSlices(window, d.z);
            std::vector<float> buf;
            for (std::size_t z0 = 0; z0 < d.z; z0 += slab) {
                // Ctrl-C: the temporary store is removed by the caller, nothing is left behind.
                checkInterrupt();
                const std::size_t n = std::min(slab, d.z - z0);
                if (!input) readSource(src, d, z0, n, y0, y1, buf);
                // Each slice's window straight into the vector the band keeps.
                for (std::size_t z = 0; z < n; ++z) {
                    std::vector<T> slice(window);
                    if (input)
                        input->read(z0 + z, 1, y0, y1, slice.data());
                    else
                        takeValues(buf.data() + z * window, d.x, y1 - y0, band.ownFrom(),
                                   band.ownTo(), info, any, slice.data());
                    band.push(std::move(slice));
                }
            }
            band.finish();
        }
        input = std::move(next);
    }
}

}  // namespace

void streamLevels(SliceSource& src, ConvertState& s, const std::vector<Plan>& plans,
                  const std::string& dir, StoreInfo& info)
{
    switch (s.type) {
        case ValueType::U8:
            streamLevelsOf<std::uint8_t>(src, s, plans, dir, info);
            break;
        case ValueType::U16:
            streamLevelsOf<std::uint16_t>(src, s, plans, dir, info);
            break;
        case ValueType::F32:
            streamLevelsOf<float>(src, s, plans, dir, info);
            break;
    }
}

}  // namespace brickcast::convert
