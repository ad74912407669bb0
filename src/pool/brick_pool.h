// SPDX-License-Identifier: MIT
// The GPU side of a brick store: a pool of brick slots in one 3D atlas texture (in the store's
// value type: R8, R16, R16F for half stores, R32F), the page table (one entry per brick per level,
// in the store's record order) and LRU bookkeeping of slots. Needs a current GL context.
#pragma once

#include "store/brick_store.h"
#include "gl/objects.h"

#include <cstdint>
#include <unordered_set>
#include <vector>

namespace brickcast {

class BrickPool {
public:
    /// The fewest slots a render can work with: every brick one integration step can read.
    static constexpr int kMinSlots = 24;

    /// How slots hold a store's values.
    enum class Texels {
        Stored,  ///< as the store's type: R8, R16, R16F (half) or R32F
        Wide,    ///< as Stored, but u8 in R16 (k * 257: the same normalized values, two bytes each)
        Float,   ///< R32F whatever the type (GPU codecs decode into floats)
    };
    /// @throw ValueError naming the minimum budget when @p budgetBytes holds fewer than kMinSlots
    /// slots; GlError if the atlas cannot be allocated.
    BrickPool(const StoreInfo& info, std::size_t budgetBytes, Texels texels = Texels::Stored);
    /// A pool whose slots hold payloads of @p payloadBytes (a multiple of 4) in a storage buffer,
    /// not texels (GpuDecode::Direct): the page table and LRU work as for an atlas.
    /// @throw ValueError as above; GlError if the buffer cannot be allocated.
    BrickPool(const StoreInfo& info, std::size_t budgetBytes, std::size_t payloadBytes);

    int slots() const { return mSlots; }
    std::size_t slotBytes() const { return mSlotBytes; }
    const std::array<int, 3>& slotsPerAxis() const { return mAxis; }
    GLuint atlas() const { return mAtlas.name(); }
    /// Texel value -> data units (255 for R8, 65535 for R16, 1 otherwise).
    double valueScale() const { return mValueScale; }

    /// Holds data the kernel can read: a slot, or a constant brick's value from the index.
    bool resident(std::size_t record) const { return (mPages[record] & kSlotMask) != 0; }
    /// A constant brick: resident without a slot (the kernel reads its value from brickMin).
    bool constant(std::size_t record) const { return (mPages[record] & kSlotMask) == kConstant; }
    /// Whether @p record takes a slot when a pass needs it (not failed, not constant).
    bool needsSlot(std::size_t record) const { return !failed(record) && !constant(record); }
    bool failed(std::size_t record) const { return (mPages[record] & kFailed) != 0; }
    /// Whether any brick is marked failed (its lookups then read a stand-in: its minimum).
    bool anyFailed() const { return mFailedCount != 0; }
    std::uint32_t page(std::size_t record) const { return mPages[record]; }
    /// Marks which bricks are empty under the transfer function (kept across loads).
    void setEmpty(const std::vector<bool>& empty);

    /// Marks @p record as unreadable: rays read its minimum and flag themselves (--tolerate-missing).
    void markFailed(std::size_t record);
    /// Marks @p record as constant: resident for good, in no slot.
    void markConstant(std::size_t record);
    /// Records that own a slot now (constant bricks own none).
    std::vector<std::size_t> residentRecords() const;

    /// A slot for @p record, evicting the least recently used slot whose brick is not in
    /// @p keep. Returns the slot; @p evicted is set when a resident brick was dropped.
    int assign(std::size_t record, const std::unordered_set<std::size_t>& keep, std::uint64_t pass, bool& evicted);
    /// The atlas texel where slot @p slot's brick voxel (0, 0, 0) lies.
    std::array<int, 3> slotOrigin(int slot) const;
    /// A pool of quantised slots (q8/q16 codes, decoded by the kernel with each brick's min and
    /// step) of @p bits 8 or 16 (use BrickPool(info, budget, QuantisedSlots{bits})).
    struct QuantisedSlots {
        int bits;
    };
    BrickPool(const StoreInfo& info, std::size_t budgetBytes, QuantisedSlots q);
    /// A quantised pool's (min, step) per slot, vec2 each (null otherwise).
    const gl::Buffer& slotScales() const { return mSlotScales; }
    /// Uploads a q8/q16 payload into @p slot of a quantised pool, with its brick's min and step.
    void upload(int slot, const std::vector<std::uint8_t>& codes, float qMin, float qStep);
    /// A payload pool's buffer (null for an atlas pool).
    const gl::Buffer& payloads() const { return mPayloads; }
    /// Uploads a payload (payloadBytes) into @p slot of a payload pool.
    void upload(int slot, const std::vector<std::uint8_t>& payload);
    /// Uploads @p values ((B+2A)^3 floats, data units) into @p slot.
    void upload(int slot, const std::vector<float>& values);
    /// Marks @p record as used in @p pass (LRU).
    void touch(std::size_t record, std::uint64_t pass);

    /// The page table as the kernel reads it; call after changes and before a pass.
    const gl::Buffer& pageTable();

    static constexpr std::uint32_t kEmpty = 0x80000000u;   ///< BC_PAGE_EMPTY
    static constexpr std::uint32_t kFailed = 0x40000000u;  ///< BC_PAGE_FAILED
    static constexpr std::uint32_t kSlotMask = 0x3FFFFFFFu;
    static constexpr std::uint32_t kConstant = 0x3FFFFFFFu;  ///< BC_PAGE_CONSTANT: no slot's entry (at most 511 per axis)

private:
    /// The page entry of a resident brick in @p slot: 1 + its atlas grid position packed as
    /// x | y << 10 | z << 20 (the kernel unpacks it with shifts), and back.
    std::uint32_t pageOf(int slot) const;
    int slotOf(std::uint32_t page) const;

    int mSlots = 0, mEdge = 0;
    std::array<int, 3> mAxis{};
    std::size_t mSlotBytes = 0;
    double mValueScale = 1;
    /// The grid of slots @p budgetBytes holds (at least kMinSlots, at most @p perAxisLimit and 511
    /// per axis). @throw ValueError naming the minimum budget.
    void layOut(std::size_t budgetBytes, int perAxisLimit);
    /// Slots of mEdge^3 texels that fit along one axis of a 3D texture.
    int atlasSlotsPerAxis() const;
    void initPages(const StoreInfo& info);
    gl::Texture3D mAtlas;
    gl::Buffer mPayloads;
    gl::Buffer mSlotScales;
    int mQuantBits = 0;  ///< 8 or 16 in a quantised pool
    gl::Buffer mPageBuffer;
    std::vector<std::uint32_t> mPages;
    std::size_t mFailedCount = 0;
    bool mPagesDirty = true;
    std::vector<std::int64_t> mSlotRecord;   ///< -1: free
    std::vector<std::uint64_t> mSlotUsed;    ///< last pass that used the slot
    std::vector<float> mScratch;
};

}  // namespace brickcast
