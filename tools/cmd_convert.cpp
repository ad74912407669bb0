// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "tools/option_flags.h"
#include "app/convert_job.h"

#include "store/brick_store.h"

#include <algorithm>
#include <cstdio>

namespace brickcast::tools {

namespace {

/// The flags, and the options whose presence matters (the job refuses those a source ignores).
struct ConvertFlags {
    app::ConvertJobOptions job;
    std::string input, grid, type = "u8", endian = "little", codec = "blosc";
    std::vector<std::size_t> dims;
    std::vector<double> spacing;
    std::vector<std::string> gpuCodecs;
    std::size_t offset = 0;
    std::uint64_t series = 0, channel = 0, frame = 0;
    double quantize = 0, memoryMiB = 0;
    bool json = false, noProgress = false;
    CLI::Option *dimsOpt = nullptr, *typeOpt = nullptr, *endianOpt = nullptr, *offsetOpt = nullptr,
                *gridOpt = nullptr, *seriesOpt = nullptr, *channelOpt = nullptr,
                *frameOpt = nullptr, *quantizeOpt = nullptr, *memoryOpt = nullptr, *apronOpt = nullptr;
};

void addConvertFlags(CLI::App& app, ConvertFlags& f)
{
    ConvertOptions& opt = f.job.store;
    app.add_option("source", f.input,
                   "volume file: .raw (with --dims), .nrrd/.nhdr, .nii/.nii.gz, .tif/.tiff or a "
                   "folder of TIFF slices, .vdb (with --grid)");
    app.add_option(
        "--generate", f.job.generate,
        "a generator instead of a file: NAME[:N or :NxMxK][:u8|u16|f32], e.g. marschner-lobb:1024");
    app.add_option("-o,--output", f.job.output,
                   "the store to write (a folder); a name ending in .raw writes the voxels (level "
                   "0) as one raw file instead: x fastest, little endian, the source's type")
        ->required();
    f.dimsOpt = app.add_option("--dims", f.dims, "raw: voxels along x y z")
                    ->expected(3)
                    ->transform(wholeNumber(1));
    f.typeOpt = app.add_option("--type", f.type, "raw: u8, u16, i16 or f32")->capture_default_str();
    f.endianOpt = app.add_option("--endian", f.endian, "raw: little or big")->capture_default_str();
    f.offsetOpt = app.add_option("--offset", f.offset, "raw: header bytes to skip")
                      ->capture_default_str()
                      ->transform(wholeNumber());
    app.add_option("--spacing", f.spacing,
                   "voxel spacing x y z (default: the source's, else 1 1 1)")
        ->expected(3);
    f.gridOpt =
        app.add_option("--grid", f.grid, "vdb: name of the float or double grid to convert");
    f.seriesOpt =
        app.add_option("--series", f.series, "tiff: the OME-TIFF image (series) to convert, from 0")
            ->transform(wholeNumber());
    f.channelOpt =
        app.add_option("--channel", f.channel,
                       "tiff: the channel of an OME-TIFF or ImageJ hyperstack to convert, or "
                       "the sample of pixels of several (RGB); nifti: the vector component "
                       "(dim[5]); nrrd: the component of its vector, colour or list axis; "
                       "from 0")
            ->transform(wholeNumber());
    f.frameOpt = app.add_option("--frame", f.frame,
                                "tiff: the time point (frame) of an OME-TIFF or ImageJ "
                                "hyperstack to convert; nifti: the time point (dim[4]); "
                                "nrrd: the sample of its time axis; from 0")
                     ->transform(wholeNumber());
    app.add_option("--brick-size", opt.brickSize,
                   "voxels per brick edge, a power of two in [4, 256]")
        ->capture_default_str();
    f.apronOpt = app.add_option("--apron", opt.apron,
                                "apron voxels per side: 1 (trilinear) or 2 (gradients); 2 by default "
                                "with a zfp GPU codec, so a brick is whole 4^3 blocks")
                     ->capture_default_str();
    app.add_option("--codec", f.codec, "blosc, zip or none")->capture_default_str();
    app.add_flag(
        "--half", opt.half,
        "f32 only: store 16-bit floats (error <= 2^-11 |x|, or 2^-25 below 6.1e-5; values beyond "
        "65504 are refused)");
    f.quantizeOpt =
        app.add_option("--quantize", f.quantize,
                       "lossy: quantise with this absolute error bound (data units, > 0)");
    app.add_option("--bricks-per-file", opt.bricksPerFile, "bricks per OpenVDB file")
        ->capture_default_str();
    app.add_option("--gpu-codec", f.gpuCodecs,
                   "also store each brick's GPU payload in this codec: zfp:RATE (RATE bits a value, "
                   "1..32), q8 or q16; repeat for several")
        ->take_all();
    f.memoryOpt = app.add_option(
        "--memory", f.memoryMiB,
        "MiB for the slices being cut into bricks (default: a quarter of this machine's memory, at "
        "most 2048); a level whose slices need more is cut in bands of brick rows");
    app.add_flag("--force", opt.force, "replace an existing store");
    app.add_flag("--json", f.json, "print a JSON summary");
    app.add_flag("--no-progress", f.noProgress, "never show a progress display");
}

/// The job's options from the parsed flags: those not given stay unset.
app::ConvertJobOptions jobOptions(const ConvertFlags& f)
{
    app::ConvertJobOptions o = f.job;
    o.source = f.input;
    o.store.codec = parseCodec(f.codec);
    o.store.progress = !f.noProgress && !f.json;
    auto given = [](const CLI::Option* opt) { return opt->count() > 0; };
    if (given(f.quantizeOpt)) o.quantize = f.quantize;
    for (const std::string& c : f.gpuCodecs) o.store.gpuCodecs.push_back(GpuCodec::parse(c));
    // zfp codes 4^3 blocks: B + 2 * 2 fills them where B + 2 * 1 leaves a partial block a side.
    const bool zfp = std::any_of(o.store.gpuCodecs.begin(), o.store.gpuCodecs.end(),
                                 [](const GpuCodec& c) { return c.kind == GpuCodec::Kind::Zfp; });
    if (zfp && !given(f.apronOpt)) o.store.apron = 2;
    if (given(f.memoryOpt)) o.memoryMiB = f.memoryMiB;
    if (given(f.dimsOpt)) o.dims = {f.dims.at(0), f.dims.at(1), f.dims.at(2)};
    if (given(f.typeOpt)) o.type = f.type;
    if (given(f.endianOpt)) o.endian = f.endian;
    if (given(f.offsetOpt)) o.offset = f.offset;
    if (given(f.gridOpt)) o.grid = f.grid;
    if (given(f.seriesOpt)) o.planes.series = f.series;
    if (given(f.channelOpt)) o.planes.channel = f.channel;
    if (given(f.frameOpt)) o.planes.frame = f.frame;
    if (f.spacing.size() == 3) o.spacing = {f.spacing[0], f.spacing[1], f.spacing[2]};
    o.optionName = [](const std::string& field) {
        const std::string flag = flagFor("convert", field);
        return flag.empty() ? field : flag;
    };
    o.onSourceWarning = [](const SourceWarning& w) {
        std::fprintf(stderr, "brickcast convert: warning: %s\n", w.text.c_str());
    };
    return o;
}

void printConversion(const app::ConvertJobResult& r)
{
    if (r.raw) {
        const RawWriteReport& w = *r.raw;
        std::printf("%s -> %s\n%s %s, spacing %g %g %g, %.1f MB in %.2f s\n", w.source.c_str(),
                    r.store.c_str(), dimsText(w.dims).c_str(), valueTypeName(w.type), w.spacing[0],
                    w.spacing[1], w.spacing[2], w.bytes / 1e6, w.seconds);
        return;
    }
    const ConvertReport& rep = r.report;
    const StoreInfo& s = rep.info;
    std::printf(
        "%s -> %s\n%zu levels, %llu bricks (%llu constant) in %zu files\n%.1f MB -> %.1f MB (ratio "
        "%.2f) in %.2f s\n",
        s.source.c_str(), r.store.c_str(), s.levels.size(), (unsigned long long)s.bricks,
        (unsigned long long)s.constantBricks, s.files.size(), rep.sourceBytes / 1e6,
        rep.storeBytes / 1e6, r.ratio(), rep.seconds);
    if (rep.bands.at(0) > 1)
        std::printf("level 0 cut in %u bands of brick rows%s\n", unsigned(rep.bands[0]),
                    rep.sourceCopied ? " (the source was copied to a temporary file first)" : "");
}

}  // namespace

int runConvert(const std::vector<std::string>& args)
{
    CLI::App app{
        "Convert a volume into a bricked, compressed, multiresolution OpenVDB brick store "
        "(docs/brick-store.md), or into a raw file, streaming it in bounded memory.",
        "brickcast convert"};
    ConvertFlags flags;
    addConvertFlags(app, flags);
    if (int rc = parseArgs(app, args); rc >= 0) return rc;
    const app::ConvertJobResult result = app::runConvertJob(jobOptions(flags));
    for (const std::string& w : result.warnings)
        std::fprintf(stderr, "brickcast convert: warning: %s\n", w.c_str());
    if (flags.json)
        std::printf("%s\n", app::convertSummary(result).dump(2).c_str());
    else
        printConversion(result);
    return 0;
}

}  // namespace brickcast::tools
