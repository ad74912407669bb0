// SPDX-License-Identifier: MIT
#include "app/render_job.h"
#include "app/progressive_render.h"

#include "core/error.h"
#include "core/progress.h"
#include "core/stopwatch.h"
#include "image/image_io.h"
#include "render/cpu_raycaster.h"
#include "render/gpu_raycaster.h"
#include "render/bricked_raycaster.h"
#include "render/render_volume.h"

#include "shaders/raycast_layout.h"
#include "app/backend.h"
#include "app/store_bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

namespace brickcast::app {

namespace {
std::string extensionOf(const std::string& path)
{
    std::string e = std::filesystem::path(path).extension().string();
    for (auto& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
    return e;
}
}  // namespace

void checkOutputNames(const std::vector<std::string>& outputs)
{
    for (const auto& o : outputs) {
        std::string e = extensionOf(o);
        if (e != ".exr" && e != ".png")
            throw ValueError("output '" + o + "': expected a name ending in .exr or .png");
    }
}

std::unique_ptr<gl::Context> makeContext(const RenderOptions& opt, nlohmann::json& seconds, nlohmann::json& glInfo)
{
    auto t0 = Clock::now();
    auto ctx = gl::createHeadlessContext(opt.gl, opt.debugGl);
    seconds["context"] = secondsSince(t0);
    glInfo = {{"api", ctx->api()}, {"version", ctx->version()}, {"renderer", ctx->renderer()}};
    if (opt.verbose)
        std::fprintf(stderr, "GL_VERSION: %s\nGL_RENDERER: %s\n", ctx->version().c_str(), ctx->renderer().c_str());
    return ctx;
}

void writeOutputs(const Image& img, const std::vector<std::string>& outputs)
{
    for (const auto& out : outputs) {
        if (extensionOf(out) == ".exr") writeExr(img, out);
        else writePng(img, out);
    }
}

nlohmann::json denseVolumeJson(const RenderVolume& v)
{
    const ValueStats& st = v.sourceStats();
    return {{"source", v.volume().description()},
            {"dims", {v.volume().dims().x, v.volume().dims().y, v.volume().dims().z}},
            {"type", valueTypeName(v.volume().type())},
            {"range", {st.min, st.max}},
            {"non_finite_voxels", st.nan + st.posInf + st.negInf}};
}

nlohmann::json storeVolumeJson(const BrickStore& s)
{
    const StoreInfo& i = s.info();
    return {{"source", "store " + s.path() + " (" + i.source + ")"},
            {"dims", {i.dims.x, i.dims.y, i.dims.z}},
            {"type", valueTypeName(i.type)},
            {"range", {i.valueMin, i.valueMax}},
            {"non_finite_voxels", i.nonFinite},
            {"bricks", i.bricks},
            {"levels", i.levels.size()}};
}

nlohmann::json outOfCoreSummary(const OutOfCoreStats& s)
{
    const double slotted = double(s.slotBricksUsed());
    return {{"bricks_requested", s.bricksRequested},
            {"bricks_loaded", s.bricksLoaded},
            {"bricks_evicted", s.bricksEvicted},
            {"bricks_empty", s.bricksEmpty},
            {"bricks_skipped_empty", s.bricksSkipped},
            {"bricks_used", s.bricksUsed},
            // Per brick: the share of the bricks the rays read (those with a slot) that did not have
            // to be loaded.
            {"gpu_hit_rate", slotted > 0 ? std::max(0.0, 1.0 - double(s.bricksLoaded) / slotted) : 1.0},
            {"passes", s.passes},
            {"resume_passes", s.passes ? s.passes - 1 : 0},
            {"gpu_slots", s.gpuSlots},
            {"compressed_slots", s.compressedSlots},
            {"bricks_decoded", s.bricksDecoded},
            {"compressed_hits", s.compressedHits},
            {"compressed_bytes_uploaded", s.compressedBytesUploaded},
            {"seconds_decode", s.decodeSeconds},
            {"seconds_decode_gpu", s.decodeGpuSeconds},
            {"blocks_decoded", s.blocksDecoded},
            {"host_hits", s.hostHits},
            {"host_misses", s.hostMisses},
            {"constant_bricks_used", s.constantBricks},
            {"host_peak_bytes", s.hostPeakBytes},
            {"host_hit_rate", s.hostHits + s.hostMisses ? double(s.hostHits) / double(s.hostHits + s.hostMisses) : 0.0},
            {"gpu_loads_per_brick_used", slotted > 0 ? double(s.bricksLoaded) / slotted : 0.0},
            {"bytes_read", s.bytesRead},
            {"bytes_decompressed", s.bytesDecompressed},
            {"seconds_read", s.readSeconds},
            {"seconds_decompress", s.decompressSeconds},
            {"seconds_loading", s.loadSeconds},
            {"seconds_upload", s.uploadSeconds},
            {"seconds_kernel", s.raycastSeconds},
            {"loader_mb_per_second", s.loadSeconds > 0 ? s.bytesDecompressed / 1e6 / s.loadSeconds : 0.0}};
}

void warnTruncated(std::uint64_t rays)
{
    if (rays == 0) return;
    std::fprintf(stderr,
                 "render: %llu rays were ended early by the OpenGL driver's loop limit (llvmpipe: some thousands "
                 "of iterations a ray), their values are wrong; a larger step, or rendering the store out of core, "
                 "avoids it\n",
                 (unsigned long long)rays);
}

Image raysToImage(const std::vector<RayOutput>& rays, int width, int height, bool store)
{
    Image img(width, height);
    auto& r = img.channel("R");
    auto& g = img.channel("G");
    auto& b = img.channel("B");
    auto& a = img.channel("A");
    auto& samples = img.channel("samples");
    auto& lookups = img.channel("lookups");
    for (std::size_t i = 0; i < rays.size(); ++i) {
        const RayOutput& o = rays[i];
        r[i] = float(o.color.r);
        g[i] = float(o.color.g);
        b[i] = float(o.color.b);
        a[i] = float(o.color.a);
        samples[i] = float(o.samples);
        lookups[i] = float(o.lookups);
    }
    // The rays' own error estimates where they carry any (step doubling; lossy values).
    const bool rayErrors = std::any_of(rays.begin(), rays.end(), [](const RayOutput& o) { return o.rayError > 0; });
    const bool dataErrors = std::any_of(rays.begin(), rays.end(), [](const RayOutput& o) { return o.dataError > 0; });
    if (rayErrors || dataErrors) {
        auto& ray = img.channel("error_ray");
        auto& data = img.channel("error_data");
        for (std::size_t i = 0; i < rays.size(); ++i) {
            ray[i] = float(rays[i].rayError);
            data[i] = float(rays[i].dataError);
        }
    }
    if (!store) return img;
    // Which pyramid level each pixel's ray read (-1: no sample), and where data was missing.
    auto& level = img.channel("level");
    auto& levelMax = img.channel("level_max");
    auto& missing = img.channel("missing");
    std::uint64_t standIn = 0, missed = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
        auto [finest, coarsest] = rayLevels(rays[i].flags);
        level[i] = float(finest);
        levelMax[i] = float(coarsest);
        missing[i] = (rays[i].flags & BC_FLAG_MISSING) ? 1.0f : 0.0f;
        standIn += (rays[i].flags & BC_FLAG_STAND_IN) ? 1 : 0;
        missed += (rays[i].flags & BC_FLAG_MISSING) ? 1 : 0;
    }
    img.attributes()["brickcast:complete"] = standIn == 0 && missed == 0 ? "true" : "false";
    img.attributes()["brickcast:rays_stand_in"] = std::to_string(standIn);
    img.attributes()["brickcast:rays_missing"] = std::to_string(missed);
    return img;
}

nlohmann::json outOfCoreReport(const BrickedRaycaster& br, const BrickStore& store)
{
    nlohmann::json r = outOfCoreSummary(br.stats());
    nlohmann::json failed = nlohmann::json::array();
    for (const FailedBrick& f : br.failedBricks())
        failed.push_back({{"brick", brickName(store.records()[f.record])}, {"error", f.message}});
    r["missing_bricks"] = failed;
    return r;
}

void addReportAttributes(Image& img, const nlohmann::json& report)
{
    for (auto it = report.begin(); it != report.end(); ++it) img.attributes()["brickcast:" + it.key()] = it.value().dump();
}

namespace {

/// What one full render's rays gave, and what the ray casting reported on the way.
struct FullRender {
    std::vector<RayOutput> rays;
    nlohmann::json outOfCore = nullptr, preview = nullptr, glInfo = nullptr;
    std::size_t meshTriangles = 0;  ///< GLSL: triangles the mesh pass drew
};

/// The preview pass of --preview: coarser resident levels stand in for missing bricks.
nlohmann::json castPreview(BrickedRaycaster& br, const CameraFrame& frame, const std::vector<glm::vec2>& pts,
                           const Scene& scene, const RenderOptions& opt)
{
    auto t0 = Clock::now();
    std::vector<std::size_t> requested;
    std::vector<RayOutput> pr = br.castPointsPreview(frame, pts, requested);
    Image pimg = raysToImage(pr, scene.width, scene.height, true);
    const double s = secondsSince(t0);
    writeOutputs(pimg, opt.preview);
    return {{"seconds", s},
            {"complete", pimg.attributes()["brickcast:complete"] == "true"},
            {"rays_with_stand_in", std::stoull(pimg.attributes()["brickcast:rays_stand_in"])},
            {"bricks_missing", requested.size()},
            {"outputs", opt.preview}};
}

/// The bricks this render loaded, read again on one thread next to raw Blosc decompression of
/// the same values, in the same run (--bench-loader).
nlohmann::json benchLoadedBricks(const BrickedRaycaster& br, const BrickStore& store, std::size_t want)
{
    std::vector<BrickRecord> picked;
    const auto& loaded = br.loadedRecords();
    const std::size_t count = std::min(want, loaded.size());
    for (std::size_t i = 0; i < count; ++i) picked.push_back(store.records()[loaded[i * loaded.size() / count]]);
    return benchmarkReads(store, picked);
}

FullRender castOutOfCore(const BrickStore& store, const Scene& scene, const RenderOptions& opt, Progress& progress,
                         nlohmann::json& seconds)
{
    FullRender out;
    CameraFrame frame = CameraFrame::make(scene.camera, scene.width, scene.height);
    auto ctx = makeContext(opt, seconds, out.glInfo);
    BrickedRaycaster br(store, scene.transferFunction, scene.settings, parseLod(scene.volume.lod),
                        opt.gpuBudgetMiB << 20, opt.hostBudgetMiB << 20, nullptr, scene.volume.gpuCodec,
                        scene.volume.gpuDecode, scene.volume.gpuDecodedShare);
    br.setTolerateMissing(opt.tolerateMissing);
    if (scene.settings.effects.meshes) {
        const auto t0 = Clock::now();
        br.setMeshes(MeshSet::load(scene.meshes, meshPlacementOf(store)));
        seconds["load_meshes"] = secondsSince(t0);
    }
    std::vector<glm::vec2> pts = pixelCentres(scene.width, scene.height);
    if (!opt.preview.empty()) out.preview = castPreview(br, frame, pts, scene, opt);
    nlohmann::json repeats = nlohmann::json::array();
    for (int k = 0; k < opt.repeat; ++k) {
        const OutOfCoreStats before = br.stats();
        auto t0 = Clock::now();
        out.rays = br.castPoints(frame, pts, [&](std::size_t done) { progress.update(done); });
        seconds["raycast"] = secondsSince(t0);
        if (opt.repeat > 1) {
            nlohmann::json r = outOfCoreSummary(br.stats().since(before));
            r["seconds_total"] = seconds["raycast"];
            repeats.push_back(r);
        }
    }
    out.outOfCore = outOfCoreReport(br, store);
    if (const MeshLayer* m = br.meshLayer()) {
        seconds["mesh_pass"] = m->seconds();
        out.meshTriangles = m->trianglesDrawn();
    }
    if (opt.repeat > 1) out.outOfCore["repeats"] = repeats;
    if (opt.benchLoader > 0) out.outOfCore["loader_bench"] = benchLoadedBricks(br, store, opt.benchLoader);
    return out;
}

FullRender castInCore(const RenderVolume& dense, Backend backend, const Scene& scene, const RenderOptions& opt,
                      Progress& progress, nlohmann::json& seconds)
{
    FullRender out;
    CameraFrame frame = CameraFrame::make(scene.camera, scene.width, scene.height);
    MeshSet meshes;
    if (scene.settings.effects.meshes) {
        const auto t0 = Clock::now();
        meshes = MeshSet::load(scene.meshes, meshPlacementOf(scene, dense));
        seconds["load_meshes"] = secondsSince(t0);
    }
    if (backend == Backend::CpuReference) {
        // Pixel centres are exact in float at every image size a scene allows.
        const std::vector<glm::vec2> centres = pixelCentres(scene.width, scene.height);
        const std::vector<glm::dvec2> pts(centres.begin(), centres.end());
        auto t0 = Clock::now();
        CpuRaycaster cpu(dense, scene.transferFunction, scene.settings);
        cpu.setMeshes(&meshes);
        cpu.setValueError(inCoreValueError(scene));
        out.rays = cpu.castPoints(frame, pts);
        seconds["raycast"] = secondsSince(t0);
        return out;
    }
    auto ctx = makeContext(opt, seconds, out.glInfo);
    GpuRaycaster gpu(dense, scene.transferFunction, scene.settings, nullptr, inCoreValueError(scene));
    if (scene.settings.effects.meshes) gpu.setMeshes(std::move(meshes));
    seconds["compile"] = gpu.timings().compileSeconds;
    seconds["upload"] = gpu.timings().uploadSeconds;
    std::vector<glm::vec2> pts = pixelCentres(scene.width, scene.height);
    // --repeat: the same image again with the same buffers; "raycast" is the last render's.
    nlohmann::json each = nlohmann::json::array();
    for (int k = 0; k < opt.repeat; ++k) {
        auto t0 = Clock::now();
        out.rays = gpu.castPoints(frame, pts, [&](std::size_t done) { progress.update(done); });
        seconds["raycast"] = secondsSince(t0);
        each.push_back(seconds["raycast"]);
    }
    if (opt.repeat > 1) seconds["raycast_each"] = each;
    if (const MeshLayer* m = gpu.meshLayer()) {
        seconds["mesh_pass"] = m->seconds();
        out.meshTriangles = m->trianglesDrawn();
    }
    return out;
}

struct RayTotals {
    unsigned long long samples = 0, lookups = 0, terminated = 0, capped = 0, truncated = 0;
};

RayTotals totalsOf(const std::vector<RayOutput>& rays)
{
    RayTotals t;
    for (const RayOutput& o : rays) {
        t.samples += o.samples;
        t.lookups += o.lookups;
        t.terminated += (o.flags & BC_FLAG_TERMINATED) ? 1 : 0;
        t.capped += (o.flags & BC_FLAG_STEP_CAP) ? 1 : 0;
        t.truncated += (o.flags & BC_FLAG_TRUNCATED) ? 1 : 0;
    }
    return t;
}

}  // namespace

RenderReport renderScene(const Scene& scene, const RenderOptions& opt)
{
    checkOutputNames(opt.outputs);
    if (opt.sampler) return renderAdaptive(scene, opt);
    auto tStart = Clock::now();
    nlohmann::json seconds;

    auto t0 = Clock::now();
    const Backend backend = chooseBackend(scene.volume, opt.cpu, opt.storesInCore);
    const bool outOfCore = backend == Backend::GlslOutOfCore;
    std::unique_ptr<BrickStore> store;
    std::unique_ptr<RenderVolume> dense;
    if (outOfCore) store = BrickStore::open(scene.volume.store);
    else dense = std::make_unique<RenderVolume>(scene.volume.load());
    seconds["load_volume"] = secondsSince(t0);

    FullRender full;
    std::size_t rayCount = std::size_t(scene.width) * std::size_t(scene.height);
    {
        Progress progress("render", "rays", rayCount, opt.progress);
        full = outOfCore ? castOutOfCore(*store, scene, opt, progress, seconds)
                         : castInCore(*dense, backend, scene, opt, progress, seconds);
        progress.update(rayCount);
    }
    const std::vector<RayOutput>& rays = full.rays;

    t0 = Clock::now();
    Image img = raysToImage(rays, scene.width, scene.height, outOfCore);
    const RayTotals totals = totalsOf(rays);
    warnTruncated(totals.truncated);
    img.attributes()["brickcast:rays"] = std::to_string(rays.size());
    img.attributes()["brickcast:samples"] = std::to_string(totals.samples);
    img.attributes()["brickcast:lookups"] = std::to_string(totals.lookups);
    nlohmann::json volumeJson = store ? storeVolumeJson(*store) : denseVolumeJson(*dense);
    if (store) {
        volumeJson["gpu_codec"] = scene.volume.gpuCodec.name();
        volumeJson["gpu_decode"] = gpuDecodeName(scene.volume.gpuDecode);
        volumeJson["gpu_decoded_share"] = scene.volume.gpuDecodedShare;
    }
    img.attributes()["brickcast:volume"] = volumeJson["source"].get<std::string>();
    img.attributes()["brickcast:renderer"] = backendName(backend);
    if (!full.outOfCore.is_null()) addReportAttributes(img, full.outOfCore);
    writeOutputs(img, opt.outputs);
    seconds["write"] = secondsSince(t0);
    seconds["total"] = secondsSince(tStart);

    double raycast = seconds["raycast"].get<double>();
    nlohmann::json oocSummary = full.outOfCore;
    // The amortisation figures of a GPU codec: integration samples per brick (cached) or 4^3 block
    // (direct) decoded. The counters cover every render of --repeat, each of the same samples.
    const double allSamples = double(totals.samples) * double(std::max(1, opt.repeat));
    if (oocSummary.is_object() && oocSummary.value("bricks_decoded", 0ull) > 0)
        oocSummary["samples_per_decoded_brick"] = allSamples / oocSummary["bricks_decoded"].get<double>();
    if (oocSummary.is_object() && oocSummary.value("blocks_decoded", 0ull) > 0)
        oocSummary["samples_per_decoded_block"] = allSamples / oocSummary["blocks_decoded"].get<double>();
    nlohmann::json summary = {
        {"image", {{"width", scene.width}, {"height", scene.height}}},
        {"volume", volumeJson},
        {"renderer", backendName(backend)},
        {"out_of_core", oocSummary},
        {"preview", full.preview},
        {"complete", img.attributes().count("brickcast:complete") ? img.attributes()["brickcast:complete"] == "true" : true},
        {"integrator",
         scene.settings.integrator.kind == IntegratorKind::Fixed ? "fixed" : "step-doubling"},
        {"effects", effectNames(scene.settings.effects)},
        {"rays", rays.size()},
        {"samples", totals.samples},
        {"lookups", totals.lookups},
        {"rays_terminated_early", totals.terminated},
        {"rays_at_step_cap", totals.capped},
        {"rays_truncated", totals.truncated},
        {"samples_per_second", raycast > 0 ? double(totals.samples) / raycast : 0.0},
        {"lookups_per_second", raycast > 0 ? double(totals.lookups) / raycast : 0.0},
        {"seconds", seconds},
        {"gl", full.glInfo},
        {"outputs", opt.outputs},
    };
    if (scene.settings.effects.meshes) {
        std::size_t hits = 0;
        for (const RayOutput& r : rays) hits += (r.flags & BC_FLAG_HIT_MESH) ? 1 : 0;
        summary["meshes"] = {{"surfaces", scene.meshes.size()}, {"rays_meeting_a_surface", hits},
                             {"triangles_drawn", full.meshTriangles}};
    }
    return {std::move(img), summary};
}

}  // namespace brickcast::app
