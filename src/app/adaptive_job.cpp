// SPDX-License-Identifier: MIT
// `render --sampler fem|levoy|uniform`: the adaptive screen-space sampler driving the GLSL kernel
// (or the CPU reference), with per-iteration statistics, outputs and the quadtree overlay.
#include "app/render_job.h"

#include "core/error.h"
#include "core/interrupt.h"
#include "core/stopwatch.h"
#include "image/image_io.h"
#include "render/cpu_raycaster.h"
#include "render/gpu_raycaster.h"
#include "render/render_volume.h"
#include "app/progressive_render.h"
#include "shaders/raycast_layout.h"

#include <chrono>
#include <cstdio>
#include <filesystem>

namespace brickcast::app {

namespace {

nlohmann::json iterationJson(const IterationStats& st)
{
    return {{"iteration", st.iteration},
            {"rays", st.rays},
            {"samples", st.samples},
            {"new_nodes", st.newNodes},
            {"leaves", st.leaves},
            {"refined", st.refined},
            {"eta", st.eta},
            {"eta_rel", st.etaRel},
            {"eta_screen_rel", st.relative(st.etaScreen)},
            {"eta_ray_rel", st.relative(st.etaRay)},
            {"eta_data_rel", st.relative(st.etaData)},
            {"contraction", st.contraction},
            {"ray_order_ratio", st.rayOrderRatio},
            {"ray_scale", st.rayScale},
            {"seconds", {{"raycast", st.raycastSeconds},
                         {"estimate", st.estimateSeconds},
                         {"mark", st.markSeconds}}},
            {"done", st.done},
            {"stop_reason", st.stopReason}};
}

/// The per-pixel channels of the sampler's error estimate and provenance (docs/error.md).
void addErrorChannels(Image& img, AdaptiveSampler::PixelErrors e)
{
    auto& total = img.channel("error_total");
    for (std::size_t i = 0; i < total.size(); ++i) total[i] = e.screen[i] + e.ray[i] + e.data[i];
    img.channel("error_screen") = std::move(e.screen);
    img.channel("error_ray") = std::move(e.ray);
    img.channel("error_data") = std::move(e.data);
    auto& level = img.channel("level");
    auto& standIn = img.channel("stand_in");
    auto& missing = img.channel("missing");
    for (std::size_t i = 0; i < level.size(); ++i) {
        level[i] = float(e.level[i]);
        standIn[i] = (e.flags[i] & BC_FLAG_STAND_IN) ? 1.0f : 0.0f;
        missing[i] = (e.flags[i] & BC_FLAG_MISSING) ? 1.0f : 0.0f;
    }
}

}  // namespace

Image samplerImage(const AdaptiveSampler& s)
{
    Image img(s.width(), s.height());
    const char* names[4] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c) {
        auto& ch = img.channel(names[c]);
        for (std::size_t i = 0; i < ch.size(); ++i) ch[i] = float(s.image()[i][c]);
    }
    AdaptiveSampler::PixelErrors e = s.pixelErrors();
    img.channel("error_density") = std::move(e.density);
    auto& size = img.channel("leaf_size");
    for (std::size_t i = 0; i < size.size(); ++i) size[i] = float(s.leafSize()[i]);
    addErrorChannels(img, std::move(e));
    return img;
}

Image quadtreeOverlay(const AdaptiveSampler& s)
{
    Image img = samplerImage(s);
    auto& r = img.channel("R");
    auto& g = img.channel("G");
    auto& b = img.channel("B");
    const int w = s.width(), h = s.height();
    auto mark = [&](int x, int y) {
        if (x < 0 || y < 0 || x >= w || y >= h) return;
        std::size_t p = std::size_t(y) * std::size_t(w) + std::size_t(x);
        r[p] = 0.5f * r[p];
        g[p] = 0.5f * g[p] + 0.5f;
        b[p] = 0.5f * b[p];
    };
    for (const auto& c : s.cells()) {
        if (!c.alive || c.s <= 2) continue;
        for (int t = 0; t <= c.s; ++t) {
            mark(c.i0 + t, c.j0);
            mark(c.i0 + t, c.j0 + c.s);
            mark(c.i0, c.j0 + t);
            mark(c.i0 + c.s, c.j0 + t);
        }
    }
    return img;
}

