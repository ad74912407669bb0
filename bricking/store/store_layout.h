// SPDX-License-Identifier: MIT
// What the store writer and reader agree on: file names, grid names, metadata keys, the binary
// index and the manifest. docs/brick-store.md documents the same tables.
#pragma once

#include "store/brick_store.h"

#include <nlohmann/json.hpp>

#include <cstring>

#include <string>
#include <vector>

namespace brickcast::store {

inline const char* kManifest = "manifest.json";
inline const char* kIndex = "bricks.index";
inline const char* kLodErrors = "lod-error.f32";  ///< LodErrorInfo: one little-endian float a record
inline const char kIndexMagic[8] = {'B', 'C', 'B', 'R', 'I', 'D', 'X', '1'};
constexpr std::size_t kRecordBytes = 72;
constexpr std::size_t kIndexHeaderBytes = 24;

std::string fileName(std::size_t index);
std::string gridName(const BrickRecord& r);

/// The index: header (magic, version, record count), records, CRC-32 of everything before it.
std::vector<std::uint8_t> encodeIndex(const std::vector<BrickRecord>& records);
/// @throw FormatError naming @p file for a bad magic, version, size or checksum.
std::vector<BrickRecord> decodeIndex(const std::vector<std::uint8_t>& bytes, const std::string& file);

nlohmann::json manifestJson(const StoreInfo& info);
/// @throw FormatError naming @p file and the field.
StoreInfo parseManifest(const nlohmann::json& doc, const std::string& file);

/// Little-endian fields of the binary indexes (x86-64 and arm64 hosts only).
template <typename T>
void put(std::vector<std::uint8_t>& out, T v)
{
    std::uint8_t b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.insert(out.end(), b, b + sizeof(T));
}
template <typename T>
T get(const std::uint8_t* p)
{
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}

/// CRC-32 (zlib) of bytes (an index's trailing checksum).
std::uint32_t crcOfBytes(const std::uint8_t* bytes, std::size_t n);

/// The record count of a binary index (a header of @p headerBytes holding the u64 count at
/// @p countOffset, records of @p recordBytes, a trailing CRC-32 of all before it), once its size
/// fits the count and its checksum matches. @p what names the index in errors ("index").
/// @throw FormatError naming @p file.
std::uint64_t checkedRecordCount(const std::vector<std::uint8_t>& b, std::size_t headerBytes,
                                 std::size_t countOffset, std::size_t recordBytes,
                                 const std::string& file, const std::string& what);
/// CRC-32 (zlib) of float values.
std::uint32_t crcOf(const float* values, std::size_t n);
/// XXH3-64 of stored bytes.
std::uint64_t hashOf(const void* bytes, std::size_t n);

/// What a brick record says of its values: the range of the finite ones ([0, 0] when there are
/// none) and whether any is NaN or infinite.
struct ValueRange {
    double min = 0, max = 0;
    bool nonFinite = false;
};
ValueRange rangeOf(const float* values, std::size_t n);

}  // namespace brickcast::store
