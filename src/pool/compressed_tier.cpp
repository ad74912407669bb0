// SPDX-License-Identifier: MIT
#include "pool/compressed_tier.h"

#include "core/error.h"

#include <algorithm>

namespace brickcast {

CompressedTier::CompressedTier(std::size_t payloadBytes, std::size_t budgetBytes, std::size_t minSlots)
    : mPayloadBytes(payloadBytes)
{
    BC_CHECK(payloadBytes > 0 && payloadBytes % 4 == 0);
    // Word offsets are 32-bit: at most 16 GiB of payloads.
    const std::size_t most = (std::size_t(1) << 34) / payloadBytes;
    const std::size_t n = std::min(most, std::max(minSlots, budgetBytes / payloadBytes));
    mBuffer = gl::Buffer::create(n * payloadBytes);
    mSlotRecord.assign(n, -1);
    mSlotUsed.assign(n, 0);
}

int CompressedTier::find(std::size_t record, std::uint64_t pass)
{
    auto it = mSlotOf.find(record);
    if (it == mSlotOf.end()) return -1;
    mSlotUsed[std::size_t(it->second)] = pass;
    return it->second;
}

int CompressedTier::store(std::size_t record, const std::vector<std::uint8_t>& bytes, std::uint64_t pass)
{
    BC_CHECK_EQ(bytes.size(), mPayloadBytes);
    int best = -1;
    for (std::size_t s = 0; s < mSlotRecord.size(); ++s) {
        if (mSlotRecord[s] < 0) {
            best = int(s);
            break;
        }
        if (mSlotUsed[s] == pass) continue;
        if (best < 0 || mSlotUsed[s] < mSlotUsed[std::size_t(best)]) best = int(s);
    }
    if (best < 0) throw InvariantError("compressed tier: every slot holds a brick of the batch being decoded");
    const std::size_t b = std::size_t(best);
    if (mSlotRecord[b] >= 0) mSlotOf.erase(std::size_t(mSlotRecord[b]));
    mSlotRecord[b] = std::int64_t(record);
    mSlotUsed[b] = pass;
    mSlotOf[record] = best;
    mBuffer.upload(b * mPayloadBytes, mPayloadBytes, bytes.data());
    return best;
}

}  // namespace brickcast
