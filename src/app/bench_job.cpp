// SPDX-License-Identifier: MIT
// The harness's runs: for every scene of the suite, its store and reference (bench_references),
// then every run the suite asks for (bench_suite), one row per sampler iteration, with the
// reconstructions at equal ray counts side by side; then the step-doubling sweep; then the
// tables and plots (bench_tables).
#include "app/bench_job.h"

#include "app/bench_references.h"
#include "app/bench_suite.h"
#include "app/bench_tables.h"
#include "app/progressive_render.h"
#include "app/render_job.h"
#include "store/brick_store.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/stopwatch.h"
#include "gl/context.h"
#include "image/image_io.h"
#include "scene/scene.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <utility>

namespace brickcast::app {

namespace fs = std::filesystem;

namespace {

using namespace bench;

/// An error map for the side-by-side figure: |u - u_ref| (RGB norm) over 10 % of the reference's
/// peak, on a black - red - yellow - white ramp.
Image errorMap(const Image& u, const Image& ref)
{
    Image e(u.width(), u.height());
    double peak = 0;
    for (const char* c : {"R", "G", "B"})
        for (float v : ref.channel(c)) peak = std::max(peak, double(v));
    const double scale = peak > 0 ? 1.0 / (0.1 * peak) : 1.0;
    auto& r = e.channel("R");
    auto& g = e.channel("G");
    auto& b = e.channel("B");
    auto& a = e.channel("A");
    for (std::size_t i = 0; i < u.pixelCount(); ++i) {
        double d2 = 0;
        for (const char* c : {"R", "G", "B"}) {
            double d = double(u.channel(c)[i]) - double(ref.channel(c)[i]);
            d2 += d * d;
        }
        const double t = std::min(1.0, std::sqrt(d2) * scale) * 3.0;
        r[i] = float(std::min(1.0, t));
        g[i] = float(std::clamp(t - 1.0, 0.0, 1.0));
        b[i] = float(std::clamp(t - 2.0, 0.0, 1.0));
        a[i] = 1.0f;
    }
    return e;
}

/// One scene of the suite, ready to run: the scene at the entry's size (on its store), its
/// reference, and the side-by-side images its runs save.
struct SceneRun {
    SceneRun(const SceneEntry& e, Scene s) : entry(e), scene(std::move(s)) {}
    const SceneEntry& entry;
    Scene scene;
    std::string codec = "in core";
    Image reference;
    nlohmann::json referenceInfo;
    /// fem's rays at eta_true <= 1e-2: the reconstructions compared side by side.
    std::size_t equalRays = 0;
    nlohmann::json sideBySide = nlohmann::json::array();
};

constexpr double kEqualTarget = 1e-2;

/// The entry's scene, store and reference; the reference is also written as a PNG.
SceneRun prepareScene(const Suite& suite, const SceneEntry& entry, const BenchOptions& opt)
{
    SceneRun run(entry, Scene::load(entry.sceneFile));
    Scene& scene = run.scene;
    scene.width = entry.width;
    scene.height = entry.height;
    if (entry.store) {
        scene.volume.kind = VolumeSource::Kind::Store;
        scene.volume.store = ensureStore(*entry.store, opt.cache, opt.refresh, opt.progress);
        run.codec = entry.store->codec;
    } else if (scene.volume.kind == VolumeSource::Kind::Store) {
        run.codec = codecName(BrickStore::open(scene.volume.store)->info().codec);
    }
    run.reference = ensureReference(scene, slug(entry.name), suite.referenceStep, opt.cache,
                                    opt.refresh, opt.progress, run.referenceInfo);
    writePng(run.reference,
             (fs::path(opt.out) / "images" / (slug(entry.name) + "_reference.png")).string());
    return run;
}

/// @p scene under the run's integrator; @p label receives how it integrates.
Scene withIntegrator(const Scene& scene, const IntegratorEntry& ie, std::string& label)
{
    Scene sc = scene;
    IntegratorSettings& in = sc.settings.integrator;
    if (ie.kind) in.kind = *ie.kind;
    if (ie.step) in.step = *ie.step;
    if (ie.tolerance) in.tolerance = *ie.tolerance;
    if (ie.hMin) in.hMin = *ie.hMin;
    if (ie.hMax) in.hMax = *ie.hMax;
    in.validate();
    label = in.kind == IntegratorKind::Fixed ? "fixed step " + fmt(in.step)
                                             : "step-doubling tol " + fmt(in.tolerance);
    return sc;
}

SamplerOptions samplerOptions(const Suite& suite, const RunConfig& cfg, const Scene& scene)
{
    const std::size_t pixels = std::size_t(scene.width) * std::size_t(scene.height);
    SamplerOptions so;
    so.estimator = cfg.estimator;
    so.m = cfg.m;
    so.initialCell = cfg.initialCell;
    so.tolerance = 0;  // the harness stops on the true error; the sampler runs to pixel accuracy
    so.maxRays = std::uint64_t(std::ceil(suite.maxRaysPerPixel * double(pixels)));
    so.validate();
    return so;
}

/// Seconds a run spent in each stage so far.
struct StageSeconds {
    double raycast = 0, estimate = 0, mark = 0;
    double compile = 0;  ///< the kernel's compilation before the run, not in the others
};

/// The row of one iteration (the columns of rows.csv).
nlohmann::json iterationRow(const Suite& suite, const SceneRun& run, const RunConfig& cfg,
                            const std::string& integrator, const ProgressiveRender& pr,
                            const IterationStats& st, const StageSeconds& t, double trueEta)
{
    const SceneEntry& entry = run.entry;
    const nlohmann::json none = nullptr;
    nlohmann::json r = {{"suite", suite.name},
                        {"scene", entry.name},
                        {"config", cfg.label},
                        {"method", estimatorName(cfg.estimator)},
                        {"m", cfg.estimator == Estimator::Uniform ? none : nlohmann::json(cfg.m)},
                        {"initial_cell", pr.sampler().initialCell()},
                        {"integrator", integrator},
                        {"codec", run.codec},
                        {"gpu_codec", cfg.gpu->codec.name()},
                        {"gpu_decode", cfg.gpu->codec.raw() ? none : nlohmann::json(gpuDecodeName(cfg.gpu->decode))},
                        {"gpu_budget_mib", entry.store ? nlohmann::json(entry.gpuMiB) : none},
                        {"host_budget_mib", entry.store ? nlohmann::json(entry.hostMiB) : none},
                        {"width", run.scene.width},
                        {"height", run.scene.height},
                        {"iteration", st.iteration},
                        {"rays", st.rays},
                        {"samples", st.samples},
                        {"seconds_raycast", t.raycast},
                        {"seconds_estimate", t.estimate},
                        {"seconds_mark", t.mark},
                        {"seconds", t.raycast + t.estimate + t.mark},
                        {"seconds_compile", t.compile},
                        {"eta_est", st.etaRel},
                        {"eta_screen", st.relative(st.etaScreen)},
                        {"eta_ray", st.relative(st.etaRay)},
                        {"eta_data", st.relative(st.etaData)},
                        {"stop_reason", st.stopReason},
                        {"eta_true", trueEta},
                        {"effectivity", trueEta > 0 ? nlohmann::json(st.etaRel / trueEta) : none}};
    if (const BrickedRaycaster* br = pr.outOfCore()) {
        r["bricks_loaded"] = br->stats().bricksLoaded;
        r["bricks_decompressed"] = br->stats().hostMisses;
        r["bytes_decompressed"] = br->stats().bytesDecompressed;
        // Decoding on the GPU: bricks decoded into the decoded tier (cached), 4^3 blocks decoded
        // by the ray caster (direct), and the compressed bytes uploaded for them.
        r["bricks_decoded_gpu"] = br->stats().bricksDecoded;
        r["blocks_decoded"] = br->stats().blocksDecoded;
        r["compressed_bytes_uploaded"] = br->stats().compressedBytesUploaded;
    } else {
        r["bricks_loaded"] = r["bricks_decompressed"] = r["bytes_decompressed"] = 0;
        r["bricks_decoded_gpu"] = r["blocks_decoded"] = r["compressed_bytes_uploaded"] = 0;
    }
    return r;
}

/// Writes the reconstruction of one run at (about) fem's ray count for 1e-2 and its error map.
void saveEqualRays(SceneRun& run, const RunConfig& cfg, const Image& recon,
                   const IterationStats& st, double trueEta, const std::string& out)
{
    const std::string base = slug(run.entry.name) + "_" + slug(cfg.label);
    writePng(recon, (fs::path(out) / "images" / (base + "_equal_rays.png")).string());
    writePng(errorMap(recon, run.reference),
             (fs::path(out) / "images" / (base + "_equal_rays_error.png")).string());
    run.sideBySide.push_back({{"config", cfg.label},
                              {"rays", st.rays},
                              {"eta_true", trueEta},
                              {"image", "images/" + base + "_equal_rays.png"},
                              {"error", "images/" + base + "_equal_rays_error.png"}});
}

/// One run: sampler iterations until the smallest target, pixel accuracy, the ray budget or
/// convergence, a row each.
void runConfig(const Suite& suite, SceneRun& run, const RunConfig& cfg, const BenchOptions& opt,
               std::vector<nlohmann::json>& rows)
{
    std::string integrator;
    Scene sc = withIntegrator(run.scene, *cfg.integrator, integrator);
    sc.settings.strictDataBound = suite.strictDataBound;
    sc.volume.gpuCodec = cfg.gpu->codec;
    sc.volume.gpuDecode = cfg.gpu->decode;
    OutOfCoreOptions budgets;
    budgets.gpuBudgetBytes = std::size_t(run.entry.gpuMiB * double(1 << 20));
    budgets.hostBudgetBytes = std::size_t(run.entry.hostMiB * double(1 << 20));
    ProgressiveRender pr(samplerOptions(suite, cfg, sc), false, budgets);
    pr.begin(sc, sc.camera);
    StageSeconds t;
    // llvmpipe compiles a kernel at its first dispatch (about 20 s for the direct zfp variant,
    // then served from Mesa's shader cache): done here, so no method's seconds hold it.
    t.compile = pr.compileKernels();
    bool savedEqual = false;
    while (!pr.done()) {
        checkInterrupt();
        IterationStats st = pr.step();
        t.raycast += st.raycastSeconds;
        t.estimate += st.estimateSeconds;
        t.mark += st.markSeconds;
        Image recon = samplerImage(pr.sampler());
        const double trueEta = imageError(recon, run.reference).etaRel;
        rows.push_back(iterationRow(suite, run, cfg, integrator, pr, st, t, trueEta));
        if (opt.progress)
            std::fprintf(stderr,
                         "bench: %s / %s: iteration %d, %llu rays, eta_true %.3g, eta_est %.3g\n",
                         run.entry.name.c_str(), cfg.label.c_str(), st.iteration,
                         (unsigned long long)st.rays, trueEta, st.etaRel);
        // The reconstruction at (about) fem's ray count for 1e-2, next to its error map.
        const bool firstFem = cfg.estimator == Estimator::Fem && run.equalRays == 0;
        // A run ends at the smallest target, at pixel accuracy or the ray budget, or when the
        // sampler's estimate is far below every target: the reconstruction then equals the
        // kernel's own per-pixel image wherever it refines, and the true error left is the
        // integrator's, which more rays cannot reduce.
        const bool converged = st.relative(st.etaScreen) <= 0.01 * suite.targets.back();
        // The estimate too must have said stop at the smallest target (or that the integrator's
        // or the data's error exceeds it), so the calibration table sees where each run stops.
        const double tau = suite.targets.back();
        const bool estimateStops =
            st.etaRel <= tau || (st.relative(st.etaRay + st.etaData) >= tau && st.relative(st.etaScreen) <= tau);
        const bool ending = (trueEta <= tau && estimateStops) || pr.done() || converged;
        if (!savedEqual &&
            ((firstFem && (trueEta <= kEqualTarget || ending)) ||
             (!firstFem && run.equalRays > 0 && (st.rays >= run.equalRays || ending)))) {
            if (firstFem) run.equalRays = std::size_t(st.rays);
            saveEqualRays(run, cfg, recon, st, trueEta, opt.out);
            savedEqual = true;
        }
        if (ending) break;
    }
}

/// Step doubling: integration tolerance against error and samples, every pixel.
void runSweep(const Suite& suite, const SceneRun& run, const BenchOptions& opt,
              std::vector<nlohmann::json>& sweepRows)
{
    for (double tol : suite.sweepTolerances) {
        checkInterrupt();
        Scene sc = run.scene;
        sc.settings.integrator.kind = IntegratorKind::StepDoubling;
        sc.settings.integrator.tolerance = tol;
        if (suite.sweepHMax) sc.settings.integrator.hMax = *suite.sweepHMax;
        sc.settings.integrator.validate();
        RenderOptions ro;
        ro.progress = false;
        ro.gpuBudgetMiB = std::size_t(std::ceil(run.entry.gpuMiB));
        ro.hostBudgetMiB = std::size_t(std::ceil(run.entry.hostMiB));
        RenderReport rep = renderScene(sc, ro);
        const double eta = imageError(rep.image, run.reference).etaRel;
        sweepRows.push_back({{"suite", suite.name},
                             {"scene", run.entry.name},
                             {"tolerance", tol},
                             {"samples", rep.summary["samples"]},
                             {"rays", rep.summary["rays"]},
                             {"seconds", rep.summary["seconds"]["raycast"]},
                             {"eta_true", eta}});
        if (opt.progress)
            std::fprintf(stderr, "bench: %s step doubling tol %g: %llu samples, eta_true %.3g\n",
                         run.entry.name.c_str(), tol,
                         rep.summary["samples"].get<unsigned long long>(), eta);
    }
}

/// Every run of one scene, then its sweep; a scene whose optional source is not installed is
/// skipped.
void runScene(const Suite& suite, const SceneEntry& entry, const BenchOptions& opt, SuiteRows& out)
{
    if (entry.store && !entry.store->source.empty() && !fs::exists(entry.store->source) &&
        entry.optional) {
        std::fprintf(stderr, "bench: skipping %s (%s is not installed)\n", entry.name.c_str(),
                     entry.store->source.c_str());
        out.scenes.push_back(
            {{"name", entry.name}, {"skipped", entry.store->source + " is not installed"}});
        return;
    }
    SceneRun run = prepareScene(suite, entry, opt);
    auto ctx = gl::createHeadlessContext(gl::ContextKind::Auto);
    out.glRenderer = ctx->renderer();
    for (const RunConfig& cfg : configsOf(suite, entry)) runConfig(suite, run, cfg, opt, out.rows);
    if (std::find(suite.sweepScenes.begin(), suite.sweepScenes.end(), entry.name) !=
        suite.sweepScenes.end()) {
        ctx.reset();  // renderScene makes its own context
        runSweep(suite, run, opt, out.sweepRows);
    }
    const Scene& scene = run.scene;
    out.scenes.push_back({{"name", entry.name},
                          {"scene", entry.sceneFile},
                          {"width", scene.width},
                          {"height", scene.height},
                          {"volume", scene.toJson()["volume"]},
                          {"reference", run.referenceInfo},
                          {"equal_rays", run.sideBySide}});
}

/// Rows, tables, meta, summary.md, then the plots; returns the summary.
nlohmann::json writeResults(const Suite& suite, const SuiteRows& rows, const BenchOptions& opt,
                            Clock::time_point tSuite)
{
    const nlohmann::json table = costTable(rows.rows, suite.targets);
    nlohmann::json meta = {{"suite", suite.name},
                           {"suite_file", suite.file},
                           {"date", today()},
                           {"machine", machineLine(rows.glRenderer)},
                           {"targets", suite.targets},
                           {"reference_step", suite.referenceStep},
                           {"seconds", secondsSince(tSuite)},
                           {"scenes", rows.scenes}};
    writeTables(opt.out, rows, table, meta);
    writeTextAtomically((fs::path(opt.out) / "summary.md").string(),
                        summaryMarkdown(suite, rows, table, meta, secondsSince(tSuite)));
    nlohmann::json summary = {
        {"meta", meta},
        {"rows", rows.rows.size()},
        {"cost", table},
        {"sweep", rows.sweepRows},
        {"outputs",
         {"rows.csv", "rows.json", "summary.md", "summary.csv", "sweep.csv", "meta.json"}}};
    if (opt.plots) summary["plots"] = writePlots(opt.out);
    return summary;
}

}  // namespace

nlohmann::json runBenchSuite(const BenchOptions& opt)
{
    const Suite suite = loadSuite(opt.suite);
    fs::create_directories(opt.out);
    fs::create_directories(fs::path(opt.out) / "images");
    const auto tSuite = Clock::now();
    SuiteRows rows;
    for (const SceneEntry& entry : suite.scenes) {
        checkInterrupt();
        runScene(suite, entry, opt, rows);
    }
    return writeResults(suite, rows, opt, tSuite);
}

}  // namespace brickcast::app
