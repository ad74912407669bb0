// SPDX-License-Identifier: MIT
#include "app/convert_job.h"

#include "app/store_report.h"
#include "core/error.h"

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <utility>

namespace brickcast::app {

namespace {

/// printf into a string.
std::string format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string format(const char* fmt, ...)
{
    va_list args, again;
    va_start(args, fmt);
    va_copy(again, args);
    const int n = std::vsnprintf(nullptr, 0, fmt, args);
    va_end(args);
    std::string out(std::size_t(std::max(n, 0)) + 1, '\0');
    std::vsnprintf(out.data(), out.size(), fmt, again);
    va_end(again);
    out.resize(std::size_t(std::max(n, 0)));
    return out;
}

/// A source seen with another voxel spacing (--spacing); its spacing warnings are moot.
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
        std::vector<SourceWarning> w = inner->warnings();
        w.erase(
            std::remove_if(w.begin(), w.end(), [](const SourceWarning& x) { return x.spacing; }),
            w.end());
        return w;
    }
    void readSlab(std::size_t z0, std::size_t n, float* out) override
    {
        inner->readSlab(z0, n, out);
    }
    bool readsRows() const override { return inner->readsRows(); }
    void readRows(std::size_t z0, std::size_t n, std::size_t y0, std::size_t y1,
                  float* out) override
    {
        inner->readRows(z0, n, y0, y1, out);
    }
};

/// The name messages give option @p field.
std::string nameOf(const ConvertJobOptions& o, const std::string& field)
{
    return o.optionName ? o.optionName(field) : field;
}

/// The names of the given options that describe a raw file, and of those that choose a volume.
struct GivenOptions {
    std::vector<std::string> raw, grid, planes, seriesOrFrame;
};

GivenOptions givenOptions(const ConvertJobOptions& o)
{
    GivenOptions g;
    auto name = [&](const char* field) { return nameOf(o, field); };
    if (o.dims) g.raw.push_back(name("dims"));
    if (o.type) g.raw.push_back(name("type"));
    if (o.endian) g.raw.push_back(name("endian"));
    if (o.offset) g.raw.push_back(name("offset"));
    if (o.grid) g.grid.push_back(name("grid"));
    if (o.planes.series) g.planes.push_back(name("series")), g.seriesOrFrame.push_back(name("series"));
    if (o.planes.channel) g.planes.push_back(name("channel"));
    if (o.planes.frame) g.planes.push_back(name("frame")), g.seriesOrFrame.push_back(name("frame"));
    return g;
}

/// Refuses the options @p names names, which apply to @p what only. @throw ValueError.
void refuseUnused(const std::vector<std::string>& names, const std::string& what)
{
    if (names.empty()) return;
    std::string given;
    for (std::size_t k = 0; k < names.size(); ++k) given += (k ? ", " : "") + names[k];
    throw ValueError(given + ": " + (names.size() > 1 ? "apply" : "applies") + " to " + what);
}

/// The store options with the lossy bound and the memory budget checked and set.
ConvertOptions storeOptions(const ConvertJobOptions& o)
{
    ConvertOptions opt = o.store;
    if (opt.half && o.quantize)
        throw ValueError(nameOf(o, "half") + " and " + nameOf(o, "quantize") + " exclude each other");
    if (o.quantize) {
        opt.quantize = *o.quantize;
        if (!(opt.quantize > 0))
            throw ValueError(nameOf(o, "quantize") + ": expected an absolute error bound > 0, got " +
                             std::to_string(opt.quantize) + " (leave it out to store losslessly)");
    }
    if (o.memoryMiB) {
        const double mib = *o.memoryMiB;
        if (!(mib > 0) || !(mib < 1e12))
            throw ValueError(nameOf(o, "memory") + ": expected a positive number of MiB, got " +
                             std::to_string(mib));
        opt.memoryBudget = std::max<std::size_t>(1, std::size_t(mib * double(1 << 20)));
    }
    return opt;
}

/// A raw file: the layout comes from the options. @throw ValueError.
std::unique_ptr<SliceSource> openRaw(const ConvertJobOptions& o)
{
    if (!o.dims)
        throw ValueError(o.source +
                         ": a raw source needs " + nameOf(o, "dims") +
                         " X Y Z (or use a .nrrd/.nii/.tif/.vdb file)");
    RawSpec spec;
    spec.path = o.source;
    spec.dims = {(*o.dims)[0], (*o.dims)[1], (*o.dims)[2]};
    spec.type = parseRawType(o.type.value_or("u8"));
    const std::string endian = o.endian.value_or("little");
    if (endian != "little" && endian != "big")
        throw ValueError(nameOf(o, "endian") + ": expected little or big, got '" + endian + "'");
    spec.endian = endian == "big" ? Endian::Big : Endian::Little;
    spec.offset = o.offset.value_or(0);
    if (o.spacing) spec.spacing = *o.spacing;
    return openRawSource(spec);
}

