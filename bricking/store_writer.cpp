// SPDX-License-Identifier: MIT
// Conversion: the source is read slice by slice into level 0's ring of slices; each full row of
// bricks (B slices plus the apron) is cut into bricks, and every pair of slices is averaged into
// one slice of the next level, which cuts its own bricks the same way. Bricks go to OpenVDB files
// of bricksPerFile grids, each written on a second thread while the next fills.
#include "bricking/brick_store.h"
#include "bricking/store_layout.h"
#include "bricking/vdb_grid_decoder.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/progress.h"

#include <Imath/half.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>

#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <unordered_map>
#include <cstdio>
#include <fcntl.h>
#include <unistd.h>

namespace brickcast {

namespace fs = std::filesystem;

void ConvertOptions::validate(ValueType type) const
{
    if (brickSize < 4 || brickSize > 256 || (brickSize & (brickSize - 1)) != 0)
        throw ValueError("--brick-size: expected a power of two in [4, 256], got " + std::to_string(brickSize));
    if (apron != 1 && apron != 2) throw ValueError("--apron: expected 1 or 2, got " + std::to_string(apron));
    if (bricksPerFile < 1) throw ValueError("--bricks-per-file: expected at least 1");
    if (half && type != ValueType::F32) throw ValueError("--half: only f32 volumes can be stored as half floats");
    if (half && quantize > 0) throw ValueError("--half and --quantize exclude each other");
    if (!(quantize >= 0) || !std::isfinite(quantize))
        throw ValueError("--quantize: expected an absolute error bound > 0");
}

namespace {

void writeWholeFile(const std::string& path, const std::string& bytes)
{
    {
        std::ofstream out(path, std::ios::binary);
        out.write(bytes.data(), std::streamsize(bytes.size()));
        if (!out.flush()) throw IoError(path + ": cannot write");
    }
    syncToDisk(path);
}

/// Refuses, before anything is written, a conversion whose working set this machine cannot hold.
/// The converter streams along z: each level keeps a ring of slices for its next row of bricks
/// (B + 2A of them, plus the pair being averaged for the level below), level 0 reads one slab of
/// at least a slice as floats, two files' worth of bricks are in flight, and every brick's index
/// record stays in memory until the index is written.
void checkWorkingSet(const std::vector<Dims>& dims, std::size_t bricks, ValueType type,
                     const ConvertOptions& opt, const std::string& what)
{
    const double e = opt.brickSize + 2 * opt.apron;
    double bytes = double(dims[0].x) * double(dims[0].y) * sizeof(float);
    auto slices = [&](const Dims& d) { return std::min(e + 2, double(d.z)); };
    for (const Dims& d : dims)
        bytes += slices(d) * double(d.x) * double(d.y) * double(valueTypeSize(type));
    bytes += 2.0 * opt.bricksPerFile * e * e * e * sizeof(float);
    bytes += double(bricks) * sizeof(BrickRecord);
    double physical = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGESIZE));
    // A container's memory limit (cgroup v2), where one is set, is what the process may use.
    std::ifstream limit("/sys/fs/cgroup/memory.max");
    double cgroup = 0;
    if (limit >> cgroup && cgroup > 0) physical = std::min(physical, cgroup);
    if (physical > 0 && bytes > physical) {
        auto gib = [](double b) {
            char text[32];
            std::snprintf(text, sizeof text, "%.1f GiB", b / double(1u << 30));
            return std::string(text);
        };
        const Dims& d = dims[0];
        throw ValueError(what + ": converting " + dimsText(d) + " at brick size " +
                         std::to_string(opt.brickSize) + " needs about " + gib(bytes) +
                         " of memory (the converter holds " + std::to_string(int(slices(dims[0]))) +
                         (slices(dims[0]) == 1 ? " slice" : " slices") + " of " +
                         std::to_string(d.x) + "x" + std::to_string(d.y) +
                         " voxels and one record for each of " + std::to_string(bricks) +
                         " bricks), more than this machine's " + gib(physical));
    }
}

