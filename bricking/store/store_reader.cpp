// SPDX-License-Identifier: MIT
#include "store/brick_store.h"
#include "store/store_layout.h"
#include "store/vdb_grid_decoder.h"

#include "core/error.h"
#include "core/json_reader.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <tbb/task_arena.h>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>

#include <chrono>
#include <filesystem>
#include <fstream>

namespace brickcast {

namespace fs = std::filesystem;

/// One OpenVDB file of the store: a descriptor for positioned reads (shared by all readers:
/// pread is thread-safe), opened with its header on first use, and a pool of OpenVDB handles
/// for the reference reader, one per concurrent reader.
struct BrickStore::FilePool {
    std::string path;
    std::function<void()> check;  ///< throws when the file changed since the store was opened

    std::once_flag opened;
    int fd = -1;
    vdbfile::Header header;
    std::uint64_t size = 0;  ///< bytes when the store was opened
    std::atomic<bool> valuesChecked{false};  ///< a brick of this file had its values' CRC checked

    std::mutex mutex;
    std::vector<std::unique_ptr<openvdb::io::File>> free;

    ~FilePool()
    {
        if (fd >= 0) ::close(fd);
    }

    /// Opens the file and reads its header once; later calls return at once.
    void open()
    {
        std::call_once(opened, [this] {
            if (check) check();
            int f = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
            if (f < 0) throw cannotOpen();
            std::uint8_t head[vdbfile::kHeaderBytes];
            try {
                readAt(f, head, sizeof head, 0, nullptr);
                header = vdbfile::parseHeader(head, sizeof head, path);
            } catch (...) {
                ::close(f);
                throw;
            }
            fd = f;
        });
    }

    /// The error of an open() that failed, from errno.
    IoError cannotOpen() const
    {
        const int error = errno;
        std::string why = std::strerror(error);
        struct rlimit limit {};
        if (error == EMFILE && ::getrlimit(RLIMIT_NOFILE, &limit) == 0)
            why += "; this process may open " + std::to_string(limit.rlim_cur) +
                   " files: raise the limit (ulimit -n)";
        return IoError(path + ": cannot open brick file (" + why + ")");
    }

    /// Reads @p n bytes at @p offset: the header, or the bytes of brick @p r.
    void readAt(int f, std::uint8_t* out, std::size_t n, std::uint64_t offset, const BrickRecord* r) const
    {
        auto what = [r] { return r ? "brick " + brickName(*r) + "'s bytes" : std::string("its header"); };
        std::size_t done = 0;
        while (done < n) {
            ssize_t got = ::pread(f, out + done, n - done, off_t(offset + done));
            if (got < 0 && errno == EINTR) continue;
            if (got < 0) throw IoError(path + ": cannot read " + what() + " (" + std::strerror(errno) + ")");
            if (got == 0)
                throw FormatError(path + ": ends before the end of " + what() + " (expected bytes up to " + std::to_string(offset + n) +
                                  ", the file has " + std::to_string(offset + done) + ")");
            done += std::size_t(got);
        }
    }

    std::unique_ptr<openvdb::io::File> take()
    {
        {
            std::lock_guard<std::mutex> lock(mutex);
            if (!free.empty()) {
                auto f = std::move(free.back());
                free.pop_back();
                return f;
            }
        }
        if (check) check();
        auto f = std::make_unique<openvdb::io::File>(path);
        f->setCopyMaxBytes(0);  // read in place; never copy the file to a temporary
        f->open(false);
        return f;
    }

