// SPDX-License-Identifier: MIT
// Conversion, one level at a time: the level is read slice by slice into a ring of slices; each
// full row of bricks along z (B slices plus the apron) is cut into bricks, and every pair of
// slices is averaged into one slice of the next level, which waits in a temporary file for its
// own turn. Where whole slices exceed the memory budget, a level is cut in bands of brick rows
// along y, each read over all z in turn (with its apron rows). Bricks go to OpenVDB files of
// bricksPerFile grids, each written on a second thread while the next fills.
#include "store/brick_store.h"
#include "store/store_layout.h"
#include "store/vdb_grid_decoder.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/progress.h"

#include <Imath/half.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>

#include <tbb/parallel_for.h>

#include <cerrno>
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
    writeBytes(path, bytes, path + ": cannot write");
    syncToDisk(path);
}

/// Writes grids as a seekable OpenVDB file, as io::File::write does, but checks the stream:
/// File::write does not, so a full disk (or a file size limit) would leave a short file and no
/// error.
class CheckedVdbFile : public openvdb::io::Archive {
public:
    void write(const std::string& path, const openvdb::GridPtrVec& grids,
               const openvdb::MetaMap& meta) const
    {
        errno = 0;
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        if (!out) throw IoError(path + ": cannot create brick file" + writeFailureReason(errno));
        Archive::write(out, grids, /*seekable=*/true, meta);
        out.close();
        if (!out) throw IoError(path + ": cannot write brick file" + writeFailureReason(errno));
    }
};

/// How one level is cut: in bands of bandRows rows of bricks (all its rows in one band where the
/// memory allows), each read over every z-slice in turn.
struct Plan {
    Dims dims;
    std::uint32_t bandRows = 1, bands = 1;
    bool copied = false;  ///< level 0: the source reads whole slices only and is copied first
};

/// Rows of a level of @p d voxels that a band of @p rows brick rows reads: its own and A more on
/// either side, at most the level's.
double windowRows(const Dims& d, std::size_t rows, const ConvertOptions& opt)
{
    return std::min(double(d.y), double(rows) * opt.brickSize + 2 * opt.apron);
}

/// Bytes a band of @p rows brick rows keeps at a level of @p d voxels: its ring of up to
/// B + 2A + 2 window slices (the rows and A more on either side) in the store's type, and one
/// slab of about 8 MiB (at least one window) as floats, counted once more in the store's type for
/// the slices it becomes.
double bandBytes(const Dims& d, std::size_t rows, ValueType type, const ConvertOptions& opt)
{
    const double e = opt.brickSize + 2 * opt.apron;
    const double window = double(d.x) * windowRows(d, rows, opt);
    const double slab =
        std::max(std::min(double(8 << 20), double(d.z) * window * sizeof(float)), window * 4.0);
    return std::min(e + 2, double(d.z)) * window * double(valueTypeSize(type)) +
           slab * (1 + double(valueTypeSize(type)) / sizeof(float));
}

double physicalMemory()
{
    double physical = double(::sysconf(_SC_PHYS_PAGES)) * double(::sysconf(_SC_PAGESIZE));
    // A container's memory limit (cgroup v2), where one is set, is what the process may use.
    std::ifstream limit("/sys/fs/cgroup/memory.max");
    double cgroup = 0;
    if (limit >> cgroup && cgroup > 0) physical = std::min(physical, cgroup);
    return physical;
}

std::string gib(double bytes)
{
    char text[32];
    std::snprintf(text, sizeof text, "%.1f GiB", bytes / double(1u << 30));
    return text;
}

/// Each level in as few bands as the memory budget allows (the bands of a level as even as can
/// be); level 0 of a source that reads whole slices only is copied to a temporary file when it
/// takes more than one band.
std::vector<Plan> planLevels(const std::vector<Dims>& dims, ValueType type,
                             const ConvertOptions& opt, bool readsRows)
{
    // A budget beyond half the machine's memory would only make the working-set check refuse
    // what smaller bands convert.
    const double budget = opt.memoryBudget > 0
                              ? std::min(double(opt.memoryBudget), physicalMemory() / 2)
                              : std::min(double(std::size_t(2) << 30), physicalMemory() / 4);
    std::vector<Plan> plans;
    for (const Dims& d : dims) {
        Plan p;
        p.dims = d;
        const std::uint32_t rows = bricksAlong(d.y, opt.brickSize);
        std::uint32_t lo = 1, hi = rows;  // the most rows within the budget, at least one
        while (lo < hi) {
            const std::uint32_t mid = lo + (hi - lo + 1) / 2;
            if (bandBytes(d, mid, type, opt) <= budget)
                lo = mid;
            else
                hi = mid - 1;
        }
        p.bands = (rows + lo - 1) / lo;
        p.bandRows = (rows + p.bands - 1) / p.bands;
        p.copied = plans.empty() && p.bands > 1 && !readsRows;
        plans.push_back(p);
    }
    return plans;
}