/// A folder that a finished conversion wrote: the only kind of path --force replaces.
bool isBrickStore(const fs::path& p)
{
    std::error_code ec;
    return fs::is_directory(p, ec) && fs::is_regular_file(p / store::kManifest, ec) &&
           fs::is_regular_file(p / store::kIndex, ec);
}

/// Puts the finished store @p tmp at @p path. A store already there is exchanged with it in one
/// step, so that @p path names a complete store at every moment, and is removed only then. Where
/// the filesystem cannot exchange, the old store is moved aside and moved back if the new one
/// cannot take its place. On failure @p tmp is left for the caller to remove.
void moveIntoPlace(const std::string& tmp, const std::string& path, bool replace)
{
    std::error_code ec;
    if (!replace) {
        if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) == 0)
            return;
        if (errno == EEXIST)
            throw ValueError(path + ": appeared while the store was written; it was left as it is");
        if (errno != EINVAL && errno != ENOSYS)
            throw IoError(path + ": cannot rename the finished store into place (" +
                          std::strerror(errno) + ")");
        fs::rename(tmp, path, ec);
        if (ec)
            throw IoError(path + ": cannot rename the finished store into place (" + ec.message() +
                          ")");
        return;
    }
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_EXCHANGE) == 0) {
        fs::remove_all(tmp, ec);  // now the old store; a failure here leaves only a hidden folder
        return;
    }
    if (errno == ENOENT) return moveIntoPlace(tmp, path, false);  // the old store went meanwhile
    if (errno != EINVAL && errno != ENOSYS)
        throw IoError(path + ": cannot exchange the finished store with the old one (" +
                      std::strerror(errno) + ")");
    const std::string old = tmp + ".old";
    fs::rename(path, old, ec);
    if (ec) throw IoError(path + ": cannot move the existing store aside (" + ec.message() + ")");
    fs::rename(tmp, path, ec);
    if (ec) {
        std::error_code back;
        fs::rename(old, path, back);
        throw IoError(
            path + ": cannot rename the finished store into place (" + ec.message() + "); " +
            (back ? "the old store is at " + old : std::string("the old store was kept")));
    }
    fs::remove_all(old, ec);
}

/// Collects bricks into OpenVDB files; a full file is written on a second thread (one at a time).
class FileWriter {
public:
    FileWriter(std::string dir, const ConvertOptions& opt, openvdb::MetaMap meta)
        : mDir(std::move(dir)), mOpt(opt), mMeta(std::move(meta))
    {
    }
    ~FileWriter()
    {
        if (mPending.valid()) mPending.wait();
    }

    /// Sets @p rec.file; @p grid may be null (constant bricks carry no voxel data but still get a grid).
    void add(BrickRecord& rec, openvdb::GridBase::Ptr grid)
    {
        rec.file = std::uint32_t(mFiles.size());
        mGrids.push_back(std::move(grid));
        if (mGrids.size() >= std::size_t(mOpt.bricksPerFile)) flush();
    }

    void flush()
    {
        if (mGrids.empty()) return;
        if (mPending.valid()) mPending.get();
        std::string name = store::fileName(mFiles.size());
        mFiles.push_back(name);
        openvdb::MetaMap meta = mMeta;
        meta.insertMeta("bc:file_index", openvdb::Int32Metadata(int(mFiles.size() - 1)));
        auto grids = std::make_shared<openvdb::GridPtrVec>(std::move(mGrids));
        mGrids.clear();
        std::string path = mDir + "/" + name;
        std::uint32_t flags = mOpt.codec == Codec::Blosc ? openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ACTIVE_MASK
                              : mOpt.codec == Codec::Zip ? openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK
                                                         : openvdb::io::COMPRESS_NONE;
        auto located = std::make_shared<std::vector<Located>>();
        mLocated.push_back(located);
        mPending = std::async(std::launch::async, [grids, meta, path, flags, located] {
            try {
                openvdb::io::File file(path);
                file.setCompression(flags);
                file.write(*grids, meta);
                file.close();
            } catch (const std::exception& e) {
                throw IoError(path + ": cannot write brick file (" + e.what() + ")");
            }
            syncToDisk(path);
            locate(path, *located);
        });
    }

