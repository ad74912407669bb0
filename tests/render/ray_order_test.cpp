// SPDX-License-Identifier: MIT
// The order drivers cast rays in: tiles of neighbouring pixels, every point exactly once.
#include "render/ray_order.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <numeric>

namespace brickcast {
namespace {

TEST(RayOrder, ZOrderMakesTilesOfARowMajorImageAndIsAPermutation)
{
    const int w = 37, h = 21;  // not powers of two: the Z-order skips the cells beyond the image
    std::vector<glm::vec2> pts;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) pts.emplace_back(float(x) + 0.5f, float(y) + 0.5f);
    const std::vector<std::uint32_t> order = coherentOrder(pts);
    ASSERT_EQ(order.size(), pts.size());
    std::vector<std::uint32_t> sorted = order;
    std::sort(sorted.begin(), sorted.end());
    std::vector<std::uint32_t> identity(pts.size());
    std::iota(identity.begin(), identity.end(), 0u);
    EXPECT_EQ(sorted, identity);
    // The first 8 points (a SIMD group of llvmpipe) are the 4 x 2 tile at the origin, the first 32
    // (a warp) the 8 x 4 one, the first 64 the 8 x 8 one.
    for (std::size_t k = 0; k < 64; ++k) {
        const glm::vec2 p = pts[order[k]];
        const int x = int(p.x), y = int(p.y);
        if (k < 8) {
            EXPECT_TRUE(x < 4 && y < 2) << k;
        }
        if (k < 32) {
            EXPECT_TRUE(x < 8 && y < 4) << k;
        }
        EXPECT_TRUE(x < 8 && y < 8) << k;
    }
    // Gathering and scattering back restore the caller's order.
    EXPECT_EQ(scatterFromOrder(gatherInOrder(pts, order), order), pts);
}

TEST(RayOrder, PointsOfOnePixelKeepTheirOrderAndOddCoordinatesAreClamped)
{
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::vector<glm::vec2> pts = {{1.75f, 0.25f}, {0.5f, 0.5f}, {1.25f, 0.75f}, {-3.0f, nan},
                                        {1e9f, 1e9f},   {0.0f, 0.0f}, {1.0f, 0.0f}};
    const std::vector<std::uint32_t> order = coherentOrder(pts);
    // Cell (0, 0): points 1, 3 (clamped), 5; cell (1, 0): 0, 2, 6 in their order; the huge one last.
    EXPECT_EQ(order, (std::vector<std::uint32_t>{1, 3, 5, 0, 2, 6, 4}));
    EXPECT_TRUE(coherentOrder({}).empty());
}

}  // namespace
}  // namespace brickcast
