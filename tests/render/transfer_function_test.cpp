// SPDX-License-Identifier: MIT
#include "render/transfer_function.h"

#include "core/error.h"

#include <gtest/gtest.h>

namespace brickcast {
namespace {

TEST(TransferFunction, PiecewiseLinearWithHeldEnds)
{
    TransferFunction tf({{0.0, {0, 0, 0}, 0}, {1.0, {1, 2, 4}, 8}, {3.0, {1, 0, 0}, 0}});
    EXPECT_DOUBLE_EQ(tf.evaluate(0.5).absorption, 4.0);
    EXPECT_DOUBLE_EQ(tf.evaluate(0.5).emission[2], 2.0);
    EXPECT_DOUBLE_EQ(tf.evaluate(2.0).absorption, 4.0);
    EXPECT_DOUBLE_EQ(tf.evaluate(-10).absorption, 0.0);
    EXPECT_DOUBLE_EQ(tf.evaluate(1e30).emission[0], 1.0);
    EXPECT_DOUBLE_EQ(tf.evaluate(1.0).absorption, 8.0);
}

TEST(TransferFunction, InvalidPointsAreRejected)
{
    EXPECT_THROW(TransferFunction(std::vector<TfPoint>{}), ValueError);
    EXPECT_THROW(TransferFunction({{1.0, {0, 0, 0}, 0}, {0.5, {0, 0, 0}, 0}}), ValueError);
    EXPECT_THROW(TransferFunction({{1.0, {0, 0, 0}, 0}, {1.0, {0, 0, 0}, 0}}), ValueError);
    EXPECT_THROW(TransferFunction({{0.0, {-1, 0, 0}, 0}}), ValueError);
    EXPECT_THROW(TransferFunction({{0.0, {0, 0, 0}, 1e13}}), ValueError);
}

}  // namespace
}  // namespace brickcast