    void finish()
    {
        flush();
        if (mPending.valid()) mPending.get();
    }

    const std::vector<std::string>& files() const { return mFiles; }

    /// Sets each record's offset, length and hash from the file it went to (after finish()).
    void placeRecords(std::vector<BrickRecord>& records) const
    {
        std::vector<std::unordered_map<std::string, const Located*>> byName(mLocated.size());
        for (std::size_t f = 0; f < mLocated.size(); ++f)
            for (const Located& l : *mLocated[f]) byName[f][l.span.name] = &l;
        for (BrickRecord& r : records) {
            auto it = byName.at(r.file).find(store::gridName(r));
            if (it == byName[r.file].end())
                throw IoError(mDir + "/" + mFiles.at(r.file) + ": brick " + brickName(r) + " is missing from the written file");
            r.offset = it->second->span.offset;
            r.length = it->second->span.length;
            r.hash = it->second->hash;
        }
    }

private:
    /// Where a written grid lies, and the hash of its bytes.
    struct Located {
        vdbfile::GridSpan span;
        std::uint64_t hash = 0;
    };

    /// Reads back the written file's grid descriptors and hashes each grid's bytes (the file was
    /// just written, so this reads from the page cache).
    static void locate(const std::string& path, std::vector<Located>& out)
    {
        std::ifstream in(path, std::ios::binary);
        std::vector<char> bytes;
        for (vdbfile::GridSpan& span : vdbfile::gridSpans(path)) {
            bytes.resize(span.length);
            in.seekg(std::streamoff(span.offset));
            in.read(bytes.data(), std::streamsize(span.length));
            if (!in) throw IoError(path + ": cannot read back grid " + span.name);
            out.push_back({std::move(span), store::hashOf(bytes.data(), bytes.size())});
        }
    }


    std::string mDir;
    const ConvertOptions& mOpt;
    openvdb::MetaMap mMeta;
    openvdb::GridPtrVec mGrids;
    std::vector<std::string> mFiles;
    std::vector<std::shared_ptr<std::vector<Located>>> mLocated;  ///< per file, filled by its writing thread
    std::future<void> mPending;
};

/// Sets, active, the voxels of @p grid whose dense value (an e^3 brick, x fastest) satisfies
/// @p pick: the ones copyFromDense drops although they differ from the background.
template <typename GridT, typename T, typename Pick>
void setVoxelsWhere(GridT& grid, const std::vector<T>& values, int e, Pick pick)
{
    auto acc = grid.getAccessor();
    const std::size_t n = std::size_t(e);
    for (std::size_t i = 0; i < values.size(); ++i)
        if (pick(values[i])) acc.setValueOn(openvdb::Coord(int(i % n), int((i / n) % n), int(i / (n * n))), values[i]);
}

/// Turns gathered brick values into what the store keeps: the stored values (after half or
/// quantisation), the record and the grid.
class BrickMaker {
public:
    BrickMaker(const ConvertOptions& opt, ValueType type, const std::array<double, 3>& spacing)
        : mOpt(opt), mType(type), mSpacing(spacing)
    {
    }

