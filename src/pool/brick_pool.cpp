// SPDX-License-Identifier: MIT
#include "pool/brick_pool.h"

#include "core/error.h"

#include "shaders/raycast_layout.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace brickcast {

static_assert(BrickPool::kEmpty == BC_PAGE_EMPTY && BrickPool::kFailed == BC_PAGE_FAILED &&
                  BrickPool::kSlotMask == BC_PAGE_SLOT_MASK && BrickPool::kConstant == BC_PAGE_CONSTANT,
              "page bits must match the kernel's");

BrickPool::BrickPool(const StoreInfo& info, std::size_t budgetBytes, Texels texels)
{
    mEdge = info.edge();
    GLenum internal = GL_R32F;
    std::size_t texel = 4;
    const bool floatAtlas = texels == Texels::Float;
    const bool plain = !floatAtlas && info.quantize <= 0 && !info.half;
    if (plain && info.type == ValueType::U8 && texels == Texels::Wide) internal = GL_R16, texel = 2, mValueScale = 255;
    else if (plain && info.type == ValueType::U8) internal = GL_R8, texel = 1, mValueScale = 255;
    else if (plain && info.type == ValueType::U16) internal = GL_R16, texel = 2, mValueScale = 65535;
    else if (!floatAtlas && info.half) internal = GL_R16F, texel = 2;
    const std::size_t e = std::size_t(mEdge);
    mSlotBytes = e * e * e * texel;
    layOut(budgetBytes, atlasSlotsPerAxis());
    mAtlas = gl::Texture3D::create(internal, mAxis[0] * mEdge, mAxis[1] * mEdge, mAxis[2] * mEdge, GL_RED, GL_FLOAT, nullptr);
    initPages(info);
}

BrickPool::BrickPool(const StoreInfo& info, std::size_t budgetBytes, std::size_t payloadBytes)
{
    BC_CHECK(payloadBytes > 0 && payloadBytes % 4 == 0);
    mEdge = info.edge();
    mSlotBytes = payloadBytes;
    // Word offsets are 32-bit: at most 16 GiB of payloads.
    layOut(std::min(budgetBytes, (std::size_t(1) << 34) - payloadBytes), 511);
    mAtlas = gl::Texture3D::create(GL_R32F, 1, 1, 1, GL_RED, GL_FLOAT, nullptr);  // bound, never read
    mPayloads = gl::Buffer::create(std::size_t(mSlots) * payloadBytes);
    initPages(info);
}

