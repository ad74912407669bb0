// SPDX-License-Identifier: MIT
#include "render/ray_order.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>

namespace brickcast {

namespace {
/// The bits of @p v (16) spread to the even bits of the result.
std::uint32_t spreadBits(std::uint32_t v)
{
    v &= 0xFFFFu;
    v = (v | (v << 8)) & 0x00FF00FFu;
    v = (v | (v << 4)) & 0x0F0F0F0Fu;
    v = (v | (v << 2)) & 0x33333333u;
    v = (v | (v << 1)) & 0x55555555u;
    return v;
}

std::uint32_t cell(float c)
{
    // NaN and negative coordinates go to cell 0, huge ones to the last.
    return c > 0.0f ? std::uint32_t(std::min(std::floor(c), 65535.0f)) : 0u;
}
}  // namespace

std::vector<std::uint32_t> coherentOrder(const std::vector<glm::vec2>& points)
{
    BC_CHECK_LE(points.size(), std::size_t(0xFFFFFFFFu));
    const std::size_t n = points.size();
    std::vector<std::uint32_t> keys(n);
    std::uint32_t all = 0;
    for (std::size_t i = 0; i < n; ++i) {
        keys[i] = spreadBits(cell(points[i].x)) | (spreadBits(cell(points[i].y)) << 1);
        all |= keys[i];
    }
    // A stable radix sort, a byte at a time, over the bytes some key uses (two for images up to
    // 256 x 256 pixels, three up to 4096 x 4096): linear time, where a comparison sort of a
    // 512 x 512 image's points would cost a sizeable part of the kernel's time on two cores.
    std::vector<std::uint32_t> order(n), next(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = std::uint32_t(i);
    for (int shift = 0; shift < 32 && (all >> shift) != 0; shift += 8) {
        std::size_t count[257] = {};
        for (std::uint32_t i : order) ++count[((keys[i] >> shift) & 0xFFu) + 1];
        for (int b = 0; b < 256; ++b) count[b + 1] += count[b];
        for (std::uint32_t i : order) next[count[(keys[i] >> shift) & 0xFFu]++] = i;
        order.swap(next);
    }
    return order;
}

}  // namespace brickcast
