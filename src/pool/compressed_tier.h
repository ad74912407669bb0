// SPDX-License-Identifier: MIT
// The compressed tier of the GPU pool (docs/out-of-core.md, GPU codecs): brick payloads as they
// are stored (store/gpu_codec.h), in one shader storage buffer of fixed-size slots (every coded
// brick of a codec has the same size), kept by least recent use. The decoder reads a payload here
// and writes the brick's values into a slot of the decoded tier (BrickPool's atlas), so a brick
// evicted from the decoded tier comes back without reading the store or uploading floats.
#pragma once

#include "store/gpu_codec.h"
#include "gl/objects.h"

#include <cstdint>
#include <unordered_map>
#include <vector>

namespace brickcast {

class CompressedTier {
public:
    /// Slots of @p payloadBytes (a multiple of 4) in @p budgetBytes, at least @p minSlots.
    /// @throw GlError if the buffer cannot be allocated.
    CompressedTier(std::size_t payloadBytes, std::size_t budgetBytes, std::size_t minSlots);

    int slots() const { return int(mSlotRecord.size()); }
    std::size_t payloadBytes() const { return mPayloadBytes; }
    const gl::Buffer& buffer() const { return mBuffer; }

    /// The slot holding brick @p record, or -1; a hit marks it used in @p pass.
    int find(std::size_t record, std::uint64_t pass);
    /// A slot for @p record, evicting the least recently used one not used in @p pass (the
    /// bricks of the decode batch being gathered). @p bytes (payloadBytes) are uploaded into it.
    int store(std::size_t record, const std::vector<std::uint8_t>& bytes, std::uint64_t pass);
    /// The first 32-bit word of slot @p slot in the buffer (what the decoder's jobs name).
    std::uint32_t wordOffset(int slot) const { return std::uint32_t(std::size_t(slot) * mPayloadBytes / 4); }

private:
    std::size_t mPayloadBytes = 0;
    gl::Buffer mBuffer;
    std::vector<std::int64_t> mSlotRecord;  ///< -1: free
    std::vector<std::uint64_t> mSlotUsed;
    std::unordered_map<std::size_t, int> mSlotOf;
};

}  // namespace brickcast
