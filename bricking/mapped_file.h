// SPDX-License-Identifier: MIT
// A read-only mapping of a whole brick file, so that a brick's bytes are hashed and decoded where
// they lie in the page cache instead of being copied out by pread first (the copy was a fifth of
// a warm read of an f32 brick).
//
// A mapped file that is cut short under the reader, or whose pages cannot be read from disk,
// raises SIGBUS where a pread would have returned an error. A process-wide handler, installed
// with the first mapping, turns that into an error: when the faulting address lies in a live
// mapping, it counts a lost page for the mapping and maps a zero page over it, so the access
// completes with zeros. Readers compare lostPages() before and after using the bytes and, where
// it moved, read the brick again by pread, which reports what went wrong; a later read of a page
// already lost finds zeros, which fail the brick's hash. Pages still in the file read as before.
// Any other SIGBUS goes to the handler that was there before, or ends the process as it would
// have.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

namespace brickcast {

class MappedFile {
public:
    /// Maps the first @p size bytes of the open file @p fd (which may be closed afterwards).
    /// Returns nullptr where the mapping cannot be made (no address space, a file system that
    /// cannot map, too many mappings live at once); readers then use pread.
    static std::unique_ptr<MappedFile> map(int fd, std::uint64_t size);
    ~MappedFile();
    MappedFile(const MappedFile&) = delete;
    MappedFile& operator=(const MappedFile&) = delete;

    const std::uint8_t* data() const { return mData; }
    std::uint64_t size() const { return mSize; }
    /// Accesses so far that met a page the file no longer had (or could not read): each such
    /// page reads as zeros from then on.
    std::uint64_t lostPages() const { return mLostPages->load(std::memory_order_seq_cst); }

private:
    MappedFile() = default;
    const std::uint8_t* mData = nullptr;
    std::uint64_t mSize = 0;
    std::atomic<std::uint64_t>* mLostPages = nullptr;  ///< the registry slot's (the handler counts)
    std::size_t mSlot = 0;
};

}  // namespace brickcast
