// SPDX-License-Identifier: MIT
#include "store/vdb_grid_decoder.h"

#include "core/error.h"

#include <blosc.h>
#include <openvdb/io/Compression.h>
#include <openvdb/io/io.h>
#include <openvdb/math/Transform.h>
#include <openvdb/openvdb.h>
#include <openvdb/util/NodeMasks.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <istream>
#include <limits>
#include <streambuf>
#include <type_traits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define BRICKCAST_AVX512_SPREAD 1
#endif

namespace brickcast::vdbfile {

namespace {

using openvdb::Index;

template <typename T>
void spreadPortable(const std::uint64_t* words, std::size_t wordCount, const T* active,
                    T background, T* out)
{
    std::fill(out, out + 64 * wordCount, background);
    std::size_t k = 0;
    for (std::size_t w = 0; w < wordCount; ++w)
        for (std::uint64_t word = words[w]; word; word &= word - 1)
            out[(w << 6) + std::size_t(__builtin_ctzll(word))] = active[k++];
}

#if defined(BRICKCAST_AVX512_SPREAD)
/// 16 values an instruction: an expanding load takes the next popcount(bits) active values into
/// the lanes whose bit is set and keeps the background in the others (it reads no value beyond
/// the last one it places).
__attribute__((target("avx512f"))) void spreadAvx512(const std::uint64_t* words,
                                                     std::size_t wordCount,
                                                     const std::uint32_t* active,
                                                     std::uint32_t background, std::uint32_t* out)
{
    const __m512i fill = _mm512_set1_epi32(int(background));
    for (std::size_t w = 0; w < wordCount; ++w)
        for (int part = 0; part < 4; ++part, out += 16) {
            const auto bits = __mmask16(words[w] >> (16 * part));
            _mm512_storeu_si512(out, _mm512_mask_expandloadu_epi32(fill, bits, active));
            active += __builtin_popcount(unsigned(bits));
        }
}

bool haveAvx512()
{
    static const bool have = __builtin_cpu_supports("avx512f");
    return have;
}
#endif

}  // namespace

template <typename T>
void spreadOverMask(const std::uint64_t* words, std::size_t wordCount, const T* active,
                    T background, T* out, SpreadPath path)
{
    static_assert(sizeof(T) == 4, "32-bit values");
#if defined(BRICKCAST_AVX512_SPREAD)
    if (path == SpreadPath::Best && haveAvx512()) {
        std::uint32_t fill;
        std::memcpy(&fill, &background, 4);
        spreadAvx512(words, wordCount, reinterpret_cast<const std::uint32_t*>(active), fill,
                     reinterpret_cast<std::uint32_t*>(out));
        return;
    }
#endif
    (void)path;
    spreadPortable(words, wordCount, active, background, out);
}

template void spreadOverMask<float>(const std::uint64_t*, std::size_t, const float*, float, float*,
                                    SpreadPath);
template void spreadOverMask<std::int32_t>(const std::uint64_t*, std::size_t, const std::int32_t*,
                                           std::int32_t, std::int32_t*, SpreadPath);

namespace {

/// A seekable input stream buffer over bytes in memory (OpenVDB's decoder seeks past the values
/// it is told to skip).
class MemoryBuf : public std::streambuf {
public:
    void reset(const std::uint8_t* bytes, std::size_t n)
    {
        char* p = const_cast<char*>(reinterpret_cast<const char*>(bytes));
        setg(p, p, p + n);
    }
    std::size_t position() const { return std::size_t(gptr() - eback()); }
    std::size_t left() const { return std::size_t(egptr() - gptr()); }
    const std::uint8_t* here() const { return reinterpret_cast<const std::uint8_t*>(gptr()); }
    /// Moves past @p n bytes, which the caller has checked are there (the hot path of the leaves,
    /// where istream's sentry and virtual calls cost more than the copying); never past the end.
    void skip(std::size_t n) { setg(eback(), gptr() + std::min(n, left()), egptr()); }
    std::size_t size() const { return std::size_t(egptr() - eback()); }
    const std::uint8_t* data() const { return reinterpret_cast<const std::uint8_t*>(eback()); }

protected:
    pos_type seekoff(off_type off, std::ios_base::seekdir dir,
                     std::ios_base::openmode which) override
    {
        if (!(which & std::ios_base::in)) return pos_type(off_type(-1));
        const off_type size = egptr() - eback();
        const off_type base = dir == std::ios_base::beg   ? 0
                              : dir == std::ios_base::cur ? off_type(gptr() - eback())
                                                          : size;
        const off_type target = base + off;
        if (target < 0 || target > size) return pos_type(off_type(-1));
        setg(eback(), eback() + target, egptr());
        return pos_type(target);
    }
    pos_type seekpos(pos_type pos, std::ios_base::openmode which) override
    {
        return seekoff(off_type(pos), std::ios_base::beg, which);
    }
};

template <typename T>
T take(std::istream& is)
{
    T v{};
    is.read(reinterpret_cast<char*>(&v), sizeof(T));
    return v;
}

/// OpenVDB's strings: a 32-bit length, then the characters.
std::string takeString(std::istream& is, std::size_t limit = 1 << 20)
{
    const auto n = take<std::uint32_t>(is);
    if (!is || n > limit) {
        is.setstate(std::ios::failbit);
        return {};
    }
    std::string s(n, '\0');
    is.read(s.data(), std::streamsize(n));
    return s;
}

/// A whole 8^3 leaf (z fastest) into the brick (x fastest, @p e per axis) at @p o: for each y an
/// 8x8 transpose, done as four 4x4 transposes of 32-bit lanes where SSE2 is there (x86-64 always
/// has it): 128 loads and stores a leaf instead of 512 of each. Int32 values bound for a float
/// brick are converted on the way (Out(v), as a separate pass would, without the pass).
template <typename T, typename Out>
void storeLeaf(const T* leaf, Out* out, std::size_t e, const openvdb::Coord& o)
{
    static_assert(sizeof(T) == 4 && sizeof(Out) == 4, "32-bit values");
    static_assert(
        std::is_same_v<T, Out> || (std::is_same_v<T, std::int32_t> && std::is_same_v<Out, float>),
        "a float brick of Int32 values is the one conversion");
    // The leaf's first row and the stride, as locals: the stores below may alias anything
    // (__m128 types do), which would make the compiler reload o from memory after each one.
    Out* const base = out + (std::size_t(o[2]) * e + std::size_t(o[1])) * e + std::size_t(o[0]);
    auto row = [base, e](int z, int y) { return base + (std::size_t(z) * e + std::size_t(y)) * e; };
#if defined(__SSE2__)
    auto put = [](Out* dst, __m128i v) {
        if constexpr (std::is_same_v<T, Out>)
            _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), v);
        else
            _mm_storeu_ps(dst, _mm_cvtepi32_ps(v));
    };
    for (int y = 0; y < 8; ++y)
        for (int x0 = 0; x0 < 8; x0 += 4)
            for (int z0 = 0; z0 < 8; z0 += 4) {
                __m128i r[4];
                for (int i = 0; i < 4; ++i)
                    r[i] = _mm_loadu_si128(
                        reinterpret_cast<const __m128i*>(leaf + ((x0 + i) << 6) + (y << 3) + z0));
                const __m128i t0 = _mm_unpacklo_epi32(r[0], r[1]),
                              t1 = _mm_unpacklo_epi32(r[2], r[3]);
                const __m128i t2 = _mm_unpackhi_epi32(r[0], r[1]),
                              t3 = _mm_unpackhi_epi32(r[2], r[3]);
                put(row(z0 + 0, y) + x0, _mm_unpacklo_epi64(t0, t1));
                put(row(z0 + 1, y) + x0, _mm_unpackhi_epi64(t0, t1));
                put(row(z0 + 2, y) + x0, _mm_unpacklo_epi64(t2, t3));
                put(row(z0 + 3, y) + x0, _mm_unpackhi_epi64(t2, t3));
            }
#else
    for (int z = 0; z < 8; ++z)
        for (int y = 0; y < 8; ++y)
            for (int x = 0; x < 8; ++x) row(z, y)[x] = Out(leaf[(x << 6) + (y << 3) + z]);
#endif
}

