// SPDX-License-Identifier: MIT
// A test fixture with a fresh scratch folder per test (named after the process and the test),
// removed afterwards.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <string>

namespace brickcast::testing {

class ScratchDirTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        mDir = std::filesystem::temp_directory_path() /
               ("brickcast_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->test_suite_name() + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        std::filesystem::remove_all(mDir);
        std::filesystem::create_directories(mDir);
    }
    void TearDown() override { std::filesystem::remove_all(mDir); }
    std::string path(const std::string& name) const { return (mDir / name).string(); }

    std::filesystem::path mDir;
};

}  // namespace brickcast::testing
