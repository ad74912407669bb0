// SPDX-License-Identifier: MIT
// The brick grid decoder against OpenVDB's own reader: every brick of stores in every codec and
// value type, with inactive voxels, tiles, non-finite values and bricks larger than one internal
// node; the descriptor walk; and truncated or misplaced bytes.
#include "store/vdb_grid_decoder.h"

#include "store/brick_store.h"
#include "store/store_layout.h"
#include "core/error.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"

#include <openvdb/openvdb.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

/// Random values with what sparse grids treat specially: a zero slab (inactive voxels), a large
/// constant block (whole 8^3 leaves become tiles), NaN and infinities.
Volume awkwardVolume(Dims dims, ValueType type)
{
    Volume v(dims, type);
    std::mt19937 rng(7);
    const double top = type == ValueType::U8 ? 255 : type == ValueType::U16 ? 65535 : 1000;
    std::uniform_real_distribution<double> value(-top, top);
    for (std::size_t k = 0; k < dims.z; ++k)
        for (std::size_t j = 0; j < dims.y; ++j)
            for (std::size_t i = 0; i < dims.x; ++i) {
                double x = value(rng);
                if (type != ValueType::F32) x = std::round(std::abs(x));
                if (k < 3)
                    x = 0;  // inactive voxels
                else if (i >= 8 && i < 40 && j >= 4 && j < 36 && k >= 6)
                    x = type == ValueType::F32 ? 3.25 : 17;  // tiles
                v.set(i, j, k, x);
            }
    if (type == ValueType::F32) {
        v.set(1, 2, 5, std::numeric_limits<double>::quiet_NaN());
        v.set(2, 2, 5, std::numeric_limits<double>::infinity());
        v.set(3, 2, 5, -std::numeric_limits<double>::infinity());
    }
    return v;
}

/// The message of the FormatError @p f throws; a test failure (and "") when it throws none.
template <typename F>
std::string formatErrorOf(F&& f)
{
    try {
        f();
    } catch (const FormatError& ex) {
        return ex.what();
    }
    ADD_FAILURE() << "no FormatError";
    return "";
}

class DecoderTest : public testing::ScratchDirTest {
protected:
    std::unique_ptr<BrickStore> convert(const Volume& v, const std::string& name,
                                        ConvertOptions opt)
    {
        opt.progress = false;
        auto src = volumeSource(v);
        convertToStore(*src, path(name), opt);
        return BrickStore::open(path(name));
    }

    /// Every brick decodes to exactly what OpenVDB's reader gives, and its values match the CRC
    /// written at conversion. Returns how many bricks held tiles (whole constant nodes).
    int expectSameAsOpenVdb(const BrickStore& s, const std::string& label)
    {
        int withTiles = 0;
        for (const BrickRecord& r : s.records()) {
            if (r.constant()) continue;
            BrickData fast = s.read(r), reference = s.readWithOpenVdb(r);
            EXPECT_EQ(fast.values.size(), reference.values.size());
            EXPECT_EQ(std::memcmp(fast.values.data(), reference.values.data(),
                                  fast.values.size() * sizeof(float)),
                      0)
                << label << ": brick " << brickName(r);
            EXPECT_EQ(store::crcOf(fast.values.data(), fast.values.size()), r.crc)
                << label << ": brick " << brickName(r);
            EXPECT_NO_THROW(s.readVerified(r)) << label;
            openvdb::io::File f((fs::path(s.path()) / s.info().files[r.file]).string());
            f.open(false);
            if (f.readGrid(store::gridName(r))->baseTree().activeTileCount() > 0) ++withTiles;
        }
        return withTiles;
    }
};

TEST_F(DecoderTest, EveryBrickEqualsOpenVdbsReaderForEveryCodecAndType)
{
    openvdb::initialize();
    struct Case {
        const char* label;
        ValueType type;
        Codec codec;
        bool half;
        double quantize;
        int brick, apron;
    };
    const Case cases[] = {
        {"f32 blosc", ValueType::F32, Codec::Blosc, false, 0, 16, 1},
        {"f32 zip apron 2", ValueType::F32, Codec::Zip, false, 0, 16, 2},
        {"f32 none", ValueType::F32, Codec::None, false, 0, 8, 1},
        {"f32 half", ValueType::F32, Codec::Blosc, true, 0, 16, 1},
        {"f32 quantised", ValueType::F32, Codec::Blosc, false, 0.5, 16, 1},
        {"u8 blosc", ValueType::U8, Codec::Blosc, false, 0, 32, 1},
        {"u16 zip", ValueType::U16, Codec::Zip, false, 0, 16, 1},
    };
    for (const Case& c : cases) {
        ConvertOptions opt;
        opt.codec = c.codec;
        opt.half = c.half;
        opt.quantize = c.quantize;
        opt.brickSize = c.brick;
        opt.apron = c.apron;
        auto s = convert(awkwardVolume({45, 38, 29}, c.type), c.label, opt);
        // The constant block is wide enough that some bricks keep whole leaves as tiles, so the
        // tile path is exercised (quantised bricks are offset per brick, which keeps the block).
        EXPECT_GT(expectSameAsOpenVdb(*s, c.label), 0) << c.label;
    }
}