    void give(std::unique_ptr<openvdb::io::File> f)
    {
        std::lock_guard<std::mutex> lock(mutex);
        free.push_back(std::move(f));
    }
};

BrickStore::~BrickStore() = default;

std::unique_ptr<BrickStore> BrickStore::open(const std::string& path)
{
    openvdb::initialize();
    if (!fs::is_directory(path)) {
        if (fs::exists(path)) throw FormatError(path + ": not a brick store (expected a folder with " + store::kManifest + ")");
        throw IoError(path + ": no such brick store");
    }
    std::unique_ptr<BrickStore> s(new BrickStore);
    s->mPath = path;
    std::string manifest = (fs::path(path) / store::kManifest).string();
    if (!fs::exists(manifest)) throw FormatError(path + ": incomplete brick store (no " + store::kManifest + ")");
    s->mInfo = store::parseManifest(readJsonFile(manifest), manifest);

    std::string indexPath = (fs::path(path) / store::kIndex).string();
    std::ifstream in(indexPath, std::ios::binary);
    if (!in) throw IoError(indexPath + ": cannot open the brick index");
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    s->mRecords = store::decodeIndex(bytes, indexPath);
    if (s->mRecords.size() != s->mInfo.bricks)
        throw FormatError(indexPath + ": holds " + std::to_string(s->mRecords.size()) + " bricks, the manifest says " +
                          std::to_string(s->mInfo.bricks));
    for (std::size_t l = 0; l < s->mInfo.levels.size(); ++l) {
        const LevelInfo& li = s->mInfo.levels[l];
        for (std::size_t i = 0; i < li.brickCount(); ++i) {
            const BrickRecord& r = s->mRecords[li.firstRecord + i];
            std::size_t expect[3] = {i % li.bricks[0], (i / li.bricks[0]) % li.bricks[1], i / (std::size_t(li.bricks[0]) * li.bricks[1])};
            if (r.level != l || r.coord[0] != expect[0] || r.coord[1] != expect[1] || r.coord[2] != expect[2] ||
                r.file >= s->mInfo.files.size())
                throw FormatError(indexPath + ": record " + std::to_string(li.firstRecord + i) + " (" + brickName(r) +
                                  ") is out of place or names a missing file");
        }
    }
    s->mStamps.push_back(stampOf(manifest));
    s->mStamps.push_back(stampOf(indexPath));
    for (const std::string& f : s->mInfo.files) {
        auto pool = std::make_unique<FilePool>();
        pool->path = (fs::path(path) / f).string();
        s->mStamps.push_back(stampOf(pool->path));
        pool->size = s->mStamps.back().size;
        const BrickStore* self = s.get();
        const std::size_t stamp = s->mStamps.size() - 1;
        pool->check = [self, stamp] { self->checkStamp(self->mStamps[stamp]); };
        s->mPools.push_back(std::move(pool));
    }
    s->openPayloads();
    s->openLodErrors();
    raiseOpenFileLimit(s->mInfo.files.size());
    return s;
}

void BrickStore::openLodErrors()
{
    if (!mInfo.lodError) return;
    const std::string path = (fs::path(mPath) / mInfo.lodError->file).string();
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open the levels' differences from level 0 (manifest lod_error)");
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (bytes.size() != mRecords.size() * sizeof(float))
        throw FormatError(path + ": holds " + std::to_string(bytes.size()) + " bytes, expected " +
                          std::to_string(mRecords.size() * sizeof(float)) + " (a float for each of the " +
                          std::to_string(mRecords.size()) + " bricks)");
    if (store::hashOf(bytes.data(), bytes.size()) != mInfo.lodError->hash)
        throw FormatError(path + ": its checksum does not match the manifest's lod_error.xxh3 (the file is corrupt)");
    mLodErrors.resize(mRecords.size());
    std::memcpy(mLodErrors.data(), bytes.data(), bytes.size());
    for (std::size_t r = 0; r < mLodErrors.size(); ++r)
        if (!(mLodErrors[r] >= 0 && std::isfinite(mLodErrors[r])) || (mRecords[r].level == 0 && mLodErrors[r] != 0))
            throw FormatError(path + ": brick " + brickName(mRecords[r]) + " has " + std::to_string(mLodErrors[r]) +
                              ", expected a finite number >= 0 (0 at level 0)");
    mStamps.push_back(stampOf(path));
}

void BrickStore::raiseOpenFileLimit(std::size_t files)
{
    // Each brick file read, and each file the reference reader (info --verify) has open on each
    // thread, holds a descriptor, and a store keeps 256 bricks a file: the 2048^3 store has more
    // files than the usual soft limit of 1024. The soft limit is raised toward the hard one (what
    // `ulimit -n` in the shell would do), never lowered.
    struct rlimit limit {};
    if (::getrlimit(RLIMIT_NOFILE, &limit) != 0) return;
    const rlim_t want = rlim_t(4 * files + 1024);
    if (limit.rlim_cur == RLIM_INFINITY || limit.rlim_cur >= want) return;
    limit.rlim_cur = limit.rlim_max == RLIM_INFINITY ? want : std::min(want, limit.rlim_max);
    ::setrlimit(RLIMIT_NOFILE, &limit);
}

BrickStore::Stamp BrickStore::stampOf(const std::string& path)
{
    struct stat st {};
    Stamp s;
    s.path = path;
    if (::stat(path.c_str(), &st) != 0) {
        s.size = std::uint64_t(-1);  // missing: any later stat differs unless it is still missing
        return s;
    }
    s.size = std::uint64_t(st.st_size);
    s.mtimeNs = std::int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
    return s;
}

void BrickStore::checkStamp(const Stamp& opened) const
{
    Stamp now = stampOf(opened.path);
    if (now.size == opened.size && now.mtimeNs == opened.mtimeNs) return;
    std::string how = now.size == std::uint64_t(-1) ? "was removed"
                      : opened.size == std::uint64_t(-1) ? "appeared"
                      : now.size != opened.size ? "changed size from " + std::to_string(opened.size) + " to " +
                                                      std::to_string(now.size) + " bytes"
                                                : "was modified";
    throw FormatError(mPath + ": the store changed on disk since it was opened (" + opened.path + " " + how +
                      "); open it again");
}

void BrickStore::checkUnchanged() const
{
    for (const Stamp& s : mStamps) checkStamp(s);
}

std::optional<BrickRecord> BrickStore::record(int level, const std::array<std::uint32_t, 3>& c) const
{
    if (level < 0 || std::size_t(level) >= mInfo.levels.size()) return std::nullopt;
    const LevelInfo& l = mInfo.levels[std::size_t(level)];
    if (c[0] >= l.bricks[0] || c[1] >= l.bricks[1] || c[2] >= l.bricks[2]) return std::nullopt;
    return mRecords[l.firstRecord + c[0] + std::size_t(l.bricks[0]) * (c[1] + std::size_t(l.bricks[1]) * c[2])];
}

namespace {

/// An Int32 brick's values: a u8/u16 store's integers, or a quantised store's codes mapped back
/// (with the reserved codes for NaN and the infinities).
void intsToValues(const std::int32_t* q, std::size_t n, double quantize, std::optional<double> offset,
                  std::optional<double> step, const std::function<std::string()>& where, float* out)
{
    if (quantize <= 0) {
        for (std::size_t i = 0; i < n; ++i) out[i] = float(q[i]);
        return;
    }
    if (!offset || !step) throw FormatError(where() + ": quantised brick without bc:quant_offset/bc:quant_step");
    for (std::size_t i = 0; i < n; ++i) {
        const std::int32_t v = q[i];
        if (v == std::numeric_limits<std::int32_t>::min()) out[i] = std::numeric_limits<float>::quiet_NaN();
        else if (v == std::numeric_limits<std::int32_t>::min() + 1) out[i] = -std::numeric_limits<float>::infinity();
        else if (v == std::numeric_limits<std::int32_t>::max()) out[i] = std::numeric_limits<float>::infinity();
        else out[i] = float(*offset + double(v) * *step);
    }
}

/// Runs @p step, which reports errors by file only (opening a brick file, checking it against
/// the store), and names brick @p r in what it throws.
template <typename Step>
void namingBrick(const BrickRecord& r, Step&& step)
{
    try {
        step();
    } catch (const IoError& ex) {
        throw IoError("brick " + brickName(r) + ": " + ex.what());
    } catch (const FormatError& ex) {
        throw FormatError("brick " + brickName(r) + ": " + ex.what());
    }
}

}  // namespace

std::string BrickStore::where(const BrickRecord& r) const
{
    return "brick " + brickName(r) + " in " + mPools.at(r.file)->path;
}

BrickData BrickStore::read(const BrickRecord& r, ReadTiming* timing) const
{
    const int e = mInfo.edge();
    BrickData out;
    out.edge = e;
    out.constant = r.constant();
    out.values.resize(std::size_t(e) * e * e);
    readInto(r, out.values.data(), timing);
    return out;
}

void BrickStore::readInto(const BrickRecord& r, float* values, ReadTiming* timing) const
{
    readGrid(r, values, timing, nullptr);
}

BrickStore::StoredGrid BrickStore::readStored(const BrickRecord& r) const
{
    StoredGrid g;
    std::vector<float> values(std::size_t(mInfo.edge()) * mInfo.edge() * mInfo.edge());
    readGrid(r, values.data(), nullptr, &g);
    return g;
}

void BrickStore::readGrid(const BrickRecord& r, float* values, ReadTiming* timing, StoredGrid* stored) const
{
    using Clock = std::chrono::steady_clock;
    auto stage = [timing](double ReadTiming::*field, Clock::time_point& t0) {
        if (!timing) return;
        auto t1 = Clock::now();
        timing->*field += std::chrono::duration<double>(t1 - t0).count();
        t0 = t1;
    };
    const int e = mInfo.edge();
    const std::size_t n = std::size_t(e) * e * e;
    if (r.constant()) {
        std::fill(values, values + n, float(r.min));
        return;
    }
    FilePool& pool = *mPools.at(r.file);
    thread_local std::vector<std::uint8_t> buffer;
    std::vector<std::uint8_t>& bytes = stored ? stored->bytes : buffer;
    thread_local std::vector<std::int32_t> ints;
    auto t0 = Clock::now();
    try {
        // The index is trusted only as far as the file reaches, and no further than a grid can
        // be long (its values four times over, plus uncompressed tile tables of 32^3 and 16^3
        // entries), so a bad length neither allocates nor reads beyond that.
        const std::uint64_t longest = std::uint64_t(n) * sizeof(float) * 4 + (1u << 20);
        if (r.length > longest || r.length > pool.size || r.offset > pool.size - r.length)
            throw FormatError(where(r) + ": the index places it at bytes " + std::to_string(r.offset) + " to " +
                              std::to_string(r.offset + r.length) + ", beyond the file's " +
                              std::to_string(pool.size) + " bytes or longer than a brick can be");
        namingBrick(r, [&] { pool.open(); });
        bytes.resize(r.length);
        pool.readAt(pool.fd, bytes.data(), bytes.size(), r.offset, &r);
        stage(&ReadTiming::read, t0);
        const bool intact = store::hashOf(bytes.data(), bytes.size()) == r.hash;
        stage(&ReadTiming::hash, t0);
        if (!intact) throw FormatError(where(r) + ": checksum mismatch (its stored bytes are corrupt)");
        // u8/u16 and quantised stores hold Int32 grids, f32 stores FloatGrids. A u8/u16 brick's
        // values are its floats (the decoder converts them as it places the leaves); quantised
        // ones are decoded from their codes here.
        const bool quantised = mInfo.quantize > 0;
        if (quantised) ints.resize(n);
        vdbfile::Decoded d;
        try {
            d = vdbfile::decodeGrid(bytes.data(), bytes.size(), r.offset, pool.header, store::gridName(r), e,
                                    values, quantised ? ints.data() : nullptr, stored ? &stored->blocks : nullptr,
                                    /*intsAsFloats=*/mInfo.type != ValueType::F32 && !quantised);
        } catch (const FormatError& ex) {
            throw FormatError(where(r) + ": " + ex.what());
        }
        const bool integer = mInfo.type != ValueType::F32 || quantised;
        if (d.integer != integer)
            throw FormatError(where(r) + ": holds " + (d.integer ? "an Int32Grid" : "a FloatGrid") + " where the store keeps " +
                              (integer ? "Int32Grids" : "FloatGrids"));
        if (quantised)
            intsToValues(ints.data(), n, mInfo.quantize, d.quantOffset, d.quantStep, [&] { return where(r); }, values);
        // Reads trust the decoder once the bytes' hash matches; the first brick of each file
        // also has its values checked against the CRC written at conversion, so a file the
        // decoder reads differently from OpenVDB is caught at once rather than rendered.
        if (!pool.valuesChecked.load(std::memory_order_relaxed) && !pool.valuesChecked.exchange(true) &&
            store::crcOf(values, n) != r.crc)
            throw FormatError(where(r) + ": decodes to values other than those written (checksum mismatch)");
        stage(&ReadTiming::decode, t0);
    } catch (const Error&) {
        namingBrick(r,
                    [&] { pool.check(); });  // a file rewritten under the reader is named as such
        throw;
    }
}

BrickData BrickStore::readWithOpenVdb(const BrickRecord& r) const
{
    const int e = mInfo.edge();
    BrickData out;
    out.edge = e;
    out.constant = r.constant();
    const std::size_t n = std::size_t(e) * e * e;
    if (r.constant()) {
        out.values.assign(n, float(r.min));
        return out;
    }
    FilePool& pool = *mPools.at(r.file);
    out.values.resize(n);
    openvdb::CoordBBox box(openvdb::Coord(0), openvdb::Coord(e - 1));
    try {
        // OpenVDB frees a grid's tree with parallel loops: for one brick's few nodes, waking TBB
        // workers costs more than the work, so the read runs in a one-thread arena of the
        // calling thread.
        thread_local tbb::task_arena serial(1);
        serial.execute([&] {
            auto file = pool.take();
            // A handle whose read throws is dropped with the exception, not returned to the pool.
            openvdb::GridBase::Ptr grid = file->readGrid(store::gridName(r));
            pool.give(std::move(file));
            if (auto g = openvdb::gridPtrCast<openvdb::FloatGrid>(grid)) {
                openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box, out.values.data());
                openvdb::tools::copyToDense(*g, dense, true);
            } else if (auto gi = openvdb::gridPtrCast<openvdb::Int32Grid>(grid)) {
                std::vector<std::int32_t> q(n);
                openvdb::tools::Dense<std::int32_t, openvdb::tools::LayoutXYZ> dense(box, q.data());
                openvdb::tools::copyToDense(*gi, dense, true);
                auto value = [&](const char* key) -> std::optional<double> {
                    if (auto m = gi->getMetadata<openvdb::DoubleMetadata>(key)) return m->value();
                    return std::nullopt;
                };
                intsToValues(q.data(), n, mInfo.quantize, value("bc:quant_offset"), value("bc:quant_step"),
                             [&] { return where(r); }, out.values.data());
            } else {
                throw FormatError(where(r) + ": unexpected grid type " + grid->valueType());
            }
        });
    } catch (const Error&) {
        pool.check();
        throw;
    } catch (const std::exception& ex) {
        pool.check();
        throw FormatError(where(r) + ": cannot be read (" + ex.what() + ")");
    }
    return out;
}