/// Per-thread buffers, reused from read to read.
template <typename T>
struct Scratch {
    MemoryBuf buf;
    std::istream is{&buf};
    openvdb::io::StreamMetadata::Ptr meta = std::make_shared<openvdb::io::StreamMetadata>();
    std::vector<T> tiles5, tiles4, active;
    std::vector<openvdb::Coord> leaves;
    /// The brick in cells of 8^3 voxels, x fastest: the value of each cell no leaf covers (a
    /// node's tile, or the background where no node is), and whether a leaf does.
    std::vector<T> cellValue;
    std::vector<std::uint8_t> cellLeaf;
};

template <typename T>
Scratch<T>& scratch()
{
    thread_local Scratch<T> s;
    return s;
}

/// The serialised tree of a Tree<Root<Internal<Internal<Leaf<T, 3>, 4>, 5>>> (every standard
/// grid type), read into a dense brick of Out (T, or float for Int32 values).
template <typename T, typename Out = T>
class TreeDecoder {
public:
    TreeDecoder(Scratch<T>& s, std::uint32_t compression, int edge, bool fromHalf, Out* out,
                std::size_t base, std::vector<ValueBlock>* valueBlocks)
        : mS(s),
          mIs(s.is),
          mCompression(compression),
          mEdge(edge),
          mHalf(fromHalf),
          mOut(out),
          mBase(base),
          mValueBlocks(valueBlocks)
    {
        mS.leaves.clear();
    }