    openvdb::GridBase::Ptr make(BrickRecord& rec, std::vector<float>& v) const
    {
        const int e = mOpt.brickSize + 2 * mOpt.apron;
        // Stored values first: everything below describes what a reader gets back.
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        for (float& x : v) {
            x += 0.0f;  // -0 -> +0: a sparse grid cannot keep the sign of a zero background
            if (std::isfinite(x)) lo = std::min(lo, double(x)), hi = std::max(hi, double(x));
            else rec.flags |= BrickRecord::kNonFinite;
        }
        if (!(lo <= hi)) lo = hi = 0;
        std::vector<std::int32_t> q;
        const double step = 2 * mOpt.quantize;
        if (mOpt.half) {
            for (float& x : v) {
                const float h = float(Imath::half(x));
                // Half's largest finite value is 65504: anything that rounds beyond it would
                // become an infinity the source does not hold.
                if (std::isfinite(x) && !std::isfinite(h))
                    throw ValueError(
                        "--half: brick " + brickName(rec) + " holds " + std::to_string(x) +
                        ", beyond the 65504 a half float can hold (store f32, or use --quantize)");
                x = h;
            }
        } else if (mOpt.quantize > 0) {
            if ((hi - lo) / step > 2147483000.0)
                throw ValueError("--quantize " + std::to_string(mOpt.quantize) + ": too fine for brick " +
                                 brickName(rec) + " whose values span " + std::to_string(hi - lo));
            q.resize(v.size());
            for (std::size_t i = 0; i < v.size(); ++i) {
                float x = v[i];
                if (std::isnan(x)) q[i] = std::numeric_limits<std::int32_t>::min();
                else if (std::isinf(x)) q[i] = x > 0 ? std::numeric_limits<std::int32_t>::max() : std::numeric_limits<std::int32_t>::min() + 1;
                else q[i] = std::int32_t(std::llround((double(x) - lo) / step));
                v[i] = dequantize(q[i], lo, step);
            }
        }
        rec.min = lo;
        rec.max = hi;
        bool constant = true;
        for (std::size_t i = 1; i < v.size() && constant; ++i) constant = std::memcmp(&v[i], &v[0], sizeof(float)) == 0;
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
                setVoxelsWhere(*g, q, e, [](std::int32_t x) { return x == std::numeric_limits<std::int32_t>::min(); });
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
        // Index space of the brick -> the volume's physical space at this level.
        const double scale = double(1u << rec.level);
        openvdb::Vec3d vs(mSpacing[0] * scale, mSpacing[1] * scale, mSpacing[2] * scale);
        openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
        m.setToScale(vs);
        openvdb::Vec3d t;
        for (int a = 0; a < 3; ++a)
            t[a] = mSpacing[std::size_t(a)] *
                   ((double(rec.coord[std::size_t(a)]) * mOpt.brickSize - mOpt.apron) * scale + (scale - 1) / 2);
        m.setTranslation(t);
        grid->setTransform(openvdb::math::Transform::createLinearTransform(m));
        grid->insertMeta("bc:level", openvdb::Int32Metadata(int(rec.level)));
        grid->insertMeta("bc:brick", openvdb::Vec3IMetadata(openvdb::Vec3i(int(rec.coord[0]), int(rec.coord[1]), int(rec.coord[2]))));
        grid->insertMeta("bc:min", openvdb::DoubleMetadata(rec.min));
        grid->insertMeta("bc:max", openvdb::DoubleMetadata(rec.max));
        grid->insertMeta("bc:crc32", openvdb::Int64Metadata(std::int64_t(rec.crc)));
        grid->insertMeta("bc:constant", openvdb::BoolMetadata(constant));
        return grid;
    }

    static float dequantize(std::int32_t q, double offset, double step)
    {
        if (q == std::numeric_limits<std::int32_t>::min()) return std::numeric_limits<float>::quiet_NaN();
        if (q == std::numeric_limits<std::int32_t>::min() + 1) return -std::numeric_limits<float>::infinity();
        if (q == std::numeric_limits<std::int32_t>::max()) return std::numeric_limits<float>::infinity();
        return float(offset + double(q) * step);
    }

private:
    const ConvertOptions& mOpt;
    ValueType mType;
    std::array<double, 3> mSpacing;
};

/// Everything the levels share while converting.
struct Shared {
    const ConvertOptions& opt;
    ValueType type;
    BrickMaker maker;
    FileWriter& writer;
    std::vector<BrickRecord>& records;
    Progress& progress;
    std::uint64_t bricksDone = 0;
};