BrickData BrickStore::readVerified(const BrickRecord& r) const
{
    BrickData d = read(r);
    const std::size_t n = d.values.size();
    // A constant brick's values are its record's: the checksum written with them checks the
    // record's value (and its constant flag).
    if (store::crcOf(d.values.data(), n) != r.crc) {
        if (d.constant)
            throw FormatError(where(r) + ": its record's constant value " +
                              std::to_string(d.values[0]) + " does not match its checksum");
        pool(r).check();
        throw FormatError(where(r) + ": checksum mismatch (its values differ from those written)");
    }
    if (!d.constant) {
        BrickData reference = readWithOpenVdb(r);
        if (std::memcmp(reference.values.data(), d.values.data(), n * sizeof(float)) != 0)
            throw FormatError(where(r) + ": OpenVDB's own reader gives different values");
    }
    // The record's range and flags, which readers trust without reading the brick (empty-space
    // skipping), against the values.
    const store::ValueRange range = store::rangeOf(d.values.data(), n);
    if (!d.constant && (range.min != r.min || range.max != r.max))
        throw FormatError(where(r) + ": its record's range [" + std::to_string(r.min) + ", " +
                          std::to_string(r.max) + "] is not its values' [" +
                          std::to_string(range.min) + ", " + std::to_string(range.max) + "]");
    if (range.nonFinite != bool(r.flags & BrickRecord::kNonFinite))
        throw FormatError(where(r) +
                          (range.nonFinite
                               ? ": holds NaN or infinite values its record does not flag"
                               : ": its record flags NaN or infinite values it does not hold"));
    return d;
}