/// Every value at its bit: the reference the two spreads are held to, bit by bit.
template <typename T>
void expectSpreadsMatchReference(const std::vector<std::uint64_t>& words, T background)
{
    const std::size_t n = 64 * words.size();
    std::vector<T> active, expected(n, background);
    for (std::size_t i = 0; i < n; ++i)
        if (words[i / 64] >> (i % 64) & 1) {
            active.push_back(T(i % 3 == 0 ? -T(i) : T(i) + T(1)));
            expected[i] = active.back();
        }
    for (vdbfile::SpreadPath path : {vdbfile::SpreadPath::Best, vdbfile::SpreadPath::Portable}) {
        // On a CPU without AVX-512 both paths are the word loop.
        std::vector<T> out(n, T(99));
        vdbfile::spreadOverMask(words.data(), words.size(), active.data(), background, out.data(),
                                path);
        EXPECT_EQ(std::memcmp(out.data(), expected.data(), n * sizeof(T)), 0)
            << "path " << int(path) << ", " << words.size() << " words";
    }
}

TEST(SpreadOverMask, PutsEachStoredValueAtItsBitAndTheBackgroundElsewhere)
{
    std::mt19937_64 rng(3);
    // The masks of a leaf, of a 16^3 and of a 32^3 internal node.
    for (std::size_t count : {std::size_t(8), std::size_t(64), std::size_t(512)}) {
        std::vector<std::vector<std::uint64_t>> masks = {
            std::vector<std::uint64_t>(count, 0), std::vector<std::uint64_t>(count, ~0ull),
            std::vector<std::uint64_t>(count, 0xAAAAAAAAAAAAAAAAull)};
        std::vector<std::uint64_t> edges(count, 0), random(count), runs(count);
        for (std::size_t w = 0; w < count; ++w) {
            // The first and last bit of each 16-bit part (where wide instructions split a word).
            edges[w] = 0x8001800180018001ull;
            random[w] = rng() & rng();
            runs[w] = w % 3 ? 0xFF00FF0000FFFF00ull : 0;  // whole rows on and off, as in a surface
        }
        masks.push_back(edges);
        masks.push_back(random);
        masks.push_back(runs);
        for (const auto& m : masks) {
            expectSpreadsMatchReference<float>(m, 0.5f);
            expectSpreadsMatchReference<float>(m, std::numeric_limits<float>::quiet_NaN());
            expectSpreadsMatchReference<std::int32_t>(m, -7);
        }
    }
}

TEST_F(DecoderTest, RowsOfTilesOfEqualAndDifferentValues)
{
    // Blocks of 8^3 equal values on the bricks' own 8^3 cells (brick voxel 0 is volume voxel
    // b B - A), so that they are stored as tiles: along x, rows of one value (written as one run),
    // rows where each tile differs, NaN tiles next to each other, and random leaves between.
    // Each brick decodes to what OpenVDB's reader gives, bit for bit.
    for (int apron : {1, 2}) {
        const Dims d{61, 45, 27};
        Volume v(d, ValueType::F32);
        std::mt19937 rng(3);
        std::uniform_real_distribution<float> noise(-1, 1);
        for (std::size_t k = 0; k < d.z; ++k)
            for (std::size_t j = 0; j < d.y; ++j)
                for (std::size_t i = 0; i < d.x; ++i) {
                    const std::size_t bx = (i + std::size_t(apron)) / 8,
                                      by = (j + std::size_t(apron)) / 8,
                                      bz = (k + std::size_t(apron)) / 8;
                    double x = by % 3 == 0   ? 5.0                  // one value along the row
                               : by % 3 == 1 ? double(bx) - 2.5     // a new value each tile
                                             : double(noise(rng));  // leaves
                    if (by == 4 && bx >= 2 && bx <= 4) x = std::numeric_limits<double>::quiet_NaN();
                    if (bz == 1 && bx == 3) x = double(noise(rng));
                    v.set(i, j, k, x);
                }
        ConvertOptions opt;
        opt.brickSize = 16;
        opt.apron = apron;
        auto s = convert(v, "rows" + std::to_string(apron), opt);
        EXPECT_GT(expectSameAsOpenVdb(*s, "apron " + std::to_string(apron)), 0);
    }
}

