// SPDX-License-Identifier: MIT
#include "core/atomic_file.h"

#include "core/error.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace brickcast {

void syncToDisk(const std::string& path)
{
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        throw IoError(path + ": cannot open to flush it to disk (" + std::strerror(errno) + ")");
    const int rc = ::fsync(fd);
    const int err = errno;
    ::close(fd);
    // EINVAL: a file system (or file) that has nothing to flush.
    if (rc != 0 && err != EINVAL)
        throw IoError(path + ": cannot flush to disk (" + std::strerror(err) + ")");
}

namespace {

/// The file a chain of symbolic links ends at (the path itself when it is not a link; the last
/// link's target when that does not exist yet). @throw IoError for a loop.
std::filesystem::path followLinks(std::filesystem::path path)
{
    namespace fs = std::filesystem;
    for (int hops = 0;; ++hops) {
        std::error_code ec;
        if (!fs::is_symlink(fs::symlink_status(path, ec))) return path;
        if (hops == 40) throw IoError(path.string() + ": too many levels of symbolic links");
        const fs::path to = fs::read_symlink(path, ec);
        if (ec)
            throw IoError(path.string() + ": cannot read the symbolic link (" + ec.message() + ")");
        path = to.is_absolute() ? to : path.parent_path() / to;
    }
}

/// Flushes a folder's entries after a rename. A folder this process may write but not read
/// (mode 0333) cannot be opened to flush: the output is in place, and its bytes were flushed.
void syncFolder(const std::string& folder)
{
    if (::access(folder.c_str(), R_OK) != 0 && errno == EACCES) return;
    syncToDisk(folder);
}

}  // namespace

void writeAtomically(const std::string& path,
                     const std::function<void(const std::string& tmpPath)>& write)
{
    namespace fs = std::filesystem;
    // What the path is, through its links as the system follows them (/dev/stdout ends at a
    // pipe whose link text, "pipe:[N]", names no file).
    std::error_code ec;
    const fs::file_status status = fs::status(path, ec);
    if (fs::is_directory(status)) throw IoError(path + ": is a folder (expected a file name)");
    if (fs::exists(status) && !fs::is_regular_file(status)) {
        write(path);
        return;
    }
    const fs::path target = followLinks(path);
    const fs::path folder = target.has_parent_path() ? target.parent_path() : fs::path(".");
    // The name's first 200 bytes, so that the temporary's name stays within the 255 a file
    // system allows however long the output's is.
    const std::string tmp = (folder / ("." + target.filename().string().substr(0, 200) + ".tmp-" +
                                       std::to_string(getpid())))
                                .string();
    struct stat old {};
    const bool replacing = ::stat(target.c_str(), &old) == 0;
    try {
        write(tmp);
        if (replacing) {
            // The file replaced keeps its mode (a private 0600 file stays private) and, where
            // this process may set them, its owner and group.
            if (::chmod(tmp.c_str(), old.st_mode & 07777) != 0)
                throw IoError(path + ": cannot give the new file the old one's mode (" +
                              std::strerror(errno) + ")");
            [[maybe_unused]] const int owned = ::chown(tmp.c_str(), old.st_uid, old.st_gid);
        }
        syncToDisk(tmp);
    } catch (...) {
        std::remove(tmp.c_str());
        throw;
    }
    if (std::rename(tmp.c_str(), target.c_str()) != 0) {
        int err = errno;
        std::remove(tmp.c_str());
        throw IoError(path + ": cannot rename the finished output into place (" +
                      std::strerror(err) + ")");
    }
    syncFolder(folder.string());
}

std::string writeFailureReason(int err)
{
    return err ? std::string(" (") + std::strerror(err) + ")" : std::string();
}

void writeBytes(const std::string& file, const std::string& bytes, const std::string& failure,
                const std::string& noReason)
{
    errno = 0;
    std::ofstream out(file, std::ios::binary);
    out.write(bytes.data(), std::streamsize(bytes.size()));
    out.close();
    if (out) return;
    const int err = errno;
    throw IoError(failure + (err ? writeFailureReason(err) : noReason));
}