    void decode()
    {
        if (take<std::int32_t>(mIs) != 1) fail("the tree does not hold exactly one buffer");
        mBackground = take<T>(mIs);
        openvdb::io::setGridBackgroundValuePtr(mIs, &mBackground);
        // Voxels in no node at all take the background, as in copyToDense.
        mCells = (mEdge + 7) / 8;
        const std::size_t cells = std::size_t(mCells) * std::size_t(mCells) * std::size_t(mCells);
        mS.cellValue.assign(cells, mBackground);
        mS.cellLeaf.assign(cells, 0);
        const auto numTiles = take<std::uint32_t>(mIs), numChildren = take<std::uint32_t>(mIs);
        check("root node");
        for (std::uint32_t i = 0; i < numTiles; ++i) {
            openvdb::Coord o = takeCoord();
            T value = take<T>(mIs);
            take<char>(mIs);  // active
            check("root tile");
            checkRootOrigin(o);
            addFill(o, 1 << 12, value);
        }
        for (std::uint32_t i = 0; i < numChildren; ++i) {
            openvdb::Coord o = takeCoord();
            check("root child");
            checkRootOrigin(o);
            readInternal5(o);
        }
        fillCells();
        readLeafBuffers();
    }

private:
    [[noreturn]] static void fail(const std::string& what) { throw FormatError(what); }
    void check(const char* where, const char* part = "")
    {
        if (!mIs) fail(std::string("truncated or malformed grid (in its ") + where + part + ")");
    }

    /// The root's entries lie on multiples of 4096 (OpenVDB rounds them so), and so every node
    /// below on multiples of its size, which the cells of 8^3 voxels rely on.
    static void checkRootOrigin(const openvdb::Coord& o)
    {
        for (int a = 0; a < 3; ++a)
            if (o[a] & ((1 << 12) - 1))
                fail("a root node entry at (" + std::to_string(o[0]) + ", " + std::to_string(o[1]) +
                     ", " + std::to_string(o[2]) + ") is not on the tree's 4096-voxel grid");
    }

    openvdb::Coord takeCoord()
    {
        std::int32_t v[3];
        mIs.read(reinterpret_cast<char*>(v), sizeof v);
        return openvdb::Coord(v[0], v[1], v[2]);
    }

    /// The part of the cube [o, o + size)^3 inside the brick; false when there is none.
    bool clip(const openvdb::Coord& o, std::int64_t size, std::array<int, 3>& lo,
              std::array<int, 3>& hi) const
    {
        for (int a = 0; a < 3; ++a) {
            const std::int64_t l = std::max<std::int64_t>(0, o[a]),
                               h = std::min<std::int64_t>(mEdge, std::int64_t(o[a]) + size);
            if (l >= h) return false;
            lo[std::size_t(a)] = int(l);
            hi[std::size_t(a)] = int(h);
        }
        return true;
    }

    std::size_t cellIndex(int cx, int cy, int cz) const
    {
        return (std::size_t(cz) * std::size_t(mCells) + std::size_t(cy)) * std::size_t(mCells) +
               std::size_t(cx);
    }

    /// A tile of @p size voxels per axis at @p o: its value for the cells it covers. Nodes lie on
    /// multiples of 8 and the brick starts at 0, so a tile covers whole cells (the last cell of
    /// an axis is cut by the brick's edge, for tile and leaf alike).
    void addFill(const openvdb::Coord& o, std::int64_t size, T value)
    {
        std::array<int, 3> lo{}, hi{};
        if (!clip(o, size, lo, hi)) return;
        for (int cz = lo[2] >> 3; cz < (hi[2] + 7) >> 3; ++cz)
            for (int cy = lo[1] >> 3; cy < (hi[1] + 7) >> 3; ++cy)
                for (int cx = lo[0] >> 3; cx < (hi[0] + 7) >> 3; ++cx)
                    mS.cellValue[cellIndex(cx, cy, cz)] = value;
    }

