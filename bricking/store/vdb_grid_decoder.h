// SPDX-License-Identifier: MIT
// Reading one brick grid from its bytes without building an OpenVDB tree.
//
// Every brick is a standard OpenVDB grid in a standard .vdb file, and OpenVDB's own readGrid
// rebuilds the grid's whole tree to read it: a FloatGrid's top internal node alone has 32,768
// entries, and allocating, filling and freeing that tree costs several times the decompression
// of the brick's values. The decoder here walks the serialised tree of one grid in the order
// OpenVDB writes it (root, internal nodes, leaf masks, then the leaf buffers in the same order)
// and decodes every value buffer with OpenVDB's own decoder (io::readCompressedValues: Blosc,
// zip, uncompressed, half floats and mask compression), writing each leaf straight into the
// dense brick. BrickStore reads through it; OpenVDB's reader stays the reference (info --verify
// compares the two on every brick). docs/brick-store.md describes the layout it relies on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace brickcast::vdbfile {

/// What a .vdb file's header says that decoding needs.
struct Header {
    std::uint32_t fileVersion = 0, libraryMajor = 0, libraryMinor = 0;
};

/// The bytes of a .vdb file header the decoder reads: magic, versions, offsets flag, UUID.
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 4 + 1 + 36;

/// Parses the first kHeaderBytes of a .vdb file.
/// @throw FormatError naming @p file for a bad magic, a file version older than 222 (per-grid
/// compression) or a file written without grid offsets.
Header parseHeader(const std::uint8_t* bytes, std::size_t n, const std::string& file);

/// Where one grid lies in its file: from the start of its descriptor to the end of its data.
struct GridSpan {
    std::string name;
    std::uint64_t offset = 0, length = 0;
};

/// Walks the grid descriptors of the .vdb file at @p path (a seek per grid, no grid data read).
/// @throw IoError when the file cannot be read, FormatError when its structure is not a .vdb
/// file's.
std::vector<GridSpan> gridSpans(const std::string& path, Header* header = nullptr);

/// The stored bytes of one value buffer in a grid's bytes.
struct ValueBlock {
    enum class Kind { Raw, Blosc, Zip } kind = Kind::Raw;
    std::size_t offset = 0;   ///< where they start (after the codec's size field, if any)
    std::size_t stored = 0;   ///< how many there are
    std::size_t decoded = 0;  ///< the bytes of values they hold
};

struct Decoded {
    bool integer = false;  ///< an Int32Grid (its values went to the int buffer, or as floats)
    std::optional<double> quantOffset, quantStep;  ///< the grid's bc:quant_offset / bc:quant_step
};

/// How spreadOverMask may run: Best picks the widest instructions the CPU has (AVX-512's expanding
/// loads where present), Portable is the word-at-a-time loop every machine runs (tests compare
/// the two).
enum class SpreadPath { Best, Portable };

/// Mask compression undone: @p out[i] (i < 64 × @p wordCount) is the next of the @p active values
/// where bit i of @p words is set, @p background elsewhere. @p active holds one value per set bit.
template <typename T>
void spreadOverMask(const std::uint64_t* words, std::size_t wordCount, const T* active,
                    T background, T* out, SpreadPath path = SpreadPath::Best);

/// Decodes the grid whose span (descriptor first) is @p bytes, found at @p fileOffset of its file,
/// into a dense brick of edge^3 values, x fastest, covering index space [0, edge)^3: a FloatGrid
/// into @p floats, an Int32Grid into @p ints (each of edge^3 values; pass null for the type the
/// caller does not expect, and a grid of that type is an error). Voxels outside every node
/// get the grid's background, as OpenVDB's copyToDense gives them.
/// With @p valueBlocks, appends where the stored bytes of every leaf value buffer it decoded lie
/// in @p bytes, so that a benchmark can time raw decompression of exactly those bytes.
/// With @p intsAsFloats and no @p ints, an Int32Grid goes to @p floats, each value v as float(v),
/// converted as the leaves are placed (exact for the u8 and u16 values of integer stores).
/// @throw FormatError (what is wrong, without the file: the caller names it) when the bytes are
/// not one grid named @p name of those types, are truncated, or do not decompress.
Decoded decodeGrid(const std::uint8_t* bytes, std::size_t n, std::uint64_t fileOffset,
                   const Header& header, const std::string& name, int edge, float* floats,
                   std::int32_t* ints, std::vector<ValueBlock>* valueBlocks = nullptr,
                   bool intsAsFloats = false);

}  // namespace brickcast::vdbfile
