// SPDX-License-Identifier: MIT
// The OpenVDB reader on grids written here: fog volumes and level sets chosen by name, their
// transforms, double grids, and files that crash OpenVDB's reader.
#include "sources/slice_source.h"

#include "core/error.h"
#include "core/interrupt.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"
#include "testing/source_checks.h"
#include "testing/source_files.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include <cmath>
#include <fstream>
#include <iterator>

namespace brickcast {
namespace {

using testing::errorOf;
using testing::expectError;
using testing::pattern;

class VdbSource : public testing::ScratchDirTest {};

TEST_F(VdbSource, FogVolumesAndLevelSetsByName)
{
    openvdb::initialize();
    auto fog = openvdb::FloatGrid::create(0.0f);
    fog->setName("density");
    fog->setGridClass(openvdb::GRID_FOG_VOLUME);
    auto acc = fog->getAccessor();
    for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 4; ++j)
            for (int i = 0; i < 5; ++i)
                acc.setValue(openvdb::Coord(i - 2, j + 10, k),
                             pattern(std::size_t(i), std::size_t(j), std::size_t(k)) + 1);
    auto ls =
        openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(1.0f, openvdb::Vec3f(0), 0.25f);
    ls->setName("sphere");
    openvdb::io::File(path("g.vdb")).write({fog, ls});

    auto s = openVdbSource(path("g.vdb"), "density");
    ASSERT_EQ(s->dims(), (Dims{5, 4, 3}));
    Volume v = readWholeSource(*s);
    EXPECT_EQ(v.value(4, 3, 2), pattern(4, 3, 2) + 1);
    // Rows of slices, as a conversion in bands reads them, from the grid's bounding box.
    ASSERT_TRUE(s->readsRows());
    std::vector<float> rows(5 * 2 * 2);
    s->readRows(1, 2, 1, 3, rows.data());
    for (std::size_t k = 0; k < 2; ++k)
        for (std::size_t j = 0; j < 2; ++j)
            for (std::size_t i = 0; i < 5; ++i)
                EXPECT_EQ(rows[(k * 2 + j) * 5 + i], pattern(i, j + 1, k + 1) + 1) << i << j << k;
    auto sphere = openVdbSource(path("g.vdb"), "sphere");
    Volume sv = readWholeSource(*sphere);
    Dims sd = sphere->dims();
    EXPECT_LT(sv.value(sd.x / 2, sd.y / 2, sd.z / 2), 0.0f) << "inside the level set is negative";
    EXPECT_NEAR(sphere->spacing()[0], 0.25, 1e-9);
    // A rotated, scaled, moved grid: its axes, spacing and the active box's world corner.
    auto turned = fog->deepCopy();
    turned->setName("turned");
    auto xform = openvdb::math::Transform::createLinearTransform(0.5);
    xform->postRotate(M_PI / 2, openvdb::math::Z_AXIS);  // index x to world +y, index y to world -x
    xform->postTranslate(openvdb::Vec3d(1, 2, 3));
    turned->setTransform(xform);
    openvdb::io::File(path("t.vdb")).write({turned});
    auto t = openVdbSource(path("t.vdb"), "turned");
    const std::array<double, 9> axes{0, -1, 0, 1, 0, 0, 0, 0, 1};
    for (int i = 0; i < 9; ++i)
        EXPECT_NEAR(t->orientation().axes[std::size_t(i)], axes[std::size_t(i)], 1e-9) << i;
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(t->spacing()[std::size_t(a)], 0.5, 1e-9);
    // The box starts at index (-2, 10, 0): world = R * 0.5 * index + (1, 2, 3) = (1 - 5, 2 - 1, 3).
    EXPECT_NEAR(t->orientation().origin[0], -4, 1e-9);
    EXPECT_NEAR(t->orientation().origin[1], 1, 1e-9);
    EXPECT_NEAR(t->orientation().origin[2], 3, 1e-9);
    expectError([&] { openVdbSource(path("g.vdb"), "temperature"); },
                "no grid named 'temperature' (the file has: density, sphere)");
}

TEST_F(VdbSource, DoubleGridsKeepTheirTilesAndInactiveValues)
{
    // A double fog volume whose 16^3 block is stored as active tiles (0.1, which float rounds),
    // and a double level set, whose inside is inactive values of minus the background.
    openvdb::initialize();
    auto fog = openvdb::DoubleGrid::create(0.0);
    fog->setName("fog");
    fog->tree().fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(15)), 0.1, true);
    fog->tree().setValue(openvdb::Coord(20, 3, 3), 2.5);
    ASSERT_GT(fog->tree().activeTileCount(), 0u) << "the block is tiles, not leaves";
    auto ls =
        openvdb::tools::createLevelSetSphere<openvdb::DoubleGrid>(1.0, openvdb::Vec3d(0), 0.25);
    ls->setName("ls");
    openvdb::io::File(path("d.vdb")).write({fog, ls});
    auto s = openVdbSource(path("d.vdb"), "fog");
    ASSERT_EQ(s->dims(), (Dims{21, 16, 16}));
    Volume v = readWholeSource(*s);
    for (std::size_t k = 0; k < 16; ++k)
        for (std::size_t j = 0; j < 16; ++j)
            for (std::size_t i = 0; i < 16; ++i)
                ASSERT_EQ(float(v.value(i, j, k)), 0.1f) << i << j << k;
    EXPECT_EQ(v.value(20, 3, 3), 2.5);
    EXPECT_EQ(v.value(18, 3, 3), 0.0);
    EXPECT_EQ(s->loss().inexactVoxels, 16u * 16u * 16u) << "each voxel of the tiles, once";
    EXPECT_NEAR(s->loss().maxError, std::fabs(double(0.1f) - 0.1), 1e-18);
    auto sphere = openVdbSource(path("d.vdb"), "ls");
    Volume sv = readWholeSource(*sphere);
    const Dims sd = sphere->dims();
    EXPECT_NEAR(sv.value(sd.x / 2, sd.y / 2, sd.z / 2), -3 * 0.25, 1e-6)
        << "the inside keeps minus the background";
}

