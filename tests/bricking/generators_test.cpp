// SPDX-License-Identifier: MIT
#include "sources/generators.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <cmath>

namespace brickcast {
namespace {

TEST(Generators, MarschnerLobbFollowsTheFormula)
{
    // At the voxel nearest the centre of an odd grid, x = y = z = 0: r = 0, rho_r = cos(2 pi 6) =
    // 1, so rho = (1 - 0 + 0.25 * 2) / 2.5 = 0.6.
    auto g = makeGenerator("marschner-lobb");
    EXPECT_NEAR(g->value({33, 33, 33}, 16, 16, 16), 0.6, 1e-12);
    Volume v = generateVolume("marschner-lobb", {16, 16, 16}, ValueType::F32);
    ValueStats s = v.stats();
    EXPECT_GE(s.min, 0.0);
    EXPECT_LE(s.max, 1.0);
}

TEST(Generators, RampIsLinearInX)
{
    Volume v = generateVolume("ramp", {8, 3, 2}, ValueType::F32);
    for (std::size_t i = 0; i < 8; ++i)
        EXPECT_FLOAT_EQ(float(v.value(i, 2, 1)), float((i + 0.5) / 8));
}

TEST(Generators, DefaultsAndDeterminism)
{
    EXPECT_EQ(makeGenerator("mixing-layer")->defaultDims(), (Dims{682, 61, 132}));
    Volume a = generateVolume("ct-solid", {20, 20, 20}, ValueType::U8);
    Volume b = generateVolume("ct-solid", {20, 20, 20}, ValueType::U8);
    EXPECT_TRUE(std::equal(a.bytes(), a.bytes() + a.byteCount(), b.bytes()));
    ValueStats s = a.stats();
    EXPECT_EQ(s.min, 0.0) << "air around the part";
    EXPECT_GT(s.max, 0.6 * 255) << "steel liners denser than the aluminium block";
    std::size_t aluminium = 0;
    for (std::size_t i = 0; i < a.voxelCount(); ++i)
        aluminium += a.value(i) == 140.0 ? 1 : 0;  // 0.55 * 255
    EXPECT_GT(aluminium, 0u) << "solid aluminium voxels away from every edge";
    Volume sdf = generateVolume("sdf", {32, 32, 32}, ValueType::F32);
    EXPECT_LT(sdf.value(16, 16, 16), 0.0) << "the centre lies inside the shape";
    EXPECT_GT(sdf.value(0, 0, 0), 0.0) << "the corner lies outside";
    EXPECT_THROW(makeGenerator("dragon"), ValueError);
}

}  // namespace
}  // namespace brickcast