    /// Writes every cell no leaf covers. Neighbouring cells along x of the same value make one
    /// run, and a run across the whole brick fills its rows of a slice as one block: a CT brick's
    /// tiles were thousands of 8-value fills, a quarter of its decoding under perf.
    void fillCells()
    {
        const std::size_t e = std::size_t(mEdge);
        auto same = [](const T& a, const T& b) { return std::memcmp(&a, &b, sizeof(T)) == 0; };
        for (int cz = 0; cz < mCells; ++cz) {
            const int z0 = cz * 8, z1 = std::min(mEdge, z0 + 8);
            for (int cy = 0; cy < mCells; ++cy) {
                const int y0 = cy * 8, y1 = std::min(mEdge, y0 + 8);
                for (int cx = 0; cx < mCells;) {
                    const std::size_t first = cellIndex(cx, cy, cz);
                    if (mS.cellLeaf[first]) {
                        ++cx;
                        continue;
                    }
                    const T v = mS.cellValue[first];
                    int end = cx + 1;
                    while (end < mCells && !mS.cellLeaf[first + std::size_t(end - cx)] &&
                           same(mS.cellValue[first + std::size_t(end - cx)], v))
                        ++end;
                    const std::size_t x0 = std::size_t(cx) * 8,
                                      x1 = std::min(e, std::size_t(end) * 8);
                    for (int z = z0; z < z1; ++z) {
                        Out* slice = mOut + std::size_t(z) * e * e;
                        if (x0 == 0 && x1 == e)  // whole rows: one block
                            std::fill(slice + std::size_t(y0) * e, slice + std::size_t(y1) * e,
                                      Out(v));
                        else
                            for (int y = y0; y < y1; ++y)
                                std::fill(slice + std::size_t(y) * e + x0,
                                          slice + std::size_t(y) * e + x1, Out(v));
                    }
                    cx = end;
                }
            }
        }
    }

    /// A node's tile values. When no tile is active and every inactive value is the background
    /// (what a brick's nodes hold, and the metadata byte says so), they are skipped, not decoded.
    template <typename MaskT>
    bool readTiles(const MaskT& valueMask, std::vector<T>& tiles)
    {
        if (maskCompressed() && valueMask.isOff() &&
            mIs.peek() == openvdb::io::NO_MASK_OR_INACTIVE_VALS) {
            // The metadata byte, then a buffer of no values: nothing for half floats, else the
            // codec's size field (if any) and what it counts (Blosc's header). Skipped here, as
            // readCompressedValues would, without its lookups of the stream's metadata by name.
            const ValueBlock empty = checkBuffer(1, 0);
            mS.buf.skip(mHalf ? 1 : empty.offset + empty.stored - mBase - mS.buf.position());
            return false;
        }
        tiles.resize(MaskT::SIZE);
        readValues(valueMask, tiles.data(), false);
        return true;
    }

    /// Calls @p f(n, origin) for every entry of a node (2^L per axis, entries of 2^C voxels) at
    /// @p origin that overlaps the brick.
    template <int L, int C, typename F>
    void forEntriesInBrick(const openvdb::Coord& origin, F&& f) const
    {
        std::array<std::int64_t, 3> first{}, last{};
        for (int a = 0; a < 3; ++a) {
            const std::int64_t rel0 = -std::int64_t(origin[a]),
                               rel1 = std::int64_t(mEdge) - 1 - origin[a];
            first[std::size_t(a)] = std::max<std::int64_t>(0, rel0 >= 0 ? rel0 >> C : 0);
            last[std::size_t(a)] =
                std::min<std::int64_t>((1 << L) - 1, rel1 >> C);  // arithmetic shift: floor
            if (rel1 < 0 || first[std::size_t(a)] > last[std::size_t(a)]) return;
        }
        for (std::int64_t x = first[0]; x <= last[0]; ++x)
            for (std::int64_t y = first[1]; y <= last[1]; ++y)
                for (std::int64_t z = first[2]; z <= last[2]; ++z)
                    f(Index((x << (2 * L)) | (y << L) | z),
                      childOrigin(origin, Index((x << (2 * L)) | (y << L) | z), L, C));
    }

    /// The origin of entry @p n of a node at @p origin (2^L entries per axis of 2^C voxels).
    static openvdb::Coord childOrigin(const openvdb::Coord& origin, Index n, int L, int C)
    {
        const std::int64_t local[3] = {std::int64_t(n >> (2 * L)),
                                       std::int64_t((n >> L) & ((1u << L) - 1)),
                                       std::int64_t(n & ((1u << L) - 1))};
        openvdb::Coord c;
        for (int a = 0; a < 3; ++a) {
            const std::int64_t v = std::int64_t(origin[a]) + (local[a] << C);
            if (v > std::numeric_limits<std::int32_t>::max())
                fail("a node lies outside OpenVDB's index space");
            c[a] = std::int32_t(v);
        }
        return c;
    }