Volume readStoreLevel(const BrickStore& store, int level, std::size_t maxVoxels)
{
    const StoreInfo& info = store.info();
    if (level < 0 || std::size_t(level) >= info.levels.size())
        throw ValueError(store.path() + ": no level " + std::to_string(level) + " (the store has " +
                         std::to_string(info.levels.size()) + ")");
    const LevelInfo& l = info.levels[std::size_t(level)];
    std::size_t n = checkedVoxelCount(l.dims, 4, store.path());
    if (n > maxVoxels)
        throw ValueError(store.path() + ": level " + std::to_string(level) + " has " + std::to_string(n) +
                         " voxels, too many to hold in core (at most " + std::to_string(maxVoxels) + ")");
    ValueType t = info.half || info.quantize > 0 ? ValueType::F32 : info.type;
    double scale = double(1u << level);
    Volume v(l.dims, t, {info.spacing[0] * scale, info.spacing[1] * scale, info.spacing[2] * scale});
    const int b = info.brickSize, a = info.apron, e = info.edge();
    for (std::size_t i = 0; i < l.brickCount(); ++i) {
        const BrickRecord& r = store.records()[l.firstRecord + i];
        BrickData d = store.read(r);
        for (int k = 0; k < b; ++k)
            for (int j = 0; j < b; ++j)
                for (int x = 0; x < b; ++x) {
                    std::size_t vx = r.coord[0] * std::size_t(b) + std::size_t(x), vy = r.coord[1] * std::size_t(b) + std::size_t(j),
                                vz = r.coord[2] * std::size_t(b) + std::size_t(k);
                    if (vx >= l.dims.x || vy >= l.dims.y || vz >= l.dims.z) continue;
                    v.set(vx, vy, vz, d.values[(std::size_t(k + a) * std::size_t(e) + std::size_t(j + a)) * std::size_t(e) + std::size_t(x + a)]);
                }
    }
    v.setDescription("store " + store.path() + " level " + std::to_string(level));
    return v;
}

std::uint64_t BrickStore::bytesOnDisk() const
{
    std::uint64_t total = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(mPath, ec))
        if (e.is_regular_file()) total += e.file_size();
    return total;
}

}  // namespace brickcast