TEST_F(DecoderTest, BricksLargerThanOneInternalNode)
{
    // B = 128 with its apron spans 130 voxels: more than the 128^3 of an internal node, so the
    // brick's voxels come from several nodes, and some lie in none (the background).
    ConvertOptions opt;
    opt.brickSize = 128;
    Volume v = awkwardVolume({140, 12, 9}, ValueType::F32);
    auto s = convert(v, "big", opt);
    ASSERT_EQ(s->info().edge(), 130);
    expectSameAsOpenVdb(*s, "B = 128");
}

TEST_F(DecoderTest, GridSpansTileTheFileInDescriptorOrder)
{
    ConvertOptions opt;
    opt.brickSize = 8;
    auto s = convert(awkwardVolume({20, 20, 20}, ValueType::F32), "spans", opt);
    const std::string file = (fs::path(s->path()) / s->info().files[0]).string();
    vdbfile::Header h;
    std::vector<vdbfile::GridSpan> spans = vdbfile::gridSpans(file, &h);
    EXPECT_GE(h.fileVersion, std::uint32_t(openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION));
    openvdb::io::File f(file);
    f.open(false);
    std::set<std::string> names, spanNames;
    for (auto it = f.beginName(); it != f.endName(); ++it) names.insert(it.gridName());
    ASSERT_EQ(spans.size(), names.size());
    for (std::size_t i = 0; i < spans.size(); ++i) {
        spanNames.insert(spans[i].name);
        if (i + 1 < spans.size()) {
            EXPECT_EQ(spans[i].offset + spans[i].length, spans[i + 1].offset);
        }
    }
    EXPECT_EQ(spanNames, names);
    EXPECT_EQ(spans.back().offset + spans.back().length, fs::file_size(file));
    // The index records the same spans.
    for (const BrickRecord& r : s->records()) {
        if (r.file != 0) continue;
        auto it = std::find_if(spans.begin(), spans.end(),
                               [&](const auto& sp) { return sp.name == store::gridName(r); });
        ASSERT_NE(it, spans.end());
        EXPECT_EQ(it->offset, r.offset);
        EXPECT_EQ(it->length, r.length);
    }
}

TEST_F(DecoderTest, TruncatedMisnamedOrMisplacedBytesAreFormatErrors)
{
    ConvertOptions opt;
    opt.brickSize = 8;
    auto s = convert(awkwardVolume({20, 20, 20}, ValueType::F32), "bad", opt);
    const BrickRecord* rec = nullptr;
    for (const BrickRecord& r : s->records())
        if (!r.constant()) rec = &r;
    ASSERT_NE(rec, nullptr);
    const std::string file = (fs::path(s->path()) / s->info().files[rec->file]).string();
    std::vector<std::uint8_t> bytes(rec->length);
    std::ifstream in(file, std::ios::binary);
    in.seekg(std::streamoff(rec->offset));
    in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size()));
    vdbfile::Header h;
    vdbfile::gridSpans(file, &h);
    const int e = s->info().edge();
    std::vector<float> out(std::size_t(e) * e * e);
    const std::string name = store::gridName(*rec);
    vdbfile::decodeGrid(bytes.data(), bytes.size(), rec->offset, h, name, e, out.data(), nullptr);

    for (std::size_t cut : {std::size_t(0), std::size_t(3), std::size_t(40), bytes.size() / 4,
                            bytes.size() / 2, bytes.size() - 1})
        EXPECT_THROW(
            vdbfile::decodeGrid(bytes.data(), cut, rec->offset, h, name, e, out.data(), nullptr),
            FormatError)
            << cut;
    std::string m = formatErrorOf([&] {
        vdbfile::decodeGrid(bytes.data(), bytes.size(), rec->offset, h, "L9_9_9_9", e, out.data(),
                            nullptr);
    });
    EXPECT_NE(m.find("where the index expects \"L9_9_9_9\""), std::string::npos) << m;
    // A Blosc buffer whose stored size disagrees with its own header (libblosc would read as far
    // as the header says): rejected before decompression.
    std::vector<vdbfile::ValueBlock> blocks;
    vdbfile::decodeGrid(bytes.data(), bytes.size(), rec->offset, h, name, e, out.data(), nullptr,
                        &blocks);
    ASSERT_FALSE(blocks.empty());
    ASSERT_EQ(blocks.back().kind, vdbfile::ValueBlock::Kind::Blosc);
    {
        std::vector<std::uint8_t> shortened = bytes;
        const std::int64_t sixteen = 16;
        std::memcpy(shortened.data() + blocks.back().offset - 8, &sixteen, 8);
        m = formatErrorOf([&] {
            vdbfile::decodeGrid(shortened.data(), shortened.size(), rec->offset, h, name, e,
                                out.data(), nullptr);
        });
        EXPECT_NE(m.find("Blosc header"), std::string::npos) << m;
    }
    // The root's one child moved off OpenVDB's 4096-voxel grid (OpenVDB itself would round it
    // down): refused, since the decoder's 8^3 cells would no longer be whole. The child is
    // found by the tree's buffer count (1), then past the background the root's counts (no
    // tiles, one child) and its origin (0, 0, 0).
    {
        const std::uint32_t one = 1, root[5] = {0, 1, 0, 0, 0};
        std::vector<std::size_t> at;
        for (std::size_t i = 8; i + sizeof root <= bytes.size(); ++i)
            if (std::memcmp(bytes.data() + i, root, sizeof root) == 0 &&
                std::memcmp(bytes.data() + i - 8, &one, 4) == 0)
                at.push_back(i);
        ASSERT_EQ(at.size(), 1u) << "the root's counts and child origin, once";
        std::vector<std::uint8_t> moved = bytes;
        const std::int32_t x = 8;
        std::memcpy(moved.data() + at[0] + 8, &x, 4);
        m = formatErrorOf([&] {
            vdbfile::decodeGrid(moved.data(), moved.size(), rec->offset, h, name, e, out.data(),
                                nullptr);
        });
        EXPECT_NE(m.find("(8, 0, 0) is not on the tree's 4096-voxel grid"), std::string::npos) << m;
    }
    std::vector<std::int32_t> ints(out.size());
    EXPECT_THROW(vdbfile::decodeGrid(bytes.data(), bytes.size(), rec->offset, h, name, e, nullptr,
                                     ints.data()),
                 FormatError);
    m = formatErrorOf([&] {
        vdbfile::decodeGrid(bytes.data(), bytes.size(), rec->offset + 8, h, name, e, out.data(),
                            nullptr);
    });
    EXPECT_NE(m.find("disagree"), std::string::npos) << m;
}