    /// An internal node of 2^L entries per axis, each of 2^C voxels, at @p origin: its masks
    /// and tiles (the tiles inside the brick become fills), then @p child(origin) for each child.
    template <int L, int C, typename Child>
    void readInternal(const openvdb::Coord& origin, std::vector<T>& tiles, const char* what,
                      Child&& child)
    {
        openvdb::util::NodeMask<L> childMask, valueMask;
        childMask.load(mIs);
        valueMask.load(mIs);
        check(what);
        const bool decoded = readTiles(valueMask, tiles);
        check(what, "'s tiles");
        forEntriesInBrick<L, C>(origin, [&](Index n, const openvdb::Coord& o) {
            if (!childMask.isOn(n)) addFill(o, 1 << C, decoded ? tiles[n] : mBackground);
        });
        for (auto it = childMask.beginOn(); it; ++it) child(childOrigin(origin, it.pos(), L, C));
    }

    void readInternal5(const openvdb::Coord& origin)
    {
        readInternal<5, 7>(origin, mS.tiles5, "top internal node",
                           [&](const openvdb::Coord& o) { readInternal4(o); });
    }

    void readInternal4(const openvdb::Coord& origin)
    {
        readInternal<4, 3>(origin, mS.tiles4, "internal node", [&](const openvdb::Coord& o) {
            mS.leaves.push_back(o);
            std::array<int, 3> lo{}, hi{};
            if (clip(o, 8, lo, hi)) mS.cellLeaf[cellIndex(lo[0] >> 3, lo[1] >> 3, lo[2] >> 3)] = 1;
            // The leaf's mask; it comes again with the leaf's buffer.
            mIs.seekg(openvdb::util::NodeMask<3>::memUsage(), std::ios_base::cur);
        });
        check("leaf masks");
    }

    /// A node's values (a leaf's 512, an internal node's tiles). What a brick's nodes hold (mask
    /// compression with every inactive value the background, or all values stored) is read here:
    /// the stored values through OpenVDB's readData, then spread over the mask's set bits by
    /// spreadOverMask; readCompressedValues tests the mask bit by bit, which was the largest part
    /// of decoding a CT brick under perf. Nodes with other inactive values or a selection mask go
    /// to readCompressedValues. With @p log, records where the stored values start (the leaves'
    /// buffers, for benchmarks).
    template <typename MaskT>
    void readValues(const MaskT& mask, T* values, bool log)
    {
        namespace io = openvdb::io;
        constexpr Index kSize = MaskT::SIZE;
        const int metadata = mS.buf.left() ? int(*mS.buf.here()) : -1;
        const Index count =
            maskCompressed() && metadata != io::NO_MASK_AND_ALL_VALS ? mask.countOn() : kSize;
        if (metadata < 0) fail("truncated or malformed grid (in a value buffer)");
        if (metadata > io::NO_MASK_AND_ALL_VALS) fail("a value buffer with unknown metadata");
        if (metadata != io::NO_MASK_OR_INACTIVE_VALS && metadata != io::NO_MASK_AND_ALL_VALS) {
            // Before the values: the metadata byte, the inactive values (none, one or two) and
            // the selection mask, as the metadata says.
            const int inactive = metadata == io::MASK_AND_TWO_INACTIVE_VALS ? 2
                                 : metadata == io::NO_MASK_AND_ONE_INACTIVE_VAL ||
                                         metadata == io::MASK_AND_ONE_INACTIVE_VAL
                                     ? 1
                                     : 0;
            const bool selection = metadata >= io::MASK_AND_NO_INACTIVE_VALS;
            const ValueBlock block = checkBuffer(
                1 + std::size_t(inactive) * sizeof(T) + (selection ? MaskT::memUsage() : 0), count);
            if (log && mValueBlocks && block.decoded) mValueBlocks->push_back(block);
            io::readCompressedValues(mIs, values, kSize, mask, mHalf);
            return;
        }
        mS.buf.skip(1);
        const ValueBlock block = checkBuffer(0, count);
        if (log && mValueBlocks && block.decoded) mValueBlocks->push_back(block);
        if (count < kSize) mS.active.resize(count);
        T* dst = count == kSize ? values : mS.active.data();
        if (mHalf)
            openvdb::io::HalfReader<openvdb::io::RealToHalf<T>::isReal, T>::read(mIs, dst, count,
                                                                                 mCompression);
        else if (mCompression & openvdb::io::COMPRESS_BLOSC)
            bloscInPlace(dst, block);
        else
            openvdb::io::readData<T>(mIs, dst, count, mCompression);
        if (count == kSize) return;
        std::uint64_t words[kSize / 64];
        for (Index w = 0; w < kSize / 64; ++w) words[w] = mask.template getWord<std::uint64_t>(w);
        spreadOverMask(words, kSize / 64, dst, mBackground, values);
    }