/// Refuses, before anything is written, a conversion whose working set this machine cannot hold
/// or whose temporary level files its disk cannot. The converter cuts one level at a time, band
/// by band: it keeps one band's ring of slices, two files' worth of bricks in flight, and every
/// brick's index record until the index is written; the next level, averaged from this one, and
/// a copy of level 0 for a source that reads whole slices only, wait in temporary files.
void checkWorkingSet(const std::vector<Plan>& plans, std::size_t bricks, ValueType type,
                     const ConvertOptions& opt, const std::string& what, const std::string& folder)
{
    const double e = opt.brickSize + 2 * opt.apron;
    double band = 0;
    for (const Plan& p : plans) band = std::max(band, bandBytes(p.dims, p.bandRows, type, opt));
    // Copying a source that reads whole slices takes one slab of them (about 8 MiB, at least a
    // slice) as floats and as store values.
    const Dims& d = plans[0].dims;
    if (plans[0].copied)
        band = std::max(band, std::max(double(8 << 20), double(d.x) * double(d.y) * 4.0) *
                                  (1 + double(valueTypeSize(type)) / sizeof(float)));
    // The bricks of the file being filled and of the one being written (no more than there are).
    const std::size_t waiting = 2 * std::min<std::size_t>(std::size_t(opt.bricksPerFile), bricks);
    const double bytes =
        band + double(waiting) * e * e * e * sizeof(float) + double(bricks) * sizeof(BrickRecord);
    const double physical = physicalMemory();
    const std::string size = dimsText(d) + " at brick size " + std::to_string(opt.brickSize);
    if (physical > 0 && bytes > physical) {
        const double rows = windowRows(d, plans[0].bandRows, opt);
        const int slices = int(std::min(e + 2, double(d.z)));
        throw ValueError(what + ": converting " + size + " needs about " + gib(bytes) +
                         " of memory (the converter holds " + std::to_string(slices) +
                         (slices == 1 ? " slice" : " slices") + " of " + std::to_string(d.x) + "x" +
                         std::to_string(std::size_t(rows)) + " voxels, up to " +
                         std::to_string(waiting) + " bricks of " + std::to_string(int(e)) +
                         "^3 values waiting to be written (fewer with a smaller --bricks-per-file) "
                         "and one record for each of " +
                         std::to_string(bricks) + " bricks), more than this machine's " +
                         gib(physical));
    }
    auto levelBytes = [&](const Dims& l) {
        return double(l.x) * double(l.y) * double(l.z) * double(valueTypeSize(type));
    };
    double temporary = 0;
    for (std::size_t k = 0; k < plans.size(); ++k) {
        const double held = (k > 0 || plans[0].copied ? levelBytes(plans[k].dims) : 0) +
                            (k + 1 < plans.size() ? levelBytes(plans[k + 1].dims) : 0);
        temporary = std::max(temporary, held);
    }
    std::error_code ec;
    const fs::space_info space = fs::space(folder, ec);
    if (!ec && double(space.available) < temporary)
        throw ValueError(what + ": converting " + size + " needs about " + gib(temporary) +
                         " of temporary files in " + folder + " (the next pyramid level" +
                         (plans[0].copied ? ", and a copy of the source, which reads whole "
                                            "slices in order only"
                                          : "") +
                         "), more than the " + gib(double(space.available)) + " free there");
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
/// @return empty, or where the replaced store still lies and why it could not be removed.
std::string moveIntoPlace(const std::string& tmp, const std::string& path, bool replace)
{
    std::error_code ec;
    if (!replace) {
        if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) == 0)
            return {};
        if (errno == EEXIST)
            throw ValueError(path + ": appeared while the store was written; it was left as it is");
        if (errno != EINVAL && errno != ENOSYS)
            throw IoError(path + ": cannot rename the finished store into place (" +
                          std::strerror(errno) + ")");
        fs::rename(tmp, path, ec);
        if (ec)
            throw IoError(path + ": cannot rename the finished store into place (" + ec.message() +
                          ")");
        return {};
    }
    // The old store, once the new one is in place: what of it cannot be removed is reported.
    auto removeOld = [&](const std::string& old) -> std::string {
        fs::remove_all(old, ec);
        if (!ec) return {};
        return path + ": the replaced store could not be removed entirely (" + ec.message() +
               "); what is left of it is at " + old;
    };
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_EXCHANGE) == 0)
        return removeOld(tmp);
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
    return removeOld(old);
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
                CheckedVdbFile file;
                file.setCompression(flags);
                file.write(path, *grids, meta);
            } catch (const Error&) {
                throw;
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

/// A brick's transform: its index space -> the volume's physical space at its level.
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

/// Refuses, before anything is written, a spacing that is not finite and positive, or that
/// OpenVDB cannot make a transform of at some level (it refuses nearly singular matrices: a
/// voxel volume below about 1e-15, as for spacing given in metres at 1e-5).
void checkSpacing(const std::array<double, 3>& spacing, std::size_t levels,
                  const ConvertOptions& opt, const std::string& what)
{
    const std::string text =
        numberText(spacing[0]) + " " + numberText(spacing[1]) + " " + numberText(spacing[2]);
    for (double v : spacing)
        if (!(v > 0 && std::isfinite(v)))
            throw ValueError(what + ": voxel spacing " + text + ": expected 3 finite numbers > 0");
    for (std::uint32_t level : {std::uint32_t(0), std::uint32_t(levels - 1)}) {
        try {
            auto t = brickTransform(spacing, level, {0, 0, 0}, opt);
            const openvdb::Vec3d size = t->voxelSize();
            for (int a = 0; a < 3; ++a)
                if (!std::isfinite(size[a])) throw openvdb::ArithmeticError("infinite voxel");
        } catch (const openvdb::Exception& e) {
            throw ValueError(what + ": voxel spacing " + text +
                             " cannot be stored in OpenVDB transforms at level " +
                             std::to_string(level) + " (" + e.what() +
                             "); give the spacing in other units with --spacing (e.g. mm "
                             "rather than m)");
        }
    }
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
                    throw ValueError(
                        "--half: brick " + brickName(rec) + " holds " + numberText(x) +
                        ", beyond the 65504 a half float can hold (store f32, or use --quantize)");
                x = h + 0.0f;  // a tiny negative value rounds to -0, which the grid keeps as +0
            }
        } else if (mOpt.quantize > 0) {
            if ((hi - lo) / step > 2147483000.0)
                throw ValueError("--quantize " + numberText(mOpt.quantize) +
                                 ": too fine for brick " + brickName(rec) + " whose values span " +
                                 numberText(hi - lo));
            q.resize(v.size());
            for (std::size_t i = 0; i < v.size(); ++i) {
                float x = v[i];
                if (std::isnan(x)) q[i] = std::numeric_limits<std::int32_t>::min();
                else if (std::isinf(x)) q[i] = x > 0 ? std::numeric_limits<std::int32_t>::max() : std::numeric_limits<std::int32_t>::min() + 1;
                else q[i] = std::int32_t(std::llround((double(x) - lo) / step));
                v[i] = dequantize(q[i], lo, step);
            }
        }
        // The range of the values as read back (half floats and quantisation move them).
        const store::ValueRange stored =
            mOpt.half || mOpt.quantize > 0 ? store::rangeOf(v.data(), v.size()) : source;
        rec.min = stored.min;
        rec.max = stored.max;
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
        grid->setTransform(brickTransform(mSpacing, rec.level, rec.coord, mOpt));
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
    std::uint64_t bricksTotal = 0;
    std::unique_ptr<Progress> progress;  ///< made once the source is read (or copied)
    std::uint64_t bricksDone = 0;
};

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
    BandStream(std::uint32_t level, Dims dims, std::uint32_t by0, std::uint32_t by1, Shared& s,
               TempLevel<T>* next)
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
        tbb::parallel_for(j0, j1, [&](std::size_t j) {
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
            tbb::parallel_for(std::size_t(0), n, [&](std::size_t c) {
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
    Shared& mS;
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
void streamLevels(SliceSource& src, Shared& s, const std::vector<Plan>& plans,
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
    checkSpacing(info.spacing, dims.size(), opt, source.description());
    const std::vector<Plan> plans = planLevels(dims, info.type, opt, source.readsRows());
    checkWorkingSet(plans, total, info.type, opt, source.description(), parent.string());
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
    std::string leftover;
    try {
        records.reserve(total);
        FileWriter writer(tmp, opt, meta);
        Shared s{opt,   info.type, BrickMaker(opt, info.type, info.spacing), writer, records,
                 total, nullptr};
        switch (info.type) {
            case ValueType::U8:
                streamLevels<std::uint8_t>(source, s, plans, tmp, info);
                break;
            case ValueType::U16:
                streamLevels<std::uint16_t>(source, s, plans, tmp, info);
                break;
            case ValueType::F32:
                streamLevels<float>(source, s, plans, tmp, info);
                break;
        }
        writer.finish();
        writer.placeRecords(records);
        s.progress->finish();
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
        leftover = moveIntoPlace(tmp, path, replace);
        syncToDisk(parent.string());
    } catch (const IoError& e) {
        fs::remove_all(tmp, ec);
        // Name the store the user asked for, not its temporary folder, which is gone now.
        const std::string what = e.what(), prefix = tmp + "/";
        if (what.compare(0, prefix.size(), prefix) != 0) throw;
        throw IoError(path + ": " + what.substr(prefix.size()));
    } catch (...) {
        fs::remove_all(tmp, ec);
        throw;
    }

    ConvertReport rep;
    rep.info = info;
    for (const Plan& p : plans) rep.bands.push_back(p.bands);
    rep.sourceCopied = plans[0].copied;
    rep.leftover = leftover;
    for (const auto& f : info.files) rep.storeBytes += fs::file_size(fs::path(path) / f);
    rep.storeBytes += fs::file_size(fs::path(path) / store::kIndex) + fs::file_size(fs::path(path) / store::kManifest);
    rep.sourceBytes = d.x * d.y * d.z * valueTypeSize(info.type);
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rep.loss = source.loss();
    return rep;
}

}  // namespace brickcast
