// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"
#include "tools/commands.h"

#include "store/brick_store.h"
#include "core/error.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

namespace brickcast::tools {

int runConvert(const std::vector<std::string>& args)
{
    CLI::App app{"Convert a volume into a bricked, compressed, multiresolution OpenVDB brick store "
                 "(docs/brick-store.md), streaming it in bounded memory.",
                 "brickcast convert"};
    std::string input, output, generate, grid, type = "u8", endian = "little", codec = "blosc";
    std::vector<std::size_t> dims;
    std::vector<double> spacing;
    std::size_t offset = 0;
    bool json = false, noProgress = false;
    ConvertOptions opt;
    app.add_option("source", input,
                   "volume file: .raw (with --dims), .nrrd/.nhdr, .nii/.nii.gz, .tif/.tiff or a folder of TIFF slices, .vdb (with --grid)");
    app.add_option("--generate", generate, "a generator instead of a file: NAME[:N or :NxMxK][:u8|u16|f32], e.g. marschner-lobb:1024");
    app.add_option("-o,--output", output, "the store to write (a folder)")->required();
    auto* dimsOpt = app.add_option("--dims", dims, "raw: voxels along x y z")
                        ->expected(3)
                        ->transform(wholeNumber(1));
    auto* typeOpt =
        app.add_option("--type", type, "raw: u8, u16, i16 or f32")->capture_default_str();
    auto* endianOpt =
        app.add_option("--endian", endian, "raw: little or big")->capture_default_str();
    auto* offsetOpt = app.add_option("--offset", offset, "raw: header bytes to skip")
                          ->capture_default_str()
                          ->transform(wholeNumber());
    app.add_option("--spacing", spacing, "voxel spacing x y z (default: the source's, else 1 1 1)")->expected(3);
    auto* gridOpt =
        app.add_option("--grid", grid, "vdb: name of the float or double grid to convert");
    std::uint64_t series = 0, channel = 0, frame = 0;
    auto* seriesOpt =
        app.add_option("--series", series, "tiff: the OME-TIFF image (series) to convert, from 0")
            ->transform(wholeNumber());
    auto* channelOpt =
        app.add_option("--channel", channel,
                       "tiff: the channel of an OME-TIFF or ImageJ hyperstack to convert, or "
                       "the sample of pixels of several (RGB); nifti: the vector component "
                       "(dim[5]); nrrd: the component of its vector, colour or list axis; "
                       "from 0")
            ->transform(wholeNumber());
    auto* frameOpt = app.add_option("--frame", frame,
                                    "tiff: the time point (frame) of an OME-TIFF or ImageJ "
                                    "hyperstack to convert; nifti: the time point (dim[4]); "
                                    "nrrd: the sample of its time axis; from 0")
                         ->transform(wholeNumber());
    app.add_option("--brick-size", opt.brickSize, "voxels per brick edge, a power of two in [4, 256]")->capture_default_str();
    app.add_option("--apron", opt.apron, "apron voxels per side: 1 (trilinear) or 2 (gradients)")->capture_default_str();
    app.add_option("--codec", codec, "blosc, zip or none")->capture_default_str();
    app.add_flag(
        "--half", opt.half,
        "f32 only: store 16-bit floats (error <= 2^-11 |x|, or 2^-25 below 6.1e-5; values beyond "
        "65504 are refused)");
    auto* quantize =
        app.add_option("--quantize", opt.quantize,
                       "lossy: quantise with this absolute error bound (data units, > 0)");
    app.add_option("--bricks-per-file", opt.bricksPerFile, "bricks per OpenVDB file")->capture_default_str();
    double memoryMiB = 0;
    auto* memory = app.add_option(
        "--memory", memoryMiB,
        "MiB for the slices being cut into bricks (default: a quarter of this machine's memory, at "
        "most 2048); a level whose slices need more is cut in bands of brick rows");
    app.add_flag("--force", opt.force, "replace an existing store");
    app.add_flag("--json", json, "print a JSON summary");
    app.add_flag("--no-progress", noProgress, "never show a progress display");
    if (int rc = parseArgs(app, args); rc >= 0) return rc;
    opt.codec = parseCodec(codec);
    if (quantize->count() > 0 && !(opt.quantize > 0))
        throw ValueError("--quantize: expected an absolute error bound > 0, got " +
                         std::to_string(opt.quantize) + " (leave it out to store losslessly)");
    opt.progress = !noProgress && !json;
    if (memory->count() > 0) {
        if (!(memoryMiB > 0) || !(memoryMiB < 1e12))
            throw ValueError("--memory: expected a positive number of MiB, got " +
                             std::to_string(memoryMiB));
        opt.memoryBudget = std::max<std::size_t>(1, std::size_t(memoryMiB * double(1 << 20)));
    }

    std::unique_ptr<SliceSource> source;
    if (!generate.empty() == !input.empty()) throw ValueError("give exactly one of a source file or --generate");
    // Options that describe a raw file (or name a VDB grid) are refused where they would be
    // ignored: a user who gives --type f32 for a NRRD of shorts expects them to matter.
    auto refuseUnused = [&](std::initializer_list<CLI::Option*> options, const std::string& what) {
        std::string given;
        int n = 0;
        for (CLI::Option* o : options)
            if (o->count() > 0) given += (n++ ? ", " : "") + o->get_name();
        if (n > 0) throw ValueError(given + ": " + (n > 1 ? "apply" : "applies") + " to " + what);
    };
    const auto rawOptions = {dimsOpt, typeOpt, endianOpt, offsetOpt};
    const auto planeOptions = {seriesOpt, channelOpt, frameOpt};
    VolumeChoice planes;
    if (seriesOpt->count() > 0) planes.series = series;
    if (channelOpt->count() > 0) planes.channel = channel;
    if (frameOpt->count() > 0) planes.frame = frame;
    if (!generate.empty()) {
        refuseUnused(rawOptions,
                     "raw files only, not to --generate (its text gives size and type)");
        refuseUnused({gridOpt}, ".vdb sources only");
        refuseUnused(planeOptions, "TIFF, NIfTI and NRRD files only");
        source = openGeneratorSource(generate);
    } else {
        if (!std::filesystem::exists(input)) throw IoError(input + ": no such file or folder");
        // Before the source is opened (an OpenVDB grid is read whole at once).
        const SourceKind kind = sourceKind(input);
        if (kind != SourceKind::Raw)
            refuseUnused(rawOptions, "raw files only; " + input + " is " + sourceKindText(kind) +
                                         ", which gives its own size, type and layout");
        if (kind != SourceKind::Vdb) refuseUnused({gridOpt}, ".vdb sources only");
        // Of a folder's slices, --channel chooses a sample of pixels of several (RGB).
        if (kind == SourceKind::TiffFolder)
            refuseUnused({seriesOpt, frameOpt},
                         "TIFF, NIfTI and NRRD files only; " + input + " is " +
                             sourceKindText(kind) +
                             ", whose files are its slices (--channel chooses a sample of "
                             "slices of several samples a pixel)");
        else if (!choosesVolumes(kind))
            refuseUnused(planeOptions, std::string("TIFF, NIfTI and NRRD files only; ") + input +
                                           " is " + sourceKindText(kind));
        source = openSourceFile(input, grid, planes);
        if (!source) {
            if (dims.size() != 3) throw ValueError(input + ": a raw source needs --dims X Y Z (or use a .nrrd/.nii/.tif/.vdb file)");
            RawSpec spec;
            spec.path = input;
            spec.dims = {dims[0], dims[1], dims[2]};
            spec.type = parseRawType(type);
            if (endian != "little" && endian != "big") throw ValueError("--endian: expected little or big, got '" + endian + "'");
            spec.endian = endian == "big" ? Endian::Big : Endian::Little;
            spec.offset = offset;
            if (spacing.size() == 3) spec.spacing = {spacing[0], spacing[1], spacing[2]};
            source = openRawSource(spec);
        }
    }
    struct Respaced final : SliceSource {
        std::unique_ptr<SliceSource> inner;
        std::array<double, 3> s;
        Dims dims() const override { return inner->dims(); }
        ValueType type() const override { return inner->type(); }
        std::array<double, 3> spacing() const override { return s; }
        Orientation orientation() const override { return inner->orientation(); }
        std::string description() const override { return inner->description(); }
        ConversionLoss loss() const override { return inner->loss(); }
        std::vector<SourceWarning> warnings() const override
        {
            std::vector<SourceWarning> w = inner->warnings();  // those of the spacing are moot
            w.erase(std::remove_if(w.begin(), w.end(),
                                   [](const SourceWarning& x) { return x.spacing; }),
                    w.end());
            return w;
        }
        void readSlab(std::size_t z0, std::size_t n, float* out) override { inner->readSlab(z0, n, out); }
        bool readsRows() const override { return inner->readsRows(); }
        void readRows(std::size_t z0, std::size_t n, std::size_t y0, std::size_t y1,
                      float* out) override
        {
            inner->readRows(z0, n, y0, y1, out);
        }
    };
    if (spacing.size() == 3) {
        for (double s : spacing)
            if (!(s > 0)) throw ValueError("--spacing: expected 3 positive numbers");
        auto r = std::make_unique<Respaced>();
        r->inner = std::move(source);
        r->s = {spacing[0], spacing[1], spacing[2]};
        source = std::move(r);
    }

    // Before the conversion, which may take hours: what the source's header could not give.
    nlohmann::json sourceWarnings = nlohmann::json::array();
    for (const SourceWarning& w : source->warnings()) {
        std::fprintf(stderr, "brickcast convert: warning: %s\n", w.text.c_str());
        sourceWarnings.push_back(w.text);
    }
    ConvertReport rep = convertToStore(*source, output, opt);
    const StoreInfo& s = rep.info;
    const std::uint64_t rounded = rep.loss.inexactVoxels - rep.loss.overflowVoxels;
    if (rounded > 0)
        std::fprintf(stderr,
                     "brickcast convert: warning: %llu %s of %s %s not exactly representable as "
                     "f32 (32-bit integers beyond 2^24, or doubles) and rounded; the largest error "
                     "is %g\n",
                     (unsigned long long)rounded, rounded == 1 ? "voxel" : "voxels",
                     s.source.c_str(), rounded == 1 ? "is" : "are", rep.loss.maxError);
    if (rep.loss.overflowVoxels > 0)
        std::fprintf(
            stderr,
            "brickcast convert: warning: %llu %s of %s %s beyond the range of f32 (|value| "
            "> 3.4e38, after the source's scaling) and stored as +-Inf\n",
            (unsigned long long)rep.loss.overflowVoxels,
            rep.loss.overflowVoxels == 1 ? "voxel" : "voxels", s.source.c_str(),
            rep.loss.overflowVoxels == 1 ? "lies" : "lie");
    if (!rep.leftover.empty())
        std::fprintf(stderr, "brickcast convert: warning: %s\n", rep.leftover.c_str());
    double ratio = rep.storeBytes ? double(rep.sourceBytes) / double(rep.storeBytes) : 0;
    if (json) {
        nlohmann::json levels = nlohmann::json::array();
        for (std::size_t k = 0; k < s.levels.size(); ++k) {
            const LevelInfo& l = s.levels[k];
            levels.push_back({{"dims", {l.dims.x, l.dims.y, l.dims.z}},
                              {"bricks", l.brickCount()},
                              {"bands", rep.bands.at(k)}});
        }
        nlohmann::json j = {{"store", output},
                            {"source", s.source},
                            {"dims", {s.dims.x, s.dims.y, s.dims.z}},
                            {"value_type", valueTypeName(s.type)},
                            {"value_range", {s.valueMin, s.valueMax}},
                            {"levels", levels},
                            {"bricks", s.bricks},
                            {"constant_bricks", s.constantBricks},
                            {"files", s.files.size()},
                            {"source_bytes", rep.sourceBytes},
                            {"store_bytes", rep.storeBytes},
                            {"ratio", ratio},
                            {"seconds", rep.seconds},
                            {"source_copied", rep.sourceCopied},
                            {"inexact_voxels", rep.loss.inexactVoxels},
                            {"max_conversion_error", rep.loss.maxError},
                            {"overflow_voxels", rep.loss.overflowVoxels},
                            {"source_warnings", sourceWarnings},
                            {"voxels_per_second",
                             double(s.dims.x) * double(s.dims.y) * double(s.dims.z) / rep.seconds}};
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("%s -> %s\n%zu levels, %llu bricks (%llu constant) in %zu files\n%.1f MB -> %.1f MB (ratio %.2f) in %.2f s\n",
                    s.source.c_str(), output.c_str(), s.levels.size(), (unsigned long long)s.bricks,
                    (unsigned long long)s.constantBricks, s.files.size(), rep.sourceBytes / 1e6, rep.storeBytes / 1e6, ratio,
                    rep.seconds);
        if (rep.bands.at(0) > 1)
            std::printf(
                "level 0 cut in %u bands of brick rows%s\n", unsigned(rep.bands[0]),
                rep.sourceCopied ? " (the source was copied to a temporary file first)" : "");
    }
    return 0;
}

}  // namespace brickcast::tools