    bool maskCompressed() const { return mCompression & openvdb::io::COMPRESS_ACTIVE_MASK; }

    /// Checks the stored form of a buffer of @p count values that starts @p skip bytes ahead,
    /// and returns where its bytes lie. OpenVDB's decoders and libblosc trust what they read: a
    /// raw buffer longer than its destination would overrun it, a compressed one is copied into
    /// an allocation of the size it claims, and Blosc reads as far as its own header says.
    ValueBlock checkBuffer(std::size_t skip, Index count)
    {
        ValueBlock b;
        if (mHalf && count == 0) return b;  // HalfReader reads nothing at all for no values
        const std::size_t at = mS.buf.position() + skip, size = mS.buf.size();
        b.decoded = std::size_t(count) * (mHalf ? 2 : sizeof(T));
        if (!(mCompression & (openvdb::io::COMPRESS_BLOSC | openvdb::io::COMPRESS_ZIP))) {
            if (at > size || b.decoded > size - at)
                fail("truncated or malformed grid (in a value buffer)");
            b.offset = mBase + at;
            b.stored = b.decoded;
            return b;
        }
        if (at + 8 > size) fail("truncated or malformed grid (in a value buffer's size)");
        std::int64_t n;
        std::memcpy(&n, mS.buf.data() + at, 8);
        const std::uint64_t magnitude = n < 0 ? 0 - std::uint64_t(n) : std::uint64_t(n);
        if (magnitude > size - at - 8 || (n <= 0 && magnitude != b.decoded))
            fail("a value buffer's stored size (" + std::to_string(n) + ") does not fit the grid");
        b.offset = mBase + at + 8;
        b.stored = std::size_t(magnitude);
        if (n <= 0) return b;
        if (mCompression & openvdb::io::COMPRESS_BLOSC) {
            std::size_t nbytes = 0;
            if (magnitude < BLOSC_MIN_HEADER_LENGTH ||
                blosc_cbuffer_validate(mS.buf.data() + at + 8, b.stored, &nbytes) != 0 ||
                nbytes != b.decoded)
                fail("a value buffer's Blosc header does not match its size");
            b.kind = ValueBlock::Kind::Blosc;
        } else {
            b.kind = ValueBlock::Kind::Zip;
        }
        return b;
    }

    /// What io::bloscFromStream does, for a buffer checkBuffer validated, but decompressing from
    /// the grid's bytes in memory where they lie: OpenVDB's copies each buffer into a new
    /// allocation first.
    void bloscInPlace(T* dst, const ValueBlock& block)
    {
        const std::size_t at = block.offset - mBase;  // in the stream, after the size field
        const std::uint8_t* src = mS.buf.data() + at;
        if (block.kind == ValueBlock::Kind::Raw)
            std::memcpy(dst, src, block.decoded);
        else if (blosc_decompress_ctx(src, dst, block.decoded, 1) != int(block.decoded))
            fail("a value buffer does not decompress (Blosc)");
        mS.buf.skip(at + block.stored - mS.buf.position());
    }

    void readLeafBuffers()
    {
        T values[512];
        const std::size_t e = std::size_t(mEdge);
        for (const openvdb::Coord& o : mS.leaves) {
            openvdb::util::NodeMask<3> mask;
            constexpr std::size_t kMaskBytes = openvdb::util::NodeMask<3>::WORD_COUNT * 8;
            if (mS.buf.left() < kMaskBytes)
                fail("truncated or malformed grid (in its leaf buffers)");
            for (Index w = 0; w < kMaskBytes / 8; ++w)
                std::memcpy(&mask.template getWord<std::uint64_t>(w), mS.buf.here() + 8 * w, 8);
            mS.buf.skip(kMaskBytes);
            readValues(mask, values, true);
            check("leaf buffers");
            std::array<int, 3> lo{}, hi{};
            if (!clip(o, 8, lo, hi)) continue;
            if (lo[0] == o[0] && lo[1] == o[1] && lo[2] == o[2] && hi[0] == o[0] + 8 &&
                hi[1] == o[1] + 8 && hi[2] == o[2] + 8) {
                storeLeaf(values, mOut, e, o);
                continue;
            }
            // A leaf the brick's edge cuts: transposed whole (z fastest to x fastest) into a leaf
            // of its own, then the part of each row inside the brick copied.
            Out rows[512];
            storeLeaf(values, rows, 8, openvdb::Coord(0));
            const int nx = hi[0] - lo[0];
            for (int z = lo[2]; z < hi[2]; ++z)
                for (int y = lo[1]; y < hi[1]; ++y)
                    std::memcpy(mOut + (std::size_t(z) * e + std::size_t(y)) * e + lo[0],
                                rows + (((z - o[2]) << 6) + ((y - o[1]) << 3) + (lo[0] - o[0])),
                                std::size_t(nx) * sizeof(Out));
        }
    }

