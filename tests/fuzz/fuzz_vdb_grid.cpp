// SPDX-License-Identifier: MIT
// libFuzzer: the brick grid decoder on arbitrary grid bytes: a FormatError or a decoded brick,
// never a crash, an overrun of its output or an allocation the bytes do not justify. The
// descriptor's own name and end position are passed back in as the index would give them, so
// mutated inputs reach the tree walk and the value buffers.
#include "store/vdb_grid_decoder.h"
#include "core/error.h"

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace {

/// A 32-bit length and that many characters at @p at; false when they do not fit.
bool takeString(const std::uint8_t* data, std::size_t size, std::size_t& at, std::string* out)
{
    std::uint32_t n = 0;
    if (at + 4 > size) return false;
    std::memcpy(&n, data + at, 4);
    if (n > 256 || at + 4 + n > size) return false;
    if (out) out->assign(reinterpret_cast<const char*>(data + at + 4), n);
    at += 4 + n;
    return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
    std::size_t at = 0;
    std::string name;
    if (!takeString(data, size, at, &name) || !takeString(data, size, at, nullptr) ||
        !takeString(data, size, at, nullptr) || at + 24 > size)
        return 0;
    std::int64_t end = 0;
    std::memcpy(&end, data + at + 16, 8);
    if (end < std::int64_t(size)) return 0;
    // The seeds are bricks of 8^3 voxels with a one-voxel apron.
    constexpr int kEdge = 10;
    std::vector<float> floats(kEdge * kEdge * kEdge);
    std::vector<std::int32_t> ints(floats.size());
    const brickcast::vdbfile::Header header{224, 10, 0};
    // Both ways an Int32Grid is read: to ints, and converted to floats as u8/u16 stores read it.
    for (bool intsAsFloats : {false, true}) {
        try {
            brickcast::vdbfile::decodeGrid(
                data, size, std::uint64_t(end) - size, header, name, kEdge, floats.data(),
                intsAsFloats ? nullptr : ints.data(), nullptr, intsAsFloats);
        } catch (const brickcast::Error&) {
        }
    }
    return 0;
}
