// SPDX-License-Identifier: MIT
// Mapped brick files: the bytes as the file holds them, a file cut short under the mapping read
// as zeros and flagged (not a crash), and every other SIGBUS handled as it was before.
#include "bricking/mapped_file.h"

#include <gtest/gtest.h>

#include "testing/scratch_dir.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace brickcast {
namespace {

class MappedFileTest : public testing::ScratchDirTest {
protected:
    /// A file of @p n bytes, byte i = i * 7 + 1 (mod 256): no page of it is zeros.
    std::string makeFile(const std::string& name, std::size_t n)
    {
        std::vector<char> bytes(n);
        for (std::size_t i = 0; i < n; ++i) bytes[i] = char(i * 7 + 1);
        std::ofstream(path(name), std::ios::binary).write(bytes.data(), std::streamsize(n));
        return path(name);
    }
    static std::unique_ptr<MappedFile> mapPath(const std::string& file, std::size_t n)
    {
        const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
        EXPECT_GE(fd, 0) << file;
        auto m = MappedFile::map(fd, n);
        ::close(fd);  // the mapping keeps the file
        return m;
    }
};

TEST_F(MappedFileTest, HoldsTheFilesBytesAfterItsDescriptorIsClosed)
{
    const std::size_t n = 3 * 4096 + 123;  // not a whole number of pages
    const std::string file = makeFile("f", n);
    auto m = mapPath(file, n);
    ASSERT_NE(m, nullptr);
    EXPECT_EQ(m->size(), n);
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(m->data()[i], std::uint8_t(i * 7 + 1)) << i;
    EXPECT_EQ(m->lostPages(), 0u);
    EXPECT_EQ(MappedFile::map(-1, n), nullptr) << "no file, no mapping";
    EXPECT_EQ(mapPath(file, 0), nullptr) << "nothing to map";
}

TEST_F(MappedFileTest, PagesCutFromTheFileReadAsZerosAndAreCountedOnce)
{
    const long page = ::sysconf(_SC_PAGESIZE);
    const std::size_t n = std::size_t(page) * 8;
    const std::string file = makeFile("cut", n);
    auto m = mapPath(file, n);
    auto other = mapPath(makeFile("other", n), n);
    ASSERT_NE(m, nullptr);
    ASSERT_NE(other, nullptr);
    EXPECT_EQ(m->data()[n - 1], std::uint8_t((n - 1) * 7 + 1));  // mapped in before the cut
    // The file loses its last five pages while mapped (another process truncating it in place).
    ASSERT_EQ(::truncate(file.c_str(), off_t(3 * page)), 0);
    // Bytes still in the file read as they are; those cut away read as zeros where a plain
    // mapping would raise SIGBUS and end the process.
    EXPECT_EQ(m->data()[3 * page - 1], std::uint8_t((3 * page - 1) * 7 + 1));
    EXPECT_EQ(m->lostPages(), 0u) << "nothing lost has been touched yet";
    EXPECT_EQ(m->data()[5 * page + 10], 0);
    EXPECT_EQ(m->lostPages(), 1u);
    EXPECT_EQ(m->data()[5 * page + 11], 0);
    EXPECT_EQ(m->lostPages(), 1u) << "a lost page reads as zeros from then on, counted once";
    EXPECT_EQ(m->data()[n - 1], 0);
    EXPECT_EQ(m->lostPages(), 2u);
    EXPECT_EQ(m->data()[3 * page - 1], std::uint8_t((3 * page - 1) * 7 + 1)) << "still in the file";
    EXPECT_EQ(other->lostPages(), 0u) << "only the mapping that lost pages";
    EXPECT_EQ(other->data()[n - 1], std::uint8_t((n - 1) * 7 + 1));
}

TEST_F(MappedFileTest, OtherBusErrorsStillEndTheProcess)
{
    // A mapping of our own (not a MappedFile) past its file's end: SIGBUS, as without the
    // handler that MappedFile installs.
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    const std::string file = makeFile("plain", 100);
    auto m = mapPath(file, 100);  // installs the handler
    ASSERT_NE(m, nullptr);
    EXPECT_EXIT(
        {
            const int fd = ::open(file.c_str(), O_RDONLY);
            const std::size_t page = std::size_t(::sysconf(_SC_PAGESIZE));
            auto* p = static_cast<volatile const std::uint8_t*>(
                ::mmap(nullptr, 4 * page, PROT_READ, MAP_SHARED, fd, 0));
            std::exit(p[3 * page]);  // beyond the file's only page
        },
        ::testing::KilledBySignal(SIGBUS), "");
    EXPECT_EXIT(::raise(SIGBUS), ::testing::KilledBySignal(SIGBUS), "");
}

TEST_F(MappedFileTest, OtherBusErrorsGoToTheHandlerThatWasThereBefore)
{
    // In a fresh process, so that a handler is in place before the first mapping installs its
    // own.
    GTEST_FLAG_SET(death_test_style, "threadsafe");
    const std::string file = makeFile("before", 100);
    EXPECT_EXIT(
        {
            struct sigaction mine {};
            mine.sa_handler = [](int) { ::_exit(42); };
            sigemptyset(&mine.sa_mask);
            ::sigaction(SIGBUS, &mine, nullptr);
            auto m = mapPath(file, 100);
            if (!m) std::exit(1);
            ::raise(SIGBUS);
            std::exit(2);
        },
        ::testing::ExitedWithCode(42), "");
}

}  // namespace
}  // namespace brickcast