    Scratch<T>& mS;
    std::istream& mIs;
    const std::uint32_t mCompression;
    const int mEdge;
    const bool mHalf;
    Out* mOut;
    const std::size_t mBase;  ///< where the stream starts in the grid's bytes
    std::vector<ValueBlock>* mValueBlocks;
    T mBackground{};
    int mCells = 0;  ///< cells of 8^3 voxels per axis of the brick
};

const std::string kFloatType = "Tree_float_5_4_3", kIntType = "Tree_int32_5_4_3",
                  kHalfSuffix = "_HalfFloat";

template <typename T, typename Out = T>
Decoded decodeAs(Scratch<T>& s, std::size_t base, std::size_t n, bool fromHalf, int edge, Out* out,
                 std::vector<ValueBlock>* valueBlocks)
{
    std::istream& is = s.is;
    // The grid's compression flags, metadata and transform come before its tree.
    const auto compression = take<std::uint32_t>(is);
    openvdb::io::setDataCompression(is, compression);
    Decoded d;
    const auto count = take<std::uint32_t>(is);
    if (!is || count > n) throw FormatError("malformed grid metadata");
    for (std::uint32_t i = 0; i < count && is; ++i) {
        std::string key = takeString(is), type = takeString(is);
        const auto size = take<std::uint32_t>(is);
        if (!is) break;
        if (type == "double" && size == sizeof(double) &&
            (key == "bc:quant_offset" || key == "bc:quant_step"))
            (key == "bc:quant_offset" ? d.quantOffset : d.quantStep) = take<double>(is);
        else
            is.seekg(std::streamoff(size), std::ios_base::cur);
    }
    if (!is) throw FormatError("truncated grid metadata");
    // The transform: its map's type name (checked: OpenVDB allocates the length it reads), then the
    // map.
    std::uint32_t nameLength = 0;
    if (s.buf.position() + 4 > s.buf.size()) throw FormatError("truncated grid transform");
    std::memcpy(&nameLength, s.buf.data() + s.buf.position(), 4);
    if (nameLength > 256) throw FormatError("malformed grid transform");
    openvdb::math::Transform transform;
    transform.read(is);
    if (!is) throw FormatError("truncated grid transform");
    TreeDecoder<T, Out>(s, compression, edge, fromHalf, out, base, valueBlocks).decode();
    if (s.buf.position() != n)
        throw FormatError("the grid's tree ends " + std::to_string(s.buf.position()) +
                          " bytes into its " + std::to_string(n) +
                          " (not a brick grid this reader understands)");
    return d;
}

}  // namespace

Header parseHeader(const std::uint8_t* b, std::size_t n, const std::string& file)
{
    if (n < kHeaderBytes) throw FormatError(file + ": shorter than an OpenVDB file header");
    std::int64_t magic;
    std::memcpy(&magic, b, 8);
    if (magic != std::int64_t(openvdb::OPENVDB_MAGIC))
        throw FormatError(file + ": not an OpenVDB file (bad magic)");
    Header h;
    std::memcpy(&h.fileVersion, b + 8, 4);
    std::memcpy(&h.libraryMajor, b + 12, 4);
    std::memcpy(&h.libraryMinor, b + 16, 4);
    if (h.fileVersion < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
        throw FormatError(file + ": OpenVDB file version " + std::to_string(h.fileVersion) +
                          ", expected at least " +
                          std::to_string(openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION));
    if (b[20] == 0) throw FormatError(file + ": written without grid offsets");
    return h;
}

std::vector<GridSpan> gridSpans(const std::string& path, Header* headerOut)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open");
    in.seekg(0, std::ios::end);
    const auto fileSize = std::int64_t(in.tellg());
    in.seekg(0);
    std::uint8_t head[kHeaderBytes];
    in.read(reinterpret_cast<char*>(head), sizeof head);
    const Header header = parseHeader(head, in ? sizeof head : 0, path);
    if (headerOut) *headerOut = header;
    auto bad = [&](const std::string& what) { return FormatError(path + ": " + what); };
    // File metadata: a count, then name, type name, size and value for each entry.
    const auto metaCount = take<std::uint32_t>(in);
    for (std::uint32_t i = 0; i < metaCount && in; ++i) {
        takeString(in);
        takeString(in);
        in.seekg(std::streamoff(take<std::uint32_t>(in)), std::ios::cur);
    }
    const auto gridCount = take<std::int32_t>(in);
    if (!in || gridCount < 0) throw bad("truncated file metadata");
    std::vector<GridSpan> spans;
    for (std::int32_t i = 0; i < gridCount; ++i) {
        GridSpan s;
        s.offset = std::uint64_t(in.tellg());
        s.name = takeString(in);
        takeString(in);          // grid type
        takeString(in);          // instance parent
        take<std::int64_t>(in);  // grid position
        take<std::int64_t>(in);  // block position
        const auto end = take<std::int64_t>(in);
        if (!in || end <= std::int64_t(s.offset) || end > fileSize)
            throw bad("grid descriptor " + std::to_string(i) +
                      " is truncated or points outside the file");
        s.length = std::uint64_t(end) - s.offset;
        spans.push_back(std::move(s));
        in.seekg(end);
    }
    return spans;
}