BrickPool::BrickPool(const StoreInfo& info, std::size_t budgetBytes, QuantisedSlots q)
{
    BC_CHECK(q.bits == 8 || q.bits == 16);
    mEdge = info.edge();
    mQuantBits = q.bits;
    const std::size_t e = std::size_t(mEdge);
    mSlotBytes = e * e * e * std::size_t(q.bits / 8);
    layOut(budgetBytes, atlasSlotsPerAxis());
    mAtlas = gl::Texture3D::create(q.bits == 8 ? GL_R8UI : GL_R16UI, mAxis[0] * mEdge, mAxis[1] * mEdge, mAxis[2] * mEdge,
                                   GL_RED_INTEGER, q.bits == 8 ? GL_UNSIGNED_BYTE : GL_UNSIGNED_SHORT, nullptr);
    // Integer textures are read with texelFetch only, and are complete only unfiltered.
    glTextureParameteri(mAtlas.name(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(mAtlas.name(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    mSlotScales = gl::Buffer::create(std::size_t(mSlots) * 8);
    initPages(info);
}

int BrickPool::atlasSlotsPerAxis() const
{
    GLint maxSize = 0;
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &maxSize);
    return std::max(1, int(maxSize) / mEdge);
}

void BrickPool::layOut(std::size_t budgetBytes, int perAxisLimit)
{
    // At most 511 slots per axis: page entries pack the slot's grid position into 10 + 10 + 9 bits.
    const int perAxisMax = std::max(1, std::min(511, perAxisLimit));
    std::size_t want = budgetBytes / mSlotBytes;
    want = std::min<std::size_t>(want, std::size_t(perAxisMax) * perAxisMax * perAxisMax);
    if (want < std::size_t(kMinSlots)) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.2f", double(kMinSlots * mSlotBytes) / (1 << 20));
        throw OptionError("gpu_budget", std::to_string(budgetBytes >> 20) + " MiB holds " + std::to_string(want) +
                         " brick slots; a render needs at least " + std::to_string(kMinSlots) + " slots of " +
                         std::to_string(mEdge) + "^3 (" + buf + " MiB)");
    }
    // A near-cubic grid of slots that fits the limit and holds at least the budget's count.
    int sx = std::min(perAxisMax, int(std::ceil(std::cbrt(double(want)))));
    int sy = std::min(perAxisMax, int(std::ceil(std::sqrt(double(want) / sx))));
    int sz = std::max(1, int(want / (std::size_t(sx) * sy)));
    while (std::size_t(sx) * sy * sz < std::size_t(kMinSlots)) ++sz;  // a budget just above the minimum
    mAxis = {sx, sy, sz};
    mSlots = sx * sy * sz;
}

void BrickPool::initPages(const StoreInfo& info)
{
    mPages.assign(info.bricks, 0);
    mPageBuffer = gl::Buffer::create(std::max<std::size_t>(4, mPages.size() * 4));
    mSlotRecord.assign(std::size_t(mSlots), -1);
    mSlotUsed.assign(std::size_t(mSlots), 0);
}

void BrickPool::setEmpty(const std::vector<bool>& empty)
{
    for (std::size_t r = 0; r < mPages.size(); ++r) mPages[r] = (mPages[r] & ~kEmpty) | (empty[r] ? kEmpty : 0u);
    mPagesDirty = true;
}

int BrickPool::assign(std::size_t record, const std::unordered_set<std::size_t>& keep, std::uint64_t pass, bool& evicted)
{
    evicted = false;
    int best = -1;
    for (int s = 0; s < mSlots; ++s) {
        std::int64_t owner = mSlotRecord[std::size_t(s)];
        if (owner < 0) {
            best = s;
            break;
        }
        if (keep.count(std::size_t(owner))) continue;
        if (best < 0 || mSlotUsed[std::size_t(s)] < mSlotUsed[std::size_t(best)]) best = s;
    }
    if (best < 0) throw InvariantError("brick pool: no slot left outside the bricks this pass needs");
    std::int64_t old = mSlotRecord[std::size_t(best)];
    if (old >= 0) {
        mPages[std::size_t(old)] &= ~kSlotMask;
        evicted = true;
    }
    mSlotRecord[std::size_t(best)] = std::int64_t(record);
    mSlotUsed[std::size_t(best)] = pass;
    mPages[record] = (mPages[record] & ~kSlotMask) | pageOf(best);
    mPagesDirty = true;
    return best;
}

std::uint32_t BrickPool::pageOf(int slot) const
{
    const std::uint32_t x = std::uint32_t(slot % mAxis[0]), y = std::uint32_t((slot / mAxis[0]) % mAxis[1]),
                        z = std::uint32_t(slot / (mAxis[0] * mAxis[1]));
    return 1u + (x | y << 10 | z << 20);
}

int BrickPool::slotOf(std::uint32_t page) const
{
    const std::uint32_t p = (page & kSlotMask) - 1u;
    return int(p & 1023u) + mAxis[0] * (int((p >> 10) & 1023u) + mAxis[1] * int(p >> 20));
}

void BrickPool::markFailed(std::size_t record)
{
    if (!failed(record)) ++mFailedCount;
    mPages[record] |= kFailed;
    mPagesDirty = true;
}

void BrickPool::markConstant(std::size_t record)
{
    BC_CHECK((mPages[record] & kSlotMask) == 0);
    mPages[record] |= kConstant;
    mPagesDirty = true;
}

std::vector<std::size_t> BrickPool::residentRecords() const
{
    std::vector<std::size_t> out;
    for (std::int64_t r : mSlotRecord)
        if (r >= 0) out.push_back(std::size_t(r));
    return out;
}

std::array<int, 3> BrickPool::slotOrigin(int slot) const
{
    return {slot % mAxis[0] * mEdge, (slot / mAxis[0]) % mAxis[1] * mEdge, slot / (mAxis[0] * mAxis[1]) * mEdge};
}

void BrickPool::upload(int slot, const std::vector<float>& values)
{
    const std::array<int, 3> o = slotOrigin(slot);
    const float* data = values.data();
    if (mValueScale != 1.0) {
        mScratch.resize(values.size());
        const float inv = float(1.0 / mValueScale);
        for (std::size_t i = 0; i < values.size(); ++i) mScratch[i] = values[i] * inv;
        data = mScratch.data();
    }
    glTextureSubImage3D(mAtlas.name(), 0, o[0], o[1], o[2], mEdge, mEdge, mEdge, GL_RED, GL_FLOAT, data);
}

void BrickPool::upload(int slot, const std::vector<std::uint8_t>& payload)
{
    BC_CHECK_EQ(payload.size(), mSlotBytes);
    mPayloads.upload(std::size_t(slot) * mSlotBytes, mSlotBytes, payload.data());
}

void BrickPool::upload(int slot, const std::vector<std::uint8_t>& codes, float qMin, float qStep)
{
    BC_CHECK(mQuantBits != 0 && codes.size() >= mSlotBytes);  // payloads pad to whole words
    const std::array<int, 3> o = slotOrigin(slot);
    // Codes are little endian, x fastest: the layout GL unpacks (alignment 1) on this host.
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTextureSubImage3D(mAtlas.name(), 0, o[0], o[1], o[2], mEdge, mEdge, mEdge, GL_RED_INTEGER,
                        mQuantBits == 8 ? GL_UNSIGNED_BYTE : GL_UNSIGNED_SHORT, codes.data());
    const float scale[2] = {qMin, qStep};
    mSlotScales.upload(std::size_t(slot) * 8, 8, scale);
}

void BrickPool::touch(std::size_t record, std::uint64_t pass)
{
    std::uint32_t p = mPages[record] & kSlotMask;
    if (p && p != kConstant) mSlotUsed[std::size_t(slotOf(p))] = pass;
}

const gl::Buffer& BrickPool::pageTable()
{
    if (mPagesDirty) {
        mPageBuffer.upload(0, mPages.size() * 4, mPages.data());
        mPagesDirty = false;
    }
    return mPageBuffer;
}

}  // namespace brickcast