/// One pyramid level, fed its z-slices in order. T is the store's value type in memory.
template <typename T>
class LevelStream {
public:
    LevelStream(std::uint32_t level, Dims dims, Shared& s, LevelStream* next) : mLevel(level), mDims(dims), mS(s), mNext(next)
    {
        mBricks = {bricksAlong(dims.x, s.opt.brickSize), bricksAlong(dims.y, s.opt.brickSize), bricksAlong(dims.z, s.opt.brickSize)};
    }

    void push(std::vector<T>&& slice)
    {
        checkInterrupt();
        std::size_t z = mFirst + mRing.size();
        mRing.push_back(std::move(slice));
        if (mNext && z % 2 == 1) mNext->push(downsample(mRing[mRing.size() - 2], mRing.back()));
        const std::size_t b = std::size_t(mS.opt.brickSize), a = std::size_t(mS.opt.apron);
        while (mRow < mBricks[2] && z >= std::min(mDims.z - 1, (mRow + 1) * b + a - 1)) {
            emitRow(mRow);
            ++mRow;
        }
        // Keep what the next brick row and the pending downsample pair still need.
        std::size_t keepFrom = mRow * b >= a ? mRow * b - a : 0;
        keepFrom = std::min(keepFrom, z % 2 == 0 ? z : z + 1);
        while (mFirst < keepFrom && !mRing.empty()) {
            mRing.pop_front();
            ++mFirst;
        }
    }

    void finish()
    {
        if (mNext) {
            if (mDims.z % 2 == 1) mNext->push(downsample(mRing.back(), mRing.back()));
            mNext->finish();
        }
    }

private:
    const std::vector<T>& at(std::size_t z) const { return mRing[z - mFirst]; }

    /// One slice of the next level: the mean of each 2x2x2 block, the last voxel of an odd axis
    /// standing in for its missing partner.
    std::vector<T> downsample(const std::vector<T>& s0, const std::vector<T>& s1) const
    {
        Dims nd = nextLevelDims(mDims);
        std::vector<T> out(nd.x * nd.y);
        const std::size_t nx = mDims.x;
        tbb::parallel_for(std::size_t(0), nd.y, [&](std::size_t j) {
            std::size_t j0 = 2 * j, j1 = std::min(2 * j + 1, mDims.y - 1);
            for (std::size_t i = 0; i < nd.x; ++i) {
                std::size_t i0 = 2 * i, i1 = std::min(2 * i + 1, mDims.x - 1);
                double sum = double(s0[j0 * nx + i0]) + double(s0[j0 * nx + i1]) + double(s0[j1 * nx + i0]) +
                             double(s0[j1 * nx + i1]) + double(s1[j0 * nx + i0]) + double(s1[j0 * nx + i1]) +
                             double(s1[j1 * nx + i0]) + double(s1[j1 * nx + i1]);
                out[j * nd.x + i] = T(roundToType(mS.type, sum / 8));
            }
        });
        return out;
    }