void writeTextAtomically(const std::string& path, const std::string& text, const std::string& what)
{
    writeAtomically(path, [&](const std::string& tmp) {
        writeBytes(tmp, text, path + ": cannot write" + (what.empty() ? "" : " " + what));
    });
}

std::string readBytes(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError(path + ": cannot open file for reading");
    std::ostringstream s;
    s << in.rdbuf();
    if (in.bad()) throw IoError(path + ": read failed");
    return s.str();
}

FolderTarget checkFolderTarget(const std::string& output, bool force,
                               const std::function<bool(const std::string&)>& isKind,
                               const std::string& kind, const std::string& contents)
{
    namespace fs = std::filesystem;
    FolderTarget t;
    t.path = output;
    while (t.path.size() > 1 && t.path.back() == '/') t.path.pop_back();
    t.replace = fs::exists(t.path);
    if (t.replace && !force) throw ValueError(t.path + ": already exists (pass --force to replace it)");
    if (t.replace && !isKind(t.path))
        throw ValueError(t.path + ": exists and is not a " + kind + " (" + contents + "); --force replaces only " +
                         kind + "s");
    const fs::path target(t.path);
    t.parent = target.has_parent_path() ? target.parent_path().string() : std::string(".");
    if (!fs::is_directory(t.parent)) throw IoError(t.path + ": the folder " + t.parent + " does not exist");
    return t;
}

std::string makeTempFolder(const FolderTarget& target)
{
    namespace fs = std::filesystem;
    const std::string tmp =
        (fs::path(target.parent) / ("." + fs::path(target.path).filename().string() + ".tmp-" + std::to_string(getpid())))
            .string();
    std::error_code ec;
    fs::remove_all(tmp, ec);
    if (!fs::create_directory(tmp, ec)) throw IoError(target.path + ": cannot create " + tmp + " (" + ec.message() + ")");
    return tmp;
}

std::string moveFolderIntoPlace(const std::string& tmp, const std::string& path, bool replace,
                                const std::string& what)
{
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!replace) {
        if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) == 0)
            return {};
        if (errno == EEXIST)
            throw ValueError(path + ": appeared while the " + what + " was written; it was left as it is");
        if (errno != EINVAL && errno != ENOSYS)
            throw IoError(path + ": cannot rename the finished " + what + " into place (" +
                          std::strerror(errno) + ")");
        fs::rename(tmp, path, ec);
        if (ec)
            throw IoError(path + ": cannot rename the finished " + what + " into place (" + ec.message() +
                          ")");
        return {};
    }
    // The old folder, once the new one is in place: what of it cannot be removed is reported.
    auto removeOld = [&](const std::string& old) -> std::string {
        fs::remove_all(old, ec);
        if (!ec) return {};
        return path + ": the replaced " + what + " could not be removed entirely (" + ec.message() +
               "); what is left of it is at " + old;
    };
    if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, path.c_str(), RENAME_EXCHANGE) == 0)
        return removeOld(tmp);
    if (errno == ENOENT) return moveFolderIntoPlace(tmp, path, false, what);  // the old folder went meanwhile
    if (errno != EINVAL && errno != ENOSYS)
        throw IoError(path + ": cannot exchange the finished " + what + " with the old one (" +
                      std::strerror(errno) + ")");
    const std::string old = tmp + ".old";
    fs::rename(path, old, ec);
    if (ec) throw IoError(path + ": cannot move the existing " + what + " aside (" + ec.message() + ")");
    fs::rename(tmp, path, ec);
    if (ec) {
        std::error_code back;
        fs::rename(old, path, back);
        throw IoError(
            path + ": cannot rename the finished " + what + " into place (" + ec.message() + "); " +
            (back ? "the old " + what + " is at " + old : "the old " + what + " was kept"));
    }
    return removeOld(old);
}

}  // namespace brickcast
