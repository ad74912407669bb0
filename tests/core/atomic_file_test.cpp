// SPDX-License-Identifier: MIT
#include "core/atomic_file.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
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

std::string readAll(const fs::path& file)
{
    std::ifstream in(file, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

TEST(WriteAtomically, WritesThroughLinksAndIntoDevices)
{
    fs::path d = freshDir("atomic_links");
    auto writeText = [](const std::string& text) {
        return [text](const std::string& tmp) { std::ofstream(tmp, std::ios::binary) << text; };
    };
    // A link to a file: the file is replaced and the link kept; a chain of links, and a link
    // whose file does not exist yet, the same way.
    std::ofstream(d / "real.png") << "old";
    fs::create_symlink(d / "real.png", d / "link.png");
    fs::create_symlink("link.png", d / "chain.png");  // relative, to a link
    writeAtomically((d / "chain.png").string(), writeText("new"));
    EXPECT_TRUE(fs::is_symlink(fs::symlink_status(d / "link.png")));
    EXPECT_TRUE(fs::is_symlink(fs::symlink_status(d / "chain.png")));
    EXPECT_EQ(readAll(d / "real.png"), "new");
    fs::create_symlink(d / "later.png", d / "dangling.png");
    writeAtomically((d / "dangling.png").string(), writeText("made"));
    EXPECT_TRUE(fs::is_symlink(fs::symlink_status(d / "dangling.png")));
    EXPECT_EQ(readAll(d / "later.png"), "made");
    // A FIFO is written in place (the reader on the other end, opened first so that the writer
    // does not wait for one, gets the bytes); it is not replaced by a regular file.
    ASSERT_EQ(::mkfifo((d / "pipe.png").c_str(), 0600), 0);
    const int readEnd = ::open((d / "pipe.png").c_str(), O_RDONLY | O_NONBLOCK);
    ASSERT_GE(readEnd, 0);
    writeAtomically((d / "pipe.png").string(), writeText("streamed"));
    char received[16] = {};
    const ssize_t got = ::read(readEnd, received, sizeof received);
    ::close(readEnd);
    EXPECT_EQ(std::string(received, std::size_t(std::max<ssize_t>(got, 0))), "streamed");
    EXPECT_EQ(fs::symlink_status(d / "pipe.png").type(), fs::file_type::fifo);
    // A path that reaches a pipe only as the system follows it: /proc/self/fd/N of a pipe (so
    // /dev/stdout under `| cat`) is a link whose text, "pipe:[N]", names no file.
    int fds[2];
    ASSERT_EQ(::pipe2(fds, O_NONBLOCK), 0);
    writeAtomically("/proc/self/fd/" + std::to_string(fds[1]), writeText("piped"));
    char piped[16] = {};
    const ssize_t gotPiped = ::read(fds[0], piped, sizeof piped);
    ::close(fds[0]);
    ::close(fds[1]);
    EXPECT_EQ(std::string(piped, std::size_t(std::max<ssize_t>(gotPiped, 0))), "piped");
    // The file replaced keeps its mode; a name as long as a file system allows (255 bytes) is
    // written too (its temporary's name is cut).
    std::ofstream(d / "private.json") << "secret";
    fs::permissions(d / "private.json", fs::perms::owner_read | fs::perms::owner_write);
    writeAtomically((d / "private.json").string(), writeText("still secret"));
    EXPECT_EQ(fs::status(d / "private.json").permissions() & fs::perms::all,
              fs::perms::owner_read | fs::perms::owner_write);
    EXPECT_EQ(readAll(d / "private.json"), "still secret");
    const std::string longName(250, 'n');
    writeAtomically((d / (longName + ".json")).string(), writeText("long"));
    EXPECT_EQ(readAll(d / (longName + ".json")), "long");
    // A folder is named as such, and left alone.
    fs::create_directories(d / "folder.png");
    try {
        writeAtomically((d / "folder.png").string(), writeText("x"));
        ADD_FAILURE() << "a folder was accepted as an output file";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("folder.png: is a folder"), std::string::npos)
            << e.what();
    }
    EXPECT_TRUE(fs::is_empty(d / "folder.png"));
    // No temporary is left anywhere.
    for (const auto& e : fs::directory_iterator(d))
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
    fs::remove_all(d);
}

}  // namespace
}  // namespace brickcast