    void emitRow(std::size_t bz)
    {
        const int b = mS.opt.brickSize, a = mS.opt.apron, e = b + 2 * a;
        const std::size_t count = std::size_t(mBricks[0]) * mBricks[1];
        const std::size_t chunk = 64;
        std::vector<BrickRecord> recs(chunk);
        std::vector<openvdb::GridBase::Ptr> grids(chunk);
        for (std::size_t first = 0; first < count; first += chunk) {
            checkInterrupt();
            std::size_t n = std::min(chunk, count - first);
            tbb::parallel_for(std::size_t(0), n, [&](std::size_t c) {
                std::size_t idx = first + c;
                BrickRecord r;
                r.level = mLevel;
                r.coord = {std::uint32_t(idx % mBricks[0]), std::uint32_t(idx / mBricks[0]), std::uint32_t(bz)};
                std::vector<float> v(std::size_t(e) * e * e);
                auto clampTo = [](long long x, std::size_t size) {
                    return std::size_t(std::clamp<long long>(x, 0, (long long)size - 1));
                };
                for (int k = 0; k < e; ++k) {
                    const std::vector<T>& slice = at(clampTo((long long)bz * b - a + k, mDims.z));
                    for (int j = 0; j < e; ++j) {
                        std::size_t y = clampTo((long long)r.coord[1] * b - a + j, mDims.y);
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
            mS.progress.update(mS.bricksDone);
        }
    }

    std::uint32_t mLevel;
    Dims mDims;
    Shared& mS;
    LevelStream* mNext;
    std::array<std::uint32_t, 3> mBricks{};
    std::deque<std::vector<T>> mRing;
    std::size_t mFirst = 0, mRow = 0;
};

template <typename T>
void streamLevels(SliceSource& src, Shared& s, const std::vector<Dims>& dims, StoreInfo& info)
{
    std::vector<std::unique_ptr<LevelStream<T>>> levels(dims.size());
    for (std::size_t k = dims.size(); k-- > 0;)
        levels[k] = std::make_unique<LevelStream<T>>(std::uint32_t(k), dims[k], s, k + 1 < dims.size() ? levels[k + 1].get() : nullptr);
    const Dims d = dims[0];
    const std::size_t plane = d.x * d.y;
    const std::size_t slab = std::max<std::size_t>(1, std::min<std::size_t>(d.z, (std::size_t(8) << 20) / std::max<std::size_t>(1, plane)));
    std::vector<float> buf;
    bool any = false;
    for (std::size_t z0 = 0; z0 < d.z; z0 += slab) {
        checkInterrupt();  // Ctrl-C: the temporary store is removed below, nothing is left behind
        std::size_t n = std::min(slab, d.z - z0);
        buf.resize(plane * n);
        src.readSlab(z0, n, buf.data());
        for (std::size_t s2 = 0; s2 < n; ++s2) {
            std::vector<T> slice(plane);
            for (std::size_t i = 0; i < plane; ++i) {
                float v = buf[s2 * plane + i];
                if (std::isfinite(v)) {
                    if (!any) info.valueMin = info.valueMax = v, any = true;
                    info.valueMin = std::min(info.valueMin, double(v));
                    info.valueMax = std::max(info.valueMax, double(v));
                } else {
                    ++info.nonFinite;
                }
                slice[i] = T(v);
            }
            levels[0]->push(std::move(slice));
        }
    }
    levels[0]->finish();
}

}  // namespace

ConvertReport convertToStore(SliceSource& source, const std::string& output,
                             const ConvertOptions& opt)
{
    // "store/" names the folder "store": the temporary and the exchange need its own name.
    std::string path = output;
    while (path.size() > 1 && path.back() == '/') path.pop_back();
    auto t0 = std::chrono::steady_clock::now();
    openvdb::initialize();
    const Dims d = source.dims();
    opt.validate(source.type());
    checkedVoxelCount(d, valueTypeSize(source.type()), source.description());
    const bool replace = fs::exists(path);
    if (replace && !opt.force)
        throw ValueError(path + ": already exists (pass --force to replace it)");
    if (replace && !isBrickStore(path))
        throw ValueError(path + ": exists and is not a brick store (a folder with " +
                         store::kManifest + " and " + store::kIndex +
                         "); --force replaces only brick stores");
    fs::path target(path);
    fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
    if (!fs::is_directory(parent))
        throw IoError(path + ": the folder " + parent.string() + " does not exist");

    StoreInfo info;
    info.source = source.description();
    info.dims = d;
    info.spacing = source.spacing();
    info.orientation = source.orientation();
    info.type = source.type();
    info.brickSize = opt.brickSize;
    info.apron = opt.apron;
    info.codec = opt.codec;
    info.half = opt.half;
    info.quantize = opt.quantize;
    std::vector<Dims> dims = pyramidDims(d, opt.brickSize);
    std::size_t total = 0;
    for (const Dims& ld : dims) {
        LevelInfo li;
        li.dims = ld;
        li.bricks = {bricksAlong(ld.x, opt.brickSize), bricksAlong(ld.y, opt.brickSize), bricksAlong(ld.z, opt.brickSize)};
        li.firstRecord = total;
        total += li.brickCount();
        info.levels.push_back(li);
    }
    checkWorkingSet(dims, total, info.type, opt, source.description());
    std::string tmp =
        (parent / ("." + target.filename().string() + ".tmp-" + std::to_string(getpid()))).string();
    std::error_code ec;
    fs::remove_all(tmp, ec);
    if (!fs::create_directory(tmp, ec))
        throw IoError(path + ": cannot create " + tmp + " (" + ec.message() + ")");

    openvdb::MetaMap meta;
    meta.insertMeta("bc:format_version", openvdb::Int32Metadata(kStoreFormatVersion));
    meta.insertMeta("bc:source", openvdb::StringMetadata(info.source));
    meta.insertMeta("bc:dims", openvdb::Vec3IMetadata(openvdb::Vec3i(int(d.x), int(d.y), int(d.z))));
    meta.insertMeta("bc:spacing", openvdb::Vec3DMetadata(openvdb::Vec3d(info.spacing[0], info.spacing[1], info.spacing[2])));
    meta.insertMeta("bc:value_type", openvdb::StringMetadata(valueTypeName(info.type)));
    meta.insertMeta("bc:brick_size", openvdb::Int32Metadata(opt.brickSize));
    meta.insertMeta("bc:apron", openvdb::Int32Metadata(opt.apron));
    meta.insertMeta("bc:levels", openvdb::Int32Metadata(int(dims.size())));
    meta.insertMeta("bc:codec", openvdb::StringMetadata(codecName(opt.codec)));
    meta.insertMeta("bc:half", openvdb::BoolMetadata(opt.half));
    meta.insertMeta("bc:quantize", openvdb::DoubleMetadata(opt.quantize));

    std::vector<BrickRecord> records;
    try {
        records.reserve(total);
        FileWriter writer(tmp, opt, meta);
        Progress progress("convert", "bricks", total, opt.progress);
        Shared s{opt, info.type, BrickMaker(opt, info.type, info.spacing), writer, records, progress};
        switch (info.type) {
        case ValueType::U8: streamLevels<std::uint8_t>(source, s, dims, info); break;
        case ValueType::U16: streamLevels<std::uint16_t>(source, s, dims, info); break;
        case ValueType::F32: streamLevels<float>(source, s, dims, info); break;
        }
        writer.finish();
        writer.placeRecords(records);
        progress.finish();
        info.files = writer.files();
        BC_CHECK_EQ(records.size(), total);
        std::sort(records.begin(), records.end(), [&](const BrickRecord& a, const BrickRecord& b) {
            auto key = [&](const BrickRecord& r) {
                const LevelInfo& l = info.levels[r.level];
                return l.firstRecord + r.coord[0] + std::size_t(l.bricks[0]) * (r.coord[1] + std::size_t(l.bricks[1]) * r.coord[2]);
            };
            return key(a) < key(b);
        });
        info.bricks = records.size();
        for (const BrickRecord& r : records) info.constantBricks += r.constant() ? 1 : 0;
        std::vector<std::uint8_t> index = store::encodeIndex(records);
        writeWholeFile(tmp + "/" + store::kIndex, std::string(index.begin(), index.end()));
        // Last: the manifest marks the store complete.
        writeWholeFile(tmp + "/" + store::kManifest, store::manifestJson(info).dump(2) + "\n");
        syncToDisk(tmp);
        checkInterrupt();  // a stop asked for now still leaves the path as it was
        moveIntoPlace(tmp, path, replace);
        syncToDisk(parent.string());
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }

    ConvertReport rep;
    rep.info = info;
    for (const auto& f : info.files) rep.storeBytes += fs::file_size(fs::path(path) / f);
    rep.storeBytes += fs::file_size(fs::path(path) / store::kIndex) + fs::file_size(fs::path(path) / store::kManifest);
    rep.sourceBytes = d.x * d.y * d.z * valueTypeSize(info.type);
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rep.loss = source.loss();
    return rep;
}

}  // namespace brickcast
