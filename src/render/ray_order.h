// SPDX-License-Identifier: MIT
// The order a driver casts its rays in. A SIMD group (llvmpipe's 8 lanes, a GPU's warp) runs each
// loop of the kernel until its last ray leaves it, so the rays of a group should enter bricks,
// leave empty space and end at close parameters: a tile of neighbouring pixels rather than a row.
// The drivers cast image-plane points in the Z-order (Morton order) of the pixels they fall in,
// which makes every aligned run of 4^k (2 x 4^k) consecutive points of a full image a square
// (2:1) tile where the image holds the whole tile (at its right and bottom edges runs are the
// parts of tiles inside it), and return the results in the caller's order.
#pragma once

#include <glm/glm.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace brickcast {

/// The indices of @p points in the Z-order of the pixels (unit cells, clamped to [0, 65535]) they
/// fall in; points in one pixel keep their order.
std::vector<std::uint32_t> coherentOrder(const std::vector<glm::vec2>& points);

/// v[order[0]], v[order[1]], ...
template <class T>
std::vector<T> gatherInOrder(const std::vector<T>& v, const std::vector<std::uint32_t>& order)
{
    std::vector<T> out;
    out.reserve(order.size());
    for (std::uint32_t i : order) out.push_back(v[i]);
    return out;
}

/// The inverse of gatherInOrder: out[order[k]] = v[k].
template <class T>
std::vector<T> scatterFromOrder(std::vector<T> v, const std::vector<std::uint32_t>& order)
{
    std::vector<T> out(v.size());
    for (std::size_t k = 0; k < order.size(); ++k) out[order[k]] = std::move(v[k]);
    return out;
}

}  // namespace brickcast
