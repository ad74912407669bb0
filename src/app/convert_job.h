// SPDX-License-Identifier: MIT
// `brickcast convert`: a volume (a file, a folder of slices or a generator) into a brick store,
// or into a raw file (an output ending in .raw: level 0 only, for programs that read raw). The
// job opens the source its options name, refusing options that would be ignored for it (a
// user who gives a raw file's --type for a NRRD expects it to matter), replaces the source's
// spacing where asked, streams it into the store and reports what the conversion cost and lost.
#pragma once

#include "sources/raw_writer.h"
#include "sources/slice_source.h"
#include "store/brick_store.h"

#include <nlohmann/json.hpp>

#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace brickcast::app {

/// What to convert and how. The optional fields are the options that were given: an option a
/// source does not use is refused, naming it. Messages name an option by its field ("dims",
/// "grid", "channel", ...) or by what optionName makes of that (the command's flag).
struct ConvertJobOptions {
    std::string source;    ///< a volume file or folder; empty with generate
    std::string generate;  ///< a generator (openGeneratorSource) instead of a file
    std::string output;    ///< the store to write (a folder), or a raw file (isRawOutput)

    // Raw files only: their layout.
    std::optional<std::array<std::size_t, 3>> dims;  ///< voxels along x y z (required for raw)
    std::optional<std::string> type;                 ///< u8 (when absent), u16, i16 or f32
    std::optional<std::string> endian;               ///< little (when absent) or big
    std::optional<std::size_t> offset;               ///< header bytes to skip (0 when absent)

    std::optional<std::string> grid;  ///< .vdb only: the float or double grid
    VolumeChoice planes;              ///< TIFF, NIfTI and NRRD: series, channel and time point
    /// Voxel spacing x y z in place of the source's (each > 0).
    std::optional<std::array<double, 3>> spacing;

    /// Brick size, apron, codec, half, bricks per file, force and progress. Its quantize and
    /// memoryBudget are set from the two fields below. A raw output takes force and progress
    /// only, and refuses the others unless they keep their defaults.
    ConvertOptions store;
    std::optional<double> quantize;   ///< lossy: the absolute error bound (> 0)
    std::optional<double> memoryMiB;  ///< MiB for the slices being cut into bricks (> 0)

    /// How messages name option @p field (dims, type, endian, offset, grid, series, channel,
    /// frame, spacing, quantize, memory, generate); unset: the field's own name.
    std::function<std::string(const std::string& field)> optionName;

    /// Called with each of the source's warnings once it is open, before the conversion (which
    /// may take hours) starts.
    std::function<void(const SourceWarning&)> onSourceWarning;
};

struct ConvertJobResult {
    std::string store;                        ///< the store (or raw file) written
    ConvertReport report;                     ///< a store's report (empty for a raw output)
    std::optional<RawWriteReport> raw;        ///< set where the output is a raw file
    std::vector<std::string> sourceWarnings;  ///< what the source's header could not give
    /// What the conversion lost (voxels rounded or beyond f32) or left behind (a replaced store
    /// that could not be removed), one sentence each.
    std::vector<std::string> warnings;

    /// Dense source bytes over store bytes (0 for an empty store).
    double ratio() const;
};

/// Whether @p output names a raw file (it ends in .raw) rather than a store.
bool isRawOutput(const std::string& output);

/// Opens the source @p options name and converts it into a store, or a raw file.
/// @throw ValueError for options that are bad or do not apply to the source (naming the option);
/// IoError for a missing source; whatever opening the source and convertToStore throw.
ConvertJobResult runConvertJob(const ConvertJobOptions& options);

/// The summary `convert --json` prints: store, source, dims, value_type, value_range, levels
/// (dims, bricks, bands), bricks, constant_bricks, files, bytes, ratio, seconds, what was lost
/// and the source's warnings. For a raw file: raw, source, dims, value_type, spacing,
/// value_range, non_finite_voxels, bytes, seconds, what was lost, the source's warnings, and
/// volume: the scene volume that reads the file (docs/scenes.md).
nlohmann::json convertSummary(const ConvertJobResult& result);

}  // namespace brickcast::app
