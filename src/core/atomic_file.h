// SPDX-License-Identifier: MIT
// Outputs are written under a temporary name beside the target, flushed to the disk, and renamed
// over it only when complete, so an interrupted or failed write (or a power loss) never leaves a
// partial file under the real name.
#pragma once

#include <functional>
#include <string>

namespace brickcast {

/// Calls @p write with a temporary path in the target's folder, flushes it to the disk, renames
/// it to @p path and flushes the folder. On any exception the temporary file is removed and the
/// exception propagates. The new file keeps the mode (and, where it may, the owner) of the one it
/// replaces; as with any rename, other hard links keep the old contents. A symbolic link is
/// written through (the file it names is replaced; the link stays), and a device, FIFO or socket
/// (/dev/null, a pipe) is written in place, since there is no file to replace. @throw IoError
/// naming @p path when it is a folder, or the flush or the rename fails.
void writeAtomically(const std::string& path,
                     const std::function<void(const std::string& tmpPath)>& write);

/// Flushes a written file, or a folder's entries, to the disk (fsync), so that what is renamed
/// into place holds the bytes written. @throw IoError naming @p path when it cannot.
void syncToDisk(const std::string& path);

/// " (REASON)" for the errno @p err that a failed write left, or "" when it is 0. Streams keep no
/// error code of their own: set errno to 0 before writing through one, and pass what it holds
/// after the failure.
std::string writeFailureReason(int err);

/// Writes @p bytes to @p file (created or emptied). @throw IoError "@p failure (REASON)", with the
/// errno the failed write left, or "@p failure@p noReason" when it left none.
void writeBytes(const std::string& file, const std::string& bytes, const std::string& failure,
                const std::string& noReason = {});

/// The whole of file @p path. @throw IoError "PATH: cannot open file for reading" or "PATH: read
/// failed".
std::string readBytes(const std::string& path);

/// Writes @p text to @p path atomically. @throw IoError "PATH: cannot write[ WHAT]" when it cannot
/// be written (@p what names the kind of file, e.g. "the scene file").
void writeTextAtomically(const std::string& path, const std::string& text, const std::string& what = {});

/// Where a folder output (a store, a mesh folder) goes: its path without trailing slashes (the
/// temporary and the exchange need its own name), its parent folder, and whether one is there.
struct FolderTarget {
    std::string path, parent;
    bool replace = false;
};
/// Checks @p output before any work: an existing one is replaced only with @p force and only
/// when @p isKind says it is a @p kind; @p contents says what makes one ("a folder with ...").
/// @throw ValueError "PATH: already exists (pass --force to replace it)" or "PATH: exists and is
/// not a KIND (CONTENTS); --force replaces only KINDs"; IoError when the parent folder is missing.
FolderTarget checkFolderTarget(const std::string& output, bool force,
                               const std::function<bool(const std::string&)>& isKind,
                               const std::string& kind, const std::string& contents);
/// The empty temporary folder beside @p target (".NAME.tmp-PID"). @throw IoError naming it.
std::string makeTempFolder(const FolderTarget& target);

/// Puts the finished folder @p tmp (a store, a mesh folder) at @p path. One already there is
/// exchanged with it in one step, so that @p path names a complete folder at every moment, and is
/// removed only then. Where the filesystem cannot exchange, the old one is moved aside and moved
/// back if the new one cannot take its place. On failure @p tmp is left for the caller to remove.
/// Messages name the folder as @p what ("store").
/// @return empty, or where the replaced folder still lies and why it could not be removed.
/// @throw ValueError when @p path appeared meanwhile and @p replace is false; IoError.
std::string moveFolderIntoPlace(const std::string& tmp, const std::string& path, bool replace,
                                const std::string& what);

}  // namespace brickcast