TEST_F(VdbSource, AFileThatCrashesOpenVdbsReaderIsAnError)
{
    // A half-float level set with one byte amid its leaf masks off by 11: OpenVDB 10's reader
    // then writes past a heap block while it reads the grid, and glibc aborts the process
    // ("malloc(): corrupted top size"). Read in this process it would end the test run; the
    // source reads it in a child process first and reports the file as damaged.
    if (openvdb::OPENVDB_LIBRARY_MAJOR_VERSION != 10)
        GTEST_SKIP() << "the damaged byte is found for OpenVDB 10's file layout (Debian 12)";
    openvdb::initialize();
    auto g = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(1.0f, openvdb::Vec3f(0),
                                                                      0.0588235f, 3.0f);
    g->setName("sphere");
    g->setSaveFloatAsHalf(true);
    openvdb::io::File(path("good.vdb")).write({g});
    std::vector<char> bytes;
    {
        std::ifstream in(path("good.vdb"), std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    ASSERT_GT(bytes.size(), 78500u);
    bytes[78500] = char(bytes[78500] + 11);
    std::ofstream(path("bad.vdb"), std::ios::binary)
        .write(bytes.data(), std::streamsize(bytes.size()));
    EXPECT_GT(openVdbSource(path("good.vdb"), "sphere")->dims().x, 30u);
    const std::string e = errorOf([&] { openVdbSource(path("bad.vdb"), "sphere"); });
    EXPECT_NE(e.find(path("bad.vdb") + ": grid 'sphere' crashes OpenVDB's reader"),
              std::string::npos)
        << e;
    // An error longer than a pipe holds (64 KiB) comes back whole: the file's 1500 grid names.
    openvdb::GridPtrVec many;
    for (int i = 0; i < 1500; ++i) {
        many.push_back(openvdb::FloatGrid::create());
        many.back()->setName("a_grid_whose_name_is_long_enough_to_fill_pipes_" + std::to_string(i));
    }
    openvdb::io::File(path("many.vdb")).write(many);
    const std::string names = errorOf([&] { openVdbSource(path("many.vdb"), "nope"); });
    EXPECT_GT(names.size(), 65536u);
    EXPECT_NE(names.find("no grid named 'nope'"), std::string::npos) << names.substr(0, 200);
    EXPECT_NE(names.find("pipes_1499"), std::string::npos);
    EXPECT_EQ(names.back(), ')') << names.substr(names.size() - 200);
    // An interrupt ends the trial read at once, whatever it is doing.
    interruptRequested().store(true);
    EXPECT_THROW(openVdbSource(path("good.vdb"), "sphere"), Interrupted);
    clearInterrupt();
}

}  // namespace
}  // namespace brickcast