TEST_F(DecoderTest, CorruptAndTruncatedBrickFilesNameTheBrick)
{
    ConvertOptions opt;
    opt.brickSize = 8;
    convert(awkwardVolume({20, 20, 20}, ValueType::F32), "c", opt).reset();
    auto s = BrickStore::open(path("c"));
    const BrickRecord* last = nullptr;
    for (const BrickRecord& r : s->records())
        if (!r.constant() && (!last || r.offset > last->offset)) last = &r;
    ASSERT_NE(last, nullptr);
    const BrickRecord rec = *last;
    const std::string file = (fs::path(path("c")) / s->info().files[rec.file]).string();
    s.reset();
    {  // one byte inside the brick's data
        std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
        f.seekg(std::streamoff(rec.offset + rec.length - 7));
        char c = 0;
        f.read(&c, 1);
        c = char(c ^ 0x10);
        f.seekp(std::streamoff(rec.offset + rec.length - 7));
        f.write(&c, 1);
    }
    s = BrickStore::open(path("c"));
    std::string m = formatErrorOf([&] { s->read(rec); });
    EXPECT_NE(m.find("brick " + brickName(rec) + " in " + file), std::string::npos) << m;
    EXPECT_NE(m.find("checksum mismatch"), std::string::npos) << m;
    s.reset();
    fs::resize_file(file, rec.offset + rec.length / 2);
    s = BrickStore::open(path("c"));
    // The store was opened after the cut, so the index's place for the brick lies beyond the
    // file it names.
    m = formatErrorOf([&] { s->read(rec); });
    EXPECT_NE(m.find("brick " + brickName(rec) + " in " + file), std::string::npos) << m;
    EXPECT_NE(m.find("beyond the file's"), std::string::npos) << m;
}

TEST_F(DecoderTest, AnIndexPlacingABrickBeyondItsFileIsAFormatError)
{
    ConvertOptions opt;
    opt.brickSize = 8;
    convert(awkwardVolume({20, 20, 20}, ValueType::F32), "i", opt).reset();
    // Rewrite the index (with a valid checksum) so one brick claims a terabyte.
    const std::string indexPath = path("i") + "/bricks.index";
    std::ifstream in(indexPath, std::ios::binary);
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                    std::istreambuf_iterator<char>());
    in.close();
    std::vector<BrickRecord> records = store::decodeIndex(bytes, indexPath);
    std::size_t victim = 0;
    while (records[victim].constant()) ++victim;
    records[victim].length = std::uint64_t(1) << 40;
    const std::vector<std::uint8_t> rewritten = store::encodeIndex(records);
    std::ofstream(indexPath, std::ios::binary)
        .write(reinterpret_cast<const char*>(rewritten.data()), std::streamsize(rewritten.size()));
    auto s = BrickStore::open(path("i"));
    const std::string m = formatErrorOf([&] { s->read(s->records()[victim]); });
    EXPECT_NE(m.find("brick " + brickName(records[victim])), std::string::npos) << m;
    EXPECT_NE(m.find("beyond the file's"), std::string::npos) << m;
}

}  // namespace
}  // namespace brickcast
