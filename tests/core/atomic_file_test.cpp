// SPDX-License-Identifier: MIT
#include "core/atomic_file.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace brickcast {
namespace {

namespace fs = std::filesystem;

fs::path freshDir(const std::string& name)
{
    fs::path d =
        fs::temp_directory_path() / ("brickcast_test_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

TEST(WriteAtomically, RenamesOnlyWhenComplete)
{
    fs::path d = freshDir("atomic");
    std::string target = (d / "out.txt").string();
    {
        std::ofstream(target) << "old";
    }
    EXPECT_THROW(writeAtomically(target,
                                 [](const std::string& tmp) {
                                     std::ofstream(tmp) << "partial";
                                     throw IoError("disk full");
                                 }),
                 IoError);
    std::ifstream in(target);
    std::string content;
    in >> content;
    EXPECT_EQ(content, "old") << "a failed write must leave the previous file untouched";
    EXPECT_EQ(std::distance(fs::directory_iterator(d), fs::directory_iterator()), 1)
        << "no temporary left behind";
    writeAtomically(target, [](const std::string& tmp) { std::ofstream(tmp) << "new"; });
    std::ifstream in2(target);
    in2 >> content;
    EXPECT_EQ(content, "new");
    fs::remove_all(d);
}

}  // namespace
}  // namespace brickcast