Decoded decodeGrid(const std::uint8_t* bytes, std::size_t n, std::uint64_t fileOffset,
                   const Header& header, const std::string& name, int edge, float* floats,
                   std::int32_t* ints, std::vector<ValueBlock>* valueBlocks, bool intsAsFloats)
{
    // The descriptor: name, type, instance parent, then where the grid's data start and end.
    MemoryBuf descriptorBuf;
    descriptorBuf.reset(bytes, n);
    std::istream d(&descriptorBuf);
    const std::string unique = takeString(d), type = takeString(d), parent = takeString(d);
    const auto gridPos = take<std::int64_t>(d);
    take<std::int64_t>(d);
    const auto endPos = take<std::int64_t>(d);
    if (!d) throw FormatError("truncated grid descriptor");
    if (unique != name)
        throw FormatError("holds grid \"" + unique + "\" where the index expects \"" + name + "\"");
    if (!parent.empty()) throw FormatError("is an instance of another grid");
    if (gridPos != std::int64_t(fileOffset + descriptorBuf.position()) ||
        endPos != std::int64_t(fileOffset + n))
        throw FormatError("the grid's descriptor and the index disagree on where it lies");
    const bool fromHalf =
        type.size() > kHalfSuffix.size() &&
        type.compare(type.size() - kHalfSuffix.size(), kHalfSuffix.size(), kHalfSuffix) == 0;
    const std::string base = fromHalf ? type.substr(0, type.size() - kHalfSuffix.size()) : type;
    if (base != kFloatType && base != kIntType) throw FormatError("unexpected grid type " + type);
    if ((base == kFloatType && !floats) || (base == kIntType && !ints && !(intsAsFloats && floats)))
        throw FormatError("holds a grid of type " + type + " where the store keeps " +
                          (floats ? "FloatGrids" : "Int32Grids"));

    auto setUp = [&](auto& s) {
        s.buf.reset(bytes + descriptorBuf.position(), n - descriptorBuf.position());
        s.is.clear();
        s.meta->setFileVersion(header.fileVersion);
        s.meta->setLibraryVersion(openvdb::VersionId(header.libraryMajor, header.libraryMinor));
        s.meta->setHalfFloat(fromHalf);
        s.meta->setSeekable(true);
        s.meta->setGridClass(openvdb::GRID_UNKNOWN);
        s.meta->setBackgroundPtr(nullptr);
        openvdb::io::setStreamMetadataPtr(s.is, s.meta, /*transfer=*/true);
    };
    try {
        if (base == kFloatType) {
            auto& s = scratch<float>();
            setUp(s);
            return decodeAs<float>(s, descriptorBuf.position(), n - descriptorBuf.position(),
                                   fromHalf, edge, floats, valueBlocks);
        }
        auto& s = scratch<std::int32_t>();
        setUp(s);
        Decoded out =
            ints ? decodeAs<std::int32_t>(s, descriptorBuf.position(), n - descriptorBuf.position(),
                                          false, edge, ints, valueBlocks)
                 : decodeAs<std::int32_t, float>(s, descriptorBuf.position(),
                                                 n - descriptorBuf.position(), false, edge, floats,
                                                 valueBlocks);
        out.integer = true;
        return out;
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw FormatError(std::string("does not decode (") + e.what() + ")");
    }
}

}  // namespace brickcast::vdbfile