/// A file or folder: its kind decides which options apply; a name no reader knows is raw.
std::unique_ptr<SliceSource> openFile(const ConvertJobOptions& o, const GivenOptions& given)
{
    const std::string& input = o.source;
    if (!std::filesystem::exists(input)) throw IoError(input + ": no such file or folder");
    // Before the source is opened (an OpenVDB grid is read whole at once).
    const SourceKind kind = sourceKind(input);
    if (kind != SourceKind::Raw)
        refuseUnused(given.raw, "raw files only; " + input + " is " + sourceKindText(kind) +
                                    ", which gives its own size, type and layout");
    if (kind != SourceKind::Vdb) refuseUnused(given.grid, ".vdb sources only");
    // Of a folder's slices, --channel chooses a sample of pixels of several (RGB).
    if (kind == SourceKind::TiffFolder)
        refuseUnused(given.seriesOrFrame,
                     "TIFF, NIfTI and NRRD files only; " + input + " is " + sourceKindText(kind) +
                         ", whose files are its slices (" + nameOf(o, "channel") +
                         " chooses a sample of slices of "
                         "several samples a pixel)");
    else if (!choosesVolumes(kind))
        refuseUnused(given.planes, std::string("TIFF, NIfTI and NRRD files only; ") + input +
                                       " is " + sourceKindText(kind));
    if (kind == SourceKind::Vdb && (!o.grid || o.grid->empty()))
        throw ValueError(input + ": an OpenVDB source needs " + nameOf(o, "grid") + " NAME");
    std::unique_ptr<SliceSource> source = openSourceFile(input, o.grid.value_or(""), o.planes);
    return source ? std::move(source) : openRaw(o);
}

/// The source the options name, with the spacing they give. @throw ValueError / IoError.
std::unique_ptr<SliceSource> openSource(const ConvertJobOptions& o)
{
    if (!o.generate.empty() == !o.source.empty())
        throw ValueError("give exactly one of a source file or " + nameOf(o, "generate"));
    const GivenOptions given = givenOptions(o);
    std::unique_ptr<SliceSource> source;
    if (!o.generate.empty()) {
        refuseUnused(given.raw, "raw files only, not to " + nameOf(o, "generate") +
                                    " (its text gives size and type)");
        refuseUnused(given.grid, ".vdb sources only");
        refuseUnused(given.planes, "TIFF, NIfTI and NRRD files only");
        try {
            source = openGeneratorSource(o.generate);
        } catch (const OptionError& e) {
            // "generate: SPEC: expected ..." as the caller names the option.
            throw ValueError(nameOf(o, e.field()) + " " + e.detail());
        }
    } else {
        source = openFile(o, given);
    }
    if (o.spacing) {
        for (double s : *o.spacing)
            if (!(s > 0)) throw ValueError(nameOf(o, "spacing") + ": expected 3 positive numbers");
        auto r = std::make_unique<Respaced>();
        r->inner = std::move(source);
        r->s = *o.spacing;
        source = std::move(r);
    }
    return source;
}

/// Refuses the store options a raw output would ignore: those given (half, quantize, memory) and
/// those set to other than their defaults. @throw ValueError.
void refuseStoreOptions(const ConvertJobOptions& o)
{
    const ConvertOptions defaults;
    std::vector<std::string> given;
    auto name = [&](const char* field) { given.push_back(nameOf(o, field)); };
    if (o.store.brickSize != defaults.brickSize) name("brick_size");
    if (o.store.apron != defaults.apron) name("apron");
    if (o.store.codec != defaults.codec) name("codec");
    if (o.store.half) name("half");
    if (o.quantize) name("quantize");
    if (o.store.bricksPerFile != defaults.bricksPerFile) name("bricks_per_file");
    if (o.memoryMiB) name("memory");
    if (!o.store.gpuCodecs.empty()) name("gpu_codec");
    refuseUnused(given, "brick stores only; " + o.output + " is a raw file");
}

