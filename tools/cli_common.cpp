// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"

#include "core/error.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <limits>
#include <cstdio>

namespace brickcast::tools {

CLI::Validator wholeNumber(std::uint64_t min, std::uint64_t max)
{
    return CLI::Validator(
        [min, max](std::string& text) -> std::string {
            std::uint64_t v = 0;
            bool digits = !text.empty() && text.size() <= 20;
            for (char c : text) digits = digits && c >= '0' && c <= '9';
            if (digits) {
                errno = 0;
                v = std::strtoull(text.c_str(), nullptr, 10);
                digits = errno == 0;
            }
            if (digits && v >= min && v <= max) {
                text = std::to_string(v);  // CLI11 reads a leading 0 as octal: 010 would be 8
                return {};
            }
            std::string range = max < std::numeric_limits<std::uint64_t>::max()
                                    ? " from " + std::to_string(min) + " to " + std::to_string(max)
                                : min > 0 ? " of at least " + std::to_string(min)
                                          : std::string(" (0 or more)");
            return "expected a whole number" + range + ", got '" + text + "'";
        },
        min > 0 ? "INT>=" + std::to_string(min) : std::string("UINT"));
}

void addCommonFlags(CLI::App& app, CommonFlags& f)
{
    app.add_option(
        "-o,--output", f.outputs,
        "output image(s), .exr (float RGBA + samples, lookups) or .png (sRGB); repeatable");
    app.add_option("--gl", f.gl,
                   "OpenGL context: auto (EGL: a GPU's own device, else Mesa's surfaceless platform; then OSMesa), egl or osmesa")
        ->capture_default_str();
    app.add_option("--width", f.width, "override the scene's image width (1..16384)");
    app.add_option("--height", f.height, "override the scene's image height (1..16384)");
    app.add_flag("--cpu", f.cpu,
                 "render with the double-precision CPU reference instead of the GLSL kernel");
    app.add_flag(
        "--json", f.json,
        "print a JSON summary (image size, rays, samples, seconds per stage, GL renderer)");
    app.add_flag("--verbose", f.verbose, "print GL_VERSION and GL_RENDERER");
    app.add_option("--sampler", f.sampler,
                   "adaptive screen-space sampling: fem (the paper's estimator), levoy or uniform; default: every pixel");
    app.add_option("--tol", f.tol, "sampler: stop when the estimated relative error is below this; 0: pixel accuracy")
        ->capture_default_str();
    app.add_option("--m", f.m, "sampler: leaves refined per iteration")
        ->capture_default_str()
        ->transform(wholeNumber(1));
    app.add_option("--initial-cell", f.initialCell, "sampler: initial cell size in pixels (power of two); 0: from the image size")
        ->capture_default_str();
    app.add_option("--max-rays", f.maxRays, "sampler: ray budget; 0: none")
        ->capture_default_str()
        ->transform(wholeNumber());
    app.add_flag("--strict-data-bound", f.strictDataBound,
                 "sampler, lossy values, shading or an iso-surface: the data error bound also covers what the "
                 "value error does to gradients and iso crossings (a bound far above the typical error, "
                 "docs/error.md); default: the lit colour counts as emission");
    app.add_option("--every-iteration", f.everyIteration, "sampler: write each iteration's EXR and PNG into this folder");
    app.add_option("--quadtree", f.quadtree, "sampler: write a PNG of the final quadtree over the image");
    app.add_option("--gpu-budget", f.gpuBudget,
                   "brick stores: MiB of GPU memory for the brick pool")
        ->capture_default_str()
        ->transform(wholeNumber(0, kMaxMiB));
    app.add_option("--host-budget", f.hostBudget,
                   "brick stores: MiB of RAM for decompressed bricks")
        ->capture_default_str()
        ->transform(wholeNumber(0, kMaxMiB));
    app.add_flag("--tolerate-missing", f.tolerateMissing,
                 "brick stores: a brick that fails to read is reported and rendered as its minimum value, "
                 "marked in the EXR channel 'missing', instead of stopping the render");
    app.add_option("--preview", f.preview,
                   "brick stores: first write a preview (.exr/.png) from one pass where coarser resident levels "
                   "stand in for missing bricks; repeatable");
    app.add_option("--repeat", f.repeat,
                   "render N times and report each: brick stores with the same caches (1st cold, later warm); in core "
                   "(GLSL) with the same buffers (seconds.raycast_each)")
        ->capture_default_str();
    app.add_option("--bench-loader", f.benchLoader,
                   "brick stores: after rendering, read up to N of the loaded bricks again on one "
                   "thread and time raw decompression of the same stored bytes "
                   "(out_of_core.loader_bench)")
        ->transform(wholeNumber());
    app.add_option("--integrator", f.integrator, "override the scene's integrator: fixed or step-doubling");
    app.add_option("--integrator-tol", f.integratorTolerance,
                   "step-doubling tolerance (independent of --tol); implies --integrator step-doubling");
    app.add_option("--filter", f.filter,
                   "override the scene's reconstruction: auto (float volumes as texture; integer ones as texture with u8 held as 16-bit "
                   "texels where the driver weighs those in float, llvmpipe, else as exact), "
                   "texture (the texture unit filters texels as stored; 8-bit weights for u8 on llvmpipe) or exact "
                   "(float weights everywhere: in core and out of core agree to rounding)");
    app.add_option("--gpu-codec", f.gpuCodec,
                   "brick stores: override the scene's GPU codec: raw, zfp:RATE, q8 or q16 (the store's payloads "
                   "of it, decoded on the GPU; convert --gpu-codec writes them)");
    app.add_option("--gpu-decode", f.gpuDecode,
                   "brick stores with a GPU codec: cached (a decode pass fills float slots when rays need a "
                   "brick) or direct (no decoded tier: zfp, every lookup decodes the 4^3 blocks it reads; q8/q16, codes "
                   "as integer texels, each read decoded with its brick's min and step)");
    app.add_option("--gpu-decoded-share", f.gpuDecodedShare,
                   "brick stores decoded cached: the share of --gpu-budget for decoded (float) slots, in (0, 1); the "
                   "rest holds payloads (default 0.125; larger: fewer passes, fewer bricks on the GPU)");
    app.add_flag("--no-progress", f.noProgress, "never show a progress display");
    app.add_flag("--debug-gl", f.debugGl,
                 "create a KHR_debug context and report GL errors as they happen");
}

app::RenderOptions applyCommonFlags(const CommonFlags& f, Scene& scene)
{
    auto checkSize = [](int v, const char* name) {
        if (v < 1 || v > Scene::kMaxImageSize)
            throw ValueError(std::string(name) + ": expected an image size in [1, 16384], got " +
                             std::to_string(v));
    };
    if (f.width) checkSize(*f.width, "--width"), scene.width = *f.width;
    if (f.height) checkSize(*f.height, "--height"), scene.height = *f.height;
    IntegratorSettings& in = scene.settings.integrator;
    if (!f.integrator.empty()) {
        if (f.integrator != "fixed" && f.integrator != "step-doubling")
            throw ValueError("--integrator: expected fixed or step-doubling, got '" + f.integrator + "'");
        in.kind = f.integrator == "fixed" ? IntegratorKind::Fixed : IntegratorKind::StepDoubling;
    }
    if (f.integratorTolerance) {
        in.kind = IntegratorKind::StepDoubling;
        in.tolerance = *f.integratorTolerance;
    }
    in.validate();
    if (!f.filter.empty()) {
        try {
            scene.settings.filter = parseFilter(f.filter);
        } catch (const ValueError& e) {
            throw ValueError(std::string("--filter: ") + e.what());
        }
    }
    if (!f.gpuCodec.empty()) {
        try {
            scene.volume.gpuCodec = GpuCodec::parse(f.gpuCodec);
        } catch (const ValueError& e) {
            throw ValueError(std::string("--gpu-codec: ") + e.what());
        }
    }
    if (!f.gpuDecode.empty()) {
        try {
            scene.volume.gpuDecode = parseGpuDecode(f.gpuDecode);
        } catch (const ValueError& e) {
            throw ValueError(std::string("--gpu-decode: ") + e.what());
        }
    }
    if (f.gpuDecodedShare) {
        if (!(*f.gpuDecodedShare > 0 && *f.gpuDecodedShare < 1))
            throw ValueError("--gpu-decoded-share: " + std::to_string(*f.gpuDecodedShare) +
                             " is not a share of the GPU budget in (0, 1), e.g. 0.5");
        scene.volume.gpuDecodedShare = *f.gpuDecodedShare;
    }
    app::RenderOptions o;
    if (!f.sampler.empty()) {
        SamplerOptions so;
        so.estimator = parseEstimator(f.sampler);
        so.tolerance = f.tol;
        so.m = f.m;
        so.initialCell = f.initialCell;
        so.maxRays = f.maxRays;
        so.validate();
        o.sampler = so;
        o.everyIteration = f.everyIteration;
        o.quadtree = f.quadtree;
        if (!o.quadtree.empty()) app::checkOutputNames({o.quadtree});
        scene.settings.strictDataBound = f.strictDataBound;
    } else if (!f.everyIteration.empty() || !f.quadtree.empty() || f.strictDataBound) {
        throw ValueError("--every-iteration, --quadtree and --strict-data-bound need --sampler fem, levoy or uniform");
    }
    o.outputs = f.outputs;
    o.gpuBudgetMiB = f.gpuBudget;
    o.hostBudgetMiB = f.hostBudget;
    o.tolerateMissing = f.tolerateMissing;
    o.preview = f.preview;
    app::checkOutputNames(o.preview);
    if (f.repeat < 1 || f.repeat > 1000) throw ValueError("--repeat: expected 1..1000, got " + std::to_string(f.repeat));
    o.repeat = f.repeat;
    o.benchLoader = f.benchLoader;
    if (scene.volume.kind != VolumeSource::Kind::Store && (f.tolerateMissing || !f.preview.empty() || f.benchLoader))
        throw ValueError("--tolerate-missing, --preview and --bench-loader apply to brick stores; the scene's volume is not one");
    if (f.cpu && f.repeat != 1) throw ValueError("--repeat: renders with the GLSL kernel; not with --cpu");
    if (o.sampler && (!f.preview.empty() || f.repeat != 1))
        throw ValueError("--preview and --repeat render every pixel; they do not combine with --sampler");
    o.gl = gl::parseContextKind(f.gl);
    o.cpu = f.cpu;
    o.verbose = f.verbose;
    o.progress = !f.noProgress && !f.json;
    o.debugGl = f.debugGl;
    app::checkOutputNames(o.outputs);
    return o;
}

int parseArgs(CLI::App& app, const std::vector<std::string>& args)
{
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    try {
        app.parse(reversed);
    } catch (const CLI::Success& e) {  // --help: CLI11 prints it
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        // One line with the command's prefix and exit code 1, as for any other bad input
        // (CLI11's own exit prints two lines and returns its error number, 100 and up).
        throw ValueError(std::string(e.what()) + " (--help lists the options)");
    }
    return -1;
}

namespace {
/// The one-paragraph human summary of a render job's @p summary, to stdout.
void printSummary(const nlohmann::json& s)
{
    if (s.contains("sampler")) {
        const auto& sm = s["sampler"];
        std::printf("%dx%d %s, sampler %s (initial cell %d, m %llu, tol %g): %llu rays for %llu pixels, eta_rel %.3g (%s)\n",
                    s["image"]["width"].get<int>(), s["image"]["height"].get<int>(), s["renderer"].get<std::string>().c_str(),
                    sm["method"].get<std::string>().c_str(), sm["initial_cell"].get<int>(),
                    sm["m"].get<unsigned long long>(), sm["tolerance"].get<double>(), s["rays"].get<unsigned long long>(),
                    s["pixels"].get<unsigned long long>(), s["eta_rel"].get<double>(), sm["stop_reason"].get<std::string>().c_str());
        std::printf("%zu iterations, samples %llu, ray casting %.3f s, sampler overhead %.3f s (%.1f %%)\n",
                    sm["iterations"].size(), s["samples"].get<unsigned long long>(), s["seconds"]["raycast"].get<double>(),
                    s["seconds"]["sampler_overhead"].get<double>(), 100 * s["overhead_fraction"].get<double>());
        for (const auto& o : s["outputs"]) std::printf("wrote %s\n", o.get<std::string>().c_str());
        return;
    }
    const auto& sec = s["seconds"];
    std::printf("%dx%d %s, %s, %s\n", s["image"]["width"].get<int>(),
                s["image"]["height"].get<int>(), s["renderer"].get<std::string>().c_str(),
                s["volume"]["source"].get<std::string>().c_str(),
                s["integrator"].get<std::string>().c_str());
    if (!s["gl"].is_null()) std::printf("GL: %s\n", s["gl"]["renderer"].get<std::string>().c_str());
    std::printf(
        "rays %llu, samples %llu (%.1f per ray), lookups %llu\n",
        s["rays"].get<unsigned long long>(), s["samples"].get<unsigned long long>(),
        s["rays"].get<double>() > 0 ? s["samples"].get<double>() / s["rays"].get<double>() : 0.0,
        s["lookups"].get<unsigned long long>());
    if (s.contains("out_of_core") && !s["out_of_core"].is_null()) {
        const auto& o = s["out_of_core"];
        std::printf("out of core: %llu bricks loaded (%.1f MB decompressed), %llu evicted, %llu passes, %s\n",
                    o["bricks_loaded"].get<unsigned long long>(), o["bytes_decompressed"].get<double>() / 1e6,
                    o["bricks_evicted"].get<unsigned long long>(), o["passes"].get<unsigned long long>(),
                    s["complete"].get<bool>() ? "complete" : "INCOMPLETE (see the EXR channel 'missing')");
    }
    std::printf("ray casting %.3f s (%.1f M samples/s), total %.3f s\n",
                sec["raycast"].get<double>(), s["samples_per_second"].get<double>() / 1e6,
                sec["total"].get<double>());
    for (const auto& o : s["outputs"]) std::printf("wrote %s\n", o.get<std::string>().c_str());
}
}  // namespace

int renderAndReport(const Scene& scene, const app::RenderOptions& options, bool json)
{
    app::RenderReport report = app::renderScene(scene, options);
    if (json)
        std::printf("%s\n", report.summary.dump(2).c_str());
    else
        printSummary(report.summary);
    return 0;
}

}  // namespace brickcast::tools
