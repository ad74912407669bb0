// SPDX-License-Identifier: MIT
#include "sources/volume.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <cmath>

namespace brickcast {
namespace {

TEST(Volume, StoresEachTypeInDataUnits)
{
    Volume u8(Dims{2, 2, 2}, ValueType::U8);
    u8.set(1, 1, 1, 200.4);
    u8.set(0, 0, 0, 300);  // clamps
    EXPECT_EQ(u8.value(1, 1, 1), 200);
    EXPECT_EQ(u8.value(0, 0, 0), 255);
    Volume u16(Dims{2, 1, 1}, ValueType::U16);
    u16.set(1, 0, 0, 40000);
    EXPECT_EQ(u16.value(1), 40000);
    Volume f(Dims{3, 1, 1}, ValueType::F32);
    f.set(2, 0, 0, -1.5);
    EXPECT_EQ(f.value(2), -1.5);
    EXPECT_EQ(f.index(2, 0, 0), 2u);
}

TEST(Volume, RejectsZeroAndOverflowingDims)
{
    EXPECT_THROW(Volume(Dims{0, 4, 4}, ValueType::U8), ValueError);
    EXPECT_THROW(checkedVoxelCount(Dims{1ull << 32, 1ull << 32, 2}, 1, "v"), ValueError);
    EXPECT_THROW(checkedVoxelCount(Dims{1ull << 31, 1ull << 31, 1}, 8, "v"), ValueError);
    EXPECT_THROW(Volume(Dims{1, 1, 1}, ValueType::U8, {1, 0, 1}), ValueError);
}

TEST(Volume, StatsSkipNonFiniteValues)
{
    Volume v(Dims{4, 1, 1}, ValueType::F32);
    v.set(0, 2.0);
    v.set(1, std::nan(""));
    v.set(2, INFINITY);
    v.set(3, -5.0);
    ValueStats s = v.stats();
    EXPECT_EQ(s.min, -5.0);
    EXPECT_EQ(s.max, 2.0);
    EXPECT_EQ(s.nan, 1u);
    EXPECT_EQ(s.posInf, 1u);
    EXPECT_FALSE(s.allFinite());
}

}  // namespace
}  // namespace brickcast