/// What the conversion lost or left behind, one sentence each.
std::vector<std::string> conversionWarnings(const std::string& source, const ConversionLoss& loss,
                                            const std::string& leftover)
{
    std::vector<std::string> out;
    const std::uint64_t rounded = loss.inexactVoxels - loss.overflowVoxels;
    if (rounded > 0)
        out.push_back(format(
            "%llu %s of %s %s not exactly representable as f32 (32-bit integers beyond 2^24, or "
            "doubles) and rounded; the largest error is %g",
            (unsigned long long)rounded, rounded == 1 ? "voxel" : "voxels", source.c_str(),
            rounded == 1 ? "is" : "are", loss.maxError));
    const std::uint64_t overflow = loss.overflowVoxels;
    if (overflow > 0)
        out.push_back(
            format("%llu %s of %s %s beyond the range of f32 (|value| > 3.4e38, after the source's "
                   "scaling) and stored as +-Inf",
                   (unsigned long long)overflow, overflow == 1 ? "voxel" : "voxels", source.c_str(),
                   overflow == 1 ? "lies" : "lie"));
    if (!leftover.empty()) out.push_back(leftover);
    return out;
}

/// convertSummary of a raw output.
nlohmann::json rawSummary(const ConvertJobResult& result)
{
    const RawWriteReport& r = *result.raw;
    const nlohmann::json dims = {r.dims.x, r.dims.y, r.dims.z};
    const nlohmann::json spacing = {r.spacing[0], r.spacing[1], r.spacing[2]};
    return {{"raw", result.store},
            {"source", r.source},
            {"dims", dims},
            {"value_type", valueTypeName(r.type)},
            {"spacing", spacing},
            {"value_range", {r.valueMin, r.valueMax}},
            {"non_finite_voxels", r.nonFinite},
            {"bytes", r.bytes},
            {"seconds", r.seconds},
            {"inexact_voxels", r.loss.inexactVoxels},
            {"max_conversion_error", r.loss.maxError},
            {"overflow_voxels", r.loss.overflowVoxels},
            {"source_warnings", result.sourceWarnings},
            {"volume",
             {{"raw", result.store},
              {"dims", dims},
              {"type", valueTypeName(r.type)},
              {"spacing", spacing}}}};
}

}  // namespace

double ConvertJobResult::ratio() const
{
    return report.storeBytes ? double(report.sourceBytes) / double(report.storeBytes) : 0;
}

bool isRawOutput(const std::string& output)
{
    return std::filesystem::path(output).extension() == ".raw";
}

ConvertJobResult runConvertJob(const ConvertJobOptions& options)
{
    const bool raw = isRawOutput(options.output);
    if (raw) refuseStoreOptions(options);
    const ConvertOptions opt = storeOptions(options);
    std::unique_ptr<SliceSource> source = openSource(options);
    ConvertJobResult result;
    result.store = options.output;
    for (const SourceWarning& w : source->warnings()) {
        if (options.onSourceWarning) options.onSourceWarning(w);
        result.sourceWarnings.push_back(w.text);
    }
    if (raw) {
        std::error_code ec;
        if (!options.source.empty() &&
            std::filesystem::equivalent(options.source, options.output, ec))
            throw ValueError(options.output +
                             ": is the source itself (write the raw file elsewhere)");
        result.raw = writeRaw(*source, options.output, {opt.force, opt.progress});
        result.warnings = conversionWarnings(result.raw->source, result.raw->loss, {});
        return result;
    }
    result.report = convertToStore(*source, options.output, opt);
    result.warnings =
        conversionWarnings(result.report.info.source, result.report.loss, result.report.leftover);
    return result;
}

nlohmann::json convertSummary(const ConvertJobResult& result)
{
    if (result.raw) return rawSummary(result);
    const ConvertReport& rep = result.report;
    const StoreInfo& s = rep.info;
    nlohmann::json levels = nlohmann::json::array();
    for (std::size_t k = 0; k < s.levels.size(); ++k) {
        const LevelInfo& l = s.levels[k];
        levels.push_back({{"dims", {l.dims.x, l.dims.y, l.dims.z}},
                          {"bricks", l.brickCount()},
                          {"bands", rep.bands.at(k)}});
    }
    nlohmann::json gpu = nlohmann::json::array();
    for (const PayloadSetInfo& p : s.gpuCodecs) gpu.push_back(payloadSummary(p, s.edge()));
    return {{"store", result.store},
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
            {"ratio", result.ratio()},
            {"seconds", rep.seconds},
            {"source_copied", rep.sourceCopied},
            {"inexact_voxels", rep.loss.inexactVoxels},
            {"max_conversion_error", rep.loss.maxError},
            {"overflow_voxels", rep.loss.overflowVoxels},
            {"source_warnings", result.sourceWarnings},
            {"gpu_codecs", gpu},
            {"voxels_per_second",
             double(s.dims.x) * double(s.dims.y) * double(s.dims.z) / rep.seconds}};
}

}  // namespace brickcast::app
