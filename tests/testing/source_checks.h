// SPDX-License-Identifier: MIT
// What the source tests expect of a source read from the files of source_files.h and
// tiff_writer.h: the pattern, whole or in bands of rows, and errors and warnings in words.
#pragma once

#include "sources/slice_source.h"

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace brickcast::testing {

/// @p s is of @p d voxels and holds the pattern, read whole.
void expectPattern(SliceSource& s, Dims d);

/// Rows [y0, y1) of slices [z0, z0 + n) read by readRows hold the pattern.
void expectPatternRows(SliceSource& s, std::size_t z0, std::size_t n, std::size_t y0,
                       std::size_t y1);

/// @p s holds, as its slice z, page @p pages[z] of a file written by writeTiffPages (or image
/// pages[z] of writeOneDirectoryStack), read whole and in a band of rows where it reads rows.
void expectPages(SliceSource& s, Dims d, const std::vector<std::size_t>& pages);

/// What the Error @p f throws says, or "(no error)" where it throws none.
std::string errorOf(const std::function<void()>& f);

/// @p f throws an Error, in words holding @p text.
void expectError(const std::function<void()>& f, const std::string& text);

/// @p source warns once, in words holding @p text.
void expectOneWarning(const SliceSource& source, const std::string& text);

/// Opening TIFF @p file with @p planes fails, in words holding @p text.
void expectTiffRefused(const std::string& file, const VolumeChoice& planes,
                       const std::string& text);

}  // namespace brickcast::testing