RenderReport renderAdaptive(const Scene& scene, const RenderOptions& opt)
{
    auto tStart = Clock::now();
    nlohmann::json seconds, glInfo = nullptr;
    if (!opt.everyIteration.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(opt.everyIteration, ec);
        if (!std::filesystem::is_directory(opt.everyIteration))
            throw IoError(opt.everyIteration + ": cannot create the folder for each iteration's images");
    }
    std::unique_ptr<gl::Context> ctx;
    if (!opt.cpu) ctx = makeContext(opt, seconds, glInfo);
    auto t0 = Clock::now();
    OutOfCoreOptions ooc;
    ooc.gpuBudgetBytes = opt.gpuBudgetMiB << 20;
    ooc.hostBudgetBytes = opt.hostBudgetMiB << 20;
    ooc.tolerateMissing = opt.tolerateMissing;
    ProgressiveRender render(*opt.sampler, opt.cpu, ooc);
    render.begin(scene, scene.camera);
    seconds["load_volume"] = secondsSince(t0);
    // The kernel is compiled (llvmpipe: at its first dispatch) before the iterations, so
    // seconds.raycast is ray casting alone, as for the harness's runs and a peer's warm frames.
    const double firstDispatch = render.compileKernels();
    const GpuRaycaster* gpu = render.gpu();
    seconds["compile"] = firstDispatch + (gpu ? gpu->timings().compileSeconds : 0.0);
    if (gpu) seconds["upload"] = gpu->timings().uploadSeconds;
    const AdaptiveSampler& sampler = render.sampler();
    const std::string volume = render.volumeDescription();
    nlohmann::json iterations = nlohmann::json::array();
    double raycast = 0, overhead = 0, reconstruct = 0;
    while (!render.done()) {
        checkInterrupt();
        IterationStats st = render.step();
        raycast += st.raycastSeconds;
        overhead += st.estimateSeconds + st.markSeconds;
        iterations.push_back(iterationJson(st));
        if (opt.progress)
            std::fprintf(stderr, "iteration %d: %llu rays, eta_rel %.3g (screen %.3g, integrator %.3g, data %.3g)%s\n",
                         st.iteration, (unsigned long long)st.rays, st.etaRel, st.relative(st.etaScreen),
                         st.relative(st.etaRay), st.relative(st.etaData),
                         st.done ? (" (" + st.stopReason + ")").c_str() : "");
        // Said whatever --progress says: the run stopped short of what was asked.
        if (!st.message.empty()) std::fprintf(stderr, "render: %s\n", st.message.c_str());
        if (!opt.everyIteration.empty()) {
            auto tr = Clock::now();
            sampler.image();
            reconstruct += secondsSince(tr);
            char name[64];
            std::snprintf(name, sizeof name, "iteration_%04d", st.iteration);
            Image img = samplerImage(sampler);
            writeExr(img, opt.everyIteration + "/" + name + ".exr");
            writePng(img, opt.everyIteration + "/" + name + ".png");
        }
    }
    seconds["raycast"] = raycast;
    seconds["sampler_overhead"] = overhead;
    std::uint64_t truncated = 0;
    for (const PointInfo& in : sampler.nodeInfo()) truncated += (in.flags & BC_FLAG_TRUNCATED) ? 1 : 0;
    warnTruncated(truncated);

    t0 = Clock::now();
    sampler.image();
    reconstruct += secondsSince(t0);
    seconds["reconstruct"] = reconstruct;
    t0 = Clock::now();
    Image img = samplerImage(sampler);
    const IterationStats& last = sampler.last();
    img.attributes()["brickcast:rays"] = std::to_string(last.rays);
    img.attributes()["brickcast:samples"] = std::to_string(last.samples);
    img.attributes()["brickcast:sampler"] = estimatorName(opt.sampler->estimator);
    img.attributes()["brickcast:eta_rel"] = std::to_string(last.etaRel);
    img.attributes()["brickcast:volume"] = volume;
    nlohmann::json outOfCoreJson = nullptr;
    if (const BrickedRaycaster* br = render.outOfCore()) {
        outOfCoreJson = outOfCoreReport(*br, *render.store());
        img.attributes()["brickcast:complete"] = outOfCoreJson["missing_bricks"].empty() ? "true" : "false";
        addReportAttributes(img, outOfCoreJson);
    }
    writeOutputs(img, opt.outputs);
    if (!opt.quadtree.empty()) writePng(quadtreeOverlay(sampler), opt.quadtree);
    seconds["write"] = secondsSince(t0);
    seconds["total"] = secondsSince(tStart);

    std::vector<std::string> outputs = opt.outputs;
    if (!opt.quadtree.empty()) outputs.push_back(opt.quadtree);
    nlohmann::json summary = {
        {"image", {{"width", scene.width}, {"height", scene.height}}},
        {"volume", {{"source", volume}}},
        {"renderer", backendName(render.backend())},
        {"out_of_core", outOfCoreJson},
        {"complete", outOfCoreJson.is_null() || outOfCoreJson["missing_bricks"].empty()},
        {"integrator", scene.settings.integrator.kind == IntegratorKind::Fixed ? "fixed" : "step-doubling"},
        {"effects", effectNames(scene.settings.effects)},
        {"sampler",
         {{"method", estimatorName(opt.sampler->estimator)},
          {"initial_cell", sampler.initialCell()},
          {"m", opt.sampler->m},
          {"tolerance", opt.sampler->tolerance},
          {"max_rays", opt.sampler->maxRays},
          {"stop_reason", last.stopReason},
          {"message", last.message},
          {"iterations", iterations}}},
        {"rays", last.rays},
        {"pixels", std::uint64_t(scene.width) * std::uint64_t(scene.height)},
        {"samples", last.samples},
        {"rays_truncated", truncated},
        {"eta_rel", last.etaRel},
        {"eta", {{"screen_rel", last.relative(last.etaScreen)},
                 {"ray_rel", last.relative(last.etaRay)},
                 {"data_rel", last.relative(last.etaData)},
                 {"total_rel", last.etaRel},
                 {"contraction", last.contraction},
                 {"ray_order_ratio", last.rayOrderRatio},
                 {"ray_scale", last.rayScale},
                 {"value_error", render.valueError()},
                 {"bounds_lod", render.boundsLevelOfDetail()},
                 {"strict_data_bound", scene.settings.strictDataBound}}},
        {"samples_per_second", raycast > 0 ? double(last.samples) / raycast : 0.0},
        {"overhead_fraction", raycast > 0 ? overhead / raycast : 0.0},
        {"seconds", seconds},
        {"gl", glInfo},
        {"outputs", outputs},
    };
    return {std::move(img), summary};
}

}  // namespace brickcast::app
