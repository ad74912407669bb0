// SPDX-License-Identifier: MIT
#include "app/bench_job.h"

#include "store/brick_store.h"
#include "sources/slice_source.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/json_reader.h"
#include "core/stopwatch.h"
#include "gl/context.h"
#include "gl/shader.h"
#include "image/image_io.h"
#include "app/progressive_render.h"
#include "scene/scene.h"
#include "app/render_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

namespace brickcast::app {

namespace fs = std::filesystem;

namespace {

/// FNV-1a, 64 bits: cache keys of stores and references (not a security hash).
std::string hashHex(const std::string& text)
{
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
}

std::string readText(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

/// A name safe in file names: letters, digits, '-' and '.' kept, anything else '_'.
std::string slug(std::string s)
{
    for (char& c : s)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '.') c = '_';
    return s;
}

// ---------------------------------------------------------------------------------------------
// The suite file (docs/bench.md).

struct StoreSpec {
    std::string generate, source;  ///< exactly one
    int brickSize = 32, apron = 1;
    std::string codec = "blosc";
};

struct SceneEntry {
    std::string name, sceneFile;
    std::optional<StoreSpec> store;
    bool optional = false;  ///< skipped when its source file is not installed
    int width = 0, height = 0;
    double gpuMiB = 512, hostMiB = 1024;
    std::vector<long long> m;  ///< replaces the methods' m for this scene (large images need larger m)
};

struct MethodEntry {
    Estimator estimator = Estimator::Fem;
    std::vector<long long> m{1000}, initialCell{0};
};

struct IntegratorEntry {
    std::string label = "scene";  ///< "scene": the scene's own
    std::optional<IntegratorKind> kind;
    std::optional<double> step, tolerance, hMin, hMax;
};

struct Suite {
    std::string name, file, dir;
    int width = 512, height = 512;
    double referenceStep = 1.0 / 4096;
    std::vector<double> targets{1e-1, 3e-2, 1e-2, 3e-3};
    double maxRaysPerPixel = 1.0;
    std::vector<SceneEntry> scenes;
    std::vector<MethodEntry> methods;
    std::vector<IntegratorEntry> integrators;
    std::vector<std::string> sweepScenes;
    std::vector<double> sweepTolerances;
    std::optional<double> sweepHMax;
};

std::vector<long long> intList(const JsonObject& o, const std::string& key, long long lo, long long hi,
                               std::vector<long long> fallback)
{
    if (!o.has(key)) return fallback;
    const nlohmann::json& v = o.raw(key);
    std::vector<long long> out;
    if (!v.is_array() || v.empty()) o.fail(key, "expected a non-empty array of integers, got " + v.dump());
    for (const auto& e : v) {
        if (!e.is_number_integer() || e.get<long long>() < lo || e.get<long long>() > hi)
            o.fail(key, "expected integers in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + v.dump());
        out.push_back(e.get<long long>());
    }
    return out;
}

std::vector<double> numberList(const JsonObject& o, const std::string& key, double lo, double hi, std::vector<double> fallback)
{
    if (!o.has(key)) return fallback;
    const nlohmann::json& v = o.raw(key);
    std::vector<double> out;
    if (!v.is_array() || v.empty()) o.fail(key, "expected a non-empty array of numbers, got " + v.dump());
    for (const auto& e : v) {
        if (!e.is_number() || !(e.get<double>() > lo) || e.get<double>() > hi)
            o.fail(key, "expected numbers in (" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + v.dump());
        out.push_back(e.get<double>());
    }
    return out;
}

std::string resolve(const std::string& dir, const std::string& path)
{
    fs::path p(path);
    return p.is_absolute() ? path : (fs::path(dir) / p).lexically_normal().string();
}

Suite loadSuite(const std::string& path)
{
    Suite s;
    s.file = path;
    s.dir = fs::path(path).parent_path().string();
    const nlohmann::json doc = readJsonFile(path);
    JsonObject root(doc, path, "");
    s.name = root.string("name", fs::path(path).stem().string());
    s.width = int(root.integer("width", 1, Scene::kMaxImageSize, 512));
    s.height = int(root.integer("height", 1, Scene::kMaxImageSize, s.width));
    s.referenceStep = root.number("reference_step", 1.0 / 4096);
    if (!(s.referenceStep > 0) || s.referenceStep > 0.1) root.fail("reference_step", "expected a step in (0, 0.1]");
    s.targets = numberList(root, "targets", 0, 1, s.targets);
    std::sort(s.targets.rbegin(), s.targets.rend());
    s.maxRaysPerPixel = root.number("max_rays_per_pixel", 1.0);
    if (!(s.maxRaysPerPixel > 0) || s.maxRaysPerPixel > 4) root.fail("max_rays_per_pixel", "expected a number in (0, 4]");
    for (const JsonObject& o : root.objectArray("scenes")) {
        SceneEntry e;
        e.name = o.string("name");
        e.sceneFile = resolve(s.dir, o.string("scene"));
        e.optional = o.boolean("optional", false);
        e.width = int(o.integer("width", 1, Scene::kMaxImageSize, s.width));
        e.height = int(o.integer("height", 1, Scene::kMaxImageSize, o.has("width") ? e.width : s.height));
        e.gpuMiB = o.number("gpu_budget_mib", 512);
        e.hostMiB = o.number("host_budget_mib", 1024);
        e.m = intList(o, "m", 1, 1ll << 40, {});
        if (!(e.gpuMiB > 0) || !(e.hostMiB > 0)) o.fail("gpu_budget_mib", "budgets must be positive MiB");
        if (o.has("store")) {
            JsonObject so = o.object("store");
            StoreSpec st;
            st.generate = so.string("generate", "");
            st.source = so.has("source") ? resolve(s.dir, so.string("source")) : "";
            if (st.generate.empty() == st.source.empty()) so.fail("generate", "give exactly one of generate or source");
            st.brickSize = int(so.integer("brick_size", 4, 256, 32));
            st.apron = int(so.integer("apron", 1, 2, 1));
            st.codec = so.choice("codec", {"blosc", "zip", "none"}, "blosc");
            so.finish({"generate", "source", "brick_size", "apron", "codec"});
            e.store = st;
        }
        o.finish({"name", "scene", "store", "optional", "width", "height", "gpu_budget_mib", "host_budget_mib", "m"});
        for (const SceneEntry& other : s.scenes)
            if (other.name == e.name) o.fail("name", "scene name '" + e.name + "' is used twice");
        s.scenes.push_back(e);
    }
    if (s.scenes.empty()) root.fail("scenes", "expected at least one scene");
    for (const JsonObject& o : root.objectArray("methods")) {
        MethodEntry m;
        m.estimator = parseEstimator(o.choice("method", {"fem", "levoy", "uniform"}));
        m.m = intList(o, "m", 1, 1ll << 40, m.m);
        m.initialCell = intList(o, "initial_cell", 0, 4096, m.initialCell);
        o.finish({"method", "m", "initial_cell"});
        s.methods.push_back(m);
    }
    if (s.methods.empty()) root.fail("methods", "expected at least one method");
    if (root.has("integrators")) {
        for (const JsonObject& o : root.objectArray("integrators")) {
            IntegratorEntry ie;
            std::string kind = o.choice("method", {"fixed", "step-doubling"});
            ie.kind = kind == "fixed" ? IntegratorKind::Fixed : IntegratorKind::StepDoubling;
            if (o.has("step")) ie.step = o.number("step");
            if (o.has("tolerance")) ie.tolerance = o.number("tolerance");
            if (o.has("h_min")) ie.hMin = o.number("h_min");
            if (o.has("h_max")) ie.hMax = o.number("h_max");
            o.finish({"method", "step", "tolerance", "h_min", "h_max"});
            std::ostringstream label;
            label << kind;
            if (ie.step) label << " step " << *ie.step;
            if (ie.tolerance) label << " tol " << *ie.tolerance;
            if (ie.hMax) label << " h_max " << *ie.hMax;
            ie.label = label.str();
            s.integrators.push_back(ie);
        }
    } else {
        s.integrators.push_back(IntegratorEntry{});
    }
    if (root.has("step_doubling_sweep")) {
        JsonObject o = root.object("step_doubling_sweep");
        s.sweepScenes = o.stringArray("scenes");
        s.sweepTolerances = numberList(o, "tolerances", 0, 1, {});
        if (o.has("h_max")) s.sweepHMax = o.number("h_max");
        o.finish({"scenes", "tolerances", "h_max"});
        for (const std::string& n : s.sweepScenes)
            if (std::none_of(s.scenes.begin(), s.scenes.end(), [&](const SceneEntry& e) { return e.name == n; }))
                o.fail("scenes", "no scene named '" + n + "' in the suite");
    }
    root.finish({"name", "width", "height", "reference_step", "targets", "max_rays_per_pixel", "scenes", "methods",
                 "integrators", "step_doubling_sweep"});
    return s;
}

// ---------------------------------------------------------------------------------------------
// Stores and references, cached by what determines them.

/// Converts the entry's volume into a store in the cache (once) and returns its path.
std::string ensureStore(const StoreSpec& st, const std::string& cache, bool refresh, bool progress)
{
    nlohmann::json key = {{"generate", st.generate}, {"brick_size", st.brickSize}, {"apron", st.apron},
                          {"codec", st.codec}, {"format", kStoreFormatVersion}};
    if (!st.source.empty()) {
        if (!fs::exists(st.source)) throw IoError(st.source + ": no such file");
        key["source"] = st.source;
        key["source_size"] = fs::is_directory(st.source) ? 0 : fs::file_size(st.source);
        key["source_mtime"] = fs::last_write_time(st.source).time_since_epoch().count();
    }
    const std::string stem = slug(!st.generate.empty() ? st.generate : fs::path(st.source).filename().string());
    const std::string path = (fs::path(cache) / "stores" / (stem + "-" + hashHex(key.dump()) + ".bcs")).string();
    if (fs::exists(fs::path(path) / "manifest.json") && !refresh) return path;
    fs::create_directories(fs::path(path).parent_path());
    std::unique_ptr<SliceSource> src = !st.generate.empty() ? openGeneratorSource(st.generate) : openSourceFile(st.source);
    if (!src) throw ValueError(st.source + ": the bench reads .nrrd, .nii(.gz), .tif or folders of .tif sources");
    ConvertOptions opt;
    opt.brickSize = st.brickSize;
    opt.apron = st.apron;
    opt.codec = parseCodec(st.codec);
    opt.force = true;
    opt.progress = progress;
    if (progress) std::fprintf(stderr, "bench: converting %s into %s\n", stem.c_str(), path.c_str());
    convertToStore(*src, path, opt);
    return path;
}

/// Hash of every shader file: a kernel change invalidates the references.
std::string shaderHash()
{
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(gl::shaderDirectory()))
        if (e.is_regular_file()) files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    std::string all;
    for (const auto& f : files) all += fs::path(f).filename().string() + "\n" + readText(f);
    return hashHex(all);
}

/// The reference image by the paper's protocol: every pixel, fixed step, full level of detail.
Image ensureReference(const Scene& scene, const std::string& name, double step, const std::string& cache, bool refresh,
                      bool progress, nlohmann::json& info)
{
    Scene ref = scene;
    ref.settings.integrator.kind = IntegratorKind::Fixed;
    ref.settings.integrator.step = step;
    ref.settings.integrator.maxSteps = std::max<int>(ref.settings.integrator.maxSteps, int(std::ceil(2.0 / step)) + 16);
    if (ref.volume.kind == VolumeSource::Kind::Store) ref.volume.lod = "full";
    nlohmann::json key = ref.toJson();
    if (ref.volume.kind == VolumeSource::Kind::Store)
        key["store_manifest"] = readText((fs::path(ref.volume.store) / "manifest.json").string());
    key["shaders"] = shaderHash();
    const std::string path = (fs::path(cache) / "references" / (name + "-" + hashHex(key.dump()) + ".exr")).string();
    info = {{"path", path}, {"step", step}, {"cached", true}};
    if (fs::exists(path) && !refresh) return readExr(path);
    fs::create_directories(fs::path(path).parent_path());
    RenderOptions opt;
    opt.outputs = {path};
    opt.progress = progress;
    if (ref.volume.kind == VolumeSource::Kind::Store) {
        auto store = BrickStore::open(ref.volume.store);
        const Dims d = store->info().dims;
        // Small stores render in core (the same image, exactly); large ones out of core.
        opt.storesInCore = double(d.x) * double(d.y) * double(d.z) <= double(1u << 27);
        opt.gpuBudgetMiB = 1024;
        opt.hostBudgetMiB = 2048;
    }
    if (progress) std::fprintf(stderr, "bench: reference for %s (%dx%d, step %g)\n", name.c_str(), ref.width, ref.height, step);
    auto t0 = Clock::now();
    RenderReport r = renderScene(ref, opt);
    info["cached"] = false;
    info["seconds"] = secondsSince(t0);
    info["samples"] = r.summary["samples"];
    return r.image;
}

// ---------------------------------------------------------------------------------------------
// Runs.

struct Row {
    nlohmann::json j;
};

const std::vector<std::string> kColumns = {
    "suite", "scene", "config", "method", "m", "initial_cell", "integrator", "codec", "gpu_budget_mib",
    "host_budget_mib", "width", "height", "iteration", "rays", "samples", "bricks_loaded", "bricks_decompressed",
    "bytes_decompressed", "seconds_raycast", "seconds_estimate", "seconds_mark", "seconds", "eta_est", "eta_true",
    "effectivity"};

std::string csvCell(const nlohmann::json& v)
{
    if (v.is_string()) {
        std::string s = v.get<std::string>();
        if (s.find_first_of(",\"") == std::string::npos) return s;
        std::string q = "\"";
        for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
        return q + "\"";
    }
    if (v.is_null()) return "";
    return v.dump();
}

std::string toCsv(const std::vector<nlohmann::json>& rows, const std::vector<std::string>& columns)
{
    std::string out;
    for (std::size_t c = 0; c < columns.size(); ++c) out += (c ? "," : "") + columns[c];
    out += "\n";
    for (const auto& r : rows) {
        for (std::size_t c = 0; c < columns.size(); ++c)
            out += (c ? "," : "") + (r.contains(columns[c]) ? csvCell(r[columns[c]]) : std::string());
        out += "\n";
    }
    return out;
}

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

struct RunConfig {
    std::string label;
    Estimator estimator;
    std::size_t m;
    int initialCell;
    const IntegratorEntry* integrator;
};

std::vector<RunConfig> configsOf(const Suite& s, const SceneEntry& scene)
{
    std::vector<RunConfig> out;
    for (const IntegratorEntry& ie : s.integrators)
        for (const MethodEntry& me : s.methods)
            for (long long m : me.estimator == Estimator::Uniform ? std::vector<long long>{0} : scene.m.empty() ? me.m : scene.m)
                for (long long ic : me.initialCell) {
                    RunConfig c{estimatorName(me.estimator), me.estimator, m > 0 ? std::size_t(m) : 1000, int(ic), &ie};
                    if (me.estimator != Estimator::Uniform && (me.m.size() > 1 || s.methods.size() > 3))
                        c.label += " m=" + std::to_string(m);
                    if (me.initialCell.size() > 1) c.label += " cell=" + (ic ? std::to_string(ic) : std::string("auto"));
                    if (s.integrators.size() > 1) c.label += " [" + ie.label + "]";
                    out.push_back(c);
                }
    // fem first: its ray count at 1e-2 sets the equal-ray-count comparison.
    std::stable_sort(out.begin(), out.end(), [](const RunConfig& a, const RunConfig& b) {
        return (a.estimator == Estimator::Fem) > (b.estimator == Estimator::Fem);
    });
    return out;
}

/// The cost table: for every config and target, the first iteration at or below the target.
nlohmann::json costTable(const std::vector<nlohmann::json>& rows, const std::vector<double>& targets)
{
    nlohmann::json table = nlohmann::json::array();
    std::map<std::string, std::vector<const nlohmann::json*>> byRun;
    std::vector<std::string> order;
    for (const auto& r : rows) {
        std::string k = r["scene"].get<std::string>() + "\n" + r["config"].get<std::string>();
        if (!byRun.count(k)) order.push_back(k);
        byRun[k].push_back(&r);
    }
    for (const std::string& k : order) {
        const auto& run = byRun[k];
        for (double t : targets) {
            nlohmann::json e = {{"scene", (*run[0])["scene"]}, {"config", (*run[0])["config"]},
                                {"method", (*run[0])["method"]}, {"integrator", (*run[0])["integrator"]}, {"target", t},
                                {"reached", false}};
            for (const nlohmann::json* r : run)
                if ((*r)["eta_true"].get<double>() <= t) {
                    for (const char* f : {"rays", "samples", "bricks_decompressed", "seconds", "eta_true", "iteration"})
                        e[f] = (*r)[f];
                    e["reached"] = true;
                    break;
                }
            table.push_back(e);
        }
    }
    // Ratios to uniform (same scene, integrator and target).
    for (auto& e : table) {
        if (!e["reached"].get<bool>()) continue;
        for (const auto& u : table)
            if (u["method"] == "uniform" && u["scene"] == e["scene"] && u["integrator"] == e["integrator"] &&
                u["target"] == e["target"] && u["reached"].get<bool>()) {
                e["rays_vs_uniform"] = e["rays"].get<double>() / std::max(1.0, u["rays"].get<double>());
                e["seconds_vs_uniform"] = e["seconds"].get<double>() / std::max(1e-9, u["seconds"].get<double>());
                break;
            }
    }
    return table;
}

std::string fmt(double v, const char* f = "%.3g")
{
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

std::string machineLine(const std::string& glRenderer)
{
    std::string cpu = "unknown CPU";
    int cores = 0;
    std::ifstream in("/proc/cpuinfo");
    for (std::string line; std::getline(in, line);) {
        if (line.rfind("processor", 0) == 0) ++cores;
        if (cores == 1 && line.rfind("model name", 0) == 0) cpu = line.substr(line.find(':') + 2);
    }
    return cpu + ", " + std::to_string(cores) + " cores, " + glRenderer;
}

std::string today()
{
    std::time_t t = std::time(nullptr);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%d %H:%M UTC", std::gmtime(&t));
    return b;
}

}  // namespace

nlohmann::json runBenchSuite(const BenchOptions& opt)
{
    const Suite suite = loadSuite(opt.suite);
    fs::create_directories(opt.out);
    fs::create_directories(fs::path(opt.out) / "images");
    const auto tSuite = Clock::now();
    std::vector<nlohmann::json> rows, sweepRows;
    nlohmann::json scenesJson = nlohmann::json::array();
    std::string glRenderer = "unknown GL";
    const double equalTarget = 1e-2;

    for (const SceneEntry& entry : suite.scenes) {
        checkInterrupt();
        if (entry.store && !entry.store->source.empty() && !fs::exists(entry.store->source) && entry.optional) {
            std::fprintf(stderr, "bench: skipping %s (%s is not installed)\n", entry.name.c_str(), entry.store->source.c_str());
            scenesJson.push_back({{"name", entry.name}, {"skipped", entry.store->source + " is not installed"}});
            continue;
        }
        Scene scene = Scene::load(entry.sceneFile);
        scene.width = entry.width;
        scene.height = entry.height;
        std::string codec = "in core";
        if (entry.store) {
            scene.volume.kind = VolumeSource::Kind::Store;
            scene.volume.store = ensureStore(*entry.store, opt.cache, opt.refresh, opt.progress);
            codec = entry.store->codec;
        } else if (scene.volume.kind == VolumeSource::Kind::Store) {
            codec = codecName(BrickStore::open(scene.volume.store)->info().codec);
        }
        nlohmann::json refInfo;
        const Image reference = ensureReference(scene, slug(entry.name), suite.referenceStep, opt.cache, opt.refresh,
                                                opt.progress, refInfo);
        writePng(reference, (fs::path(opt.out) / "images" / (slug(entry.name) + "_reference.png")).string());
        const std::size_t pixels = std::size_t(scene.width) * std::size_t(scene.height);

        auto ctx = gl::createHeadlessContext(gl::ContextKind::Auto);
        glRenderer = ctx->renderer();
        std::size_t equalRays = 0;  // fem's rays at eta_true <= 1e-2: the reconstructions compared side by side
        nlohmann::json sideBySide = nlohmann::json::array();
        for (const RunConfig& cfg : configsOf(suite, entry)) {
            Scene sc = scene;
            IntegratorSettings& in = sc.settings.integrator;
            if (cfg.integrator->kind) in.kind = *cfg.integrator->kind;
            if (cfg.integrator->step) in.step = *cfg.integrator->step;
            if (cfg.integrator->tolerance) in.tolerance = *cfg.integrator->tolerance;
            if (cfg.integrator->hMin) in.hMin = *cfg.integrator->hMin;
            if (cfg.integrator->hMax) in.hMax = *cfg.integrator->hMax;
            in.validate();
            const std::string integrator = in.kind == IntegratorKind::Fixed ? "fixed step " + fmt(in.step)
                                                                             : "step-doubling tol " + fmt(in.tolerance);
            SamplerOptions so;
            so.estimator = cfg.estimator;
            so.m = cfg.m;
            so.initialCell = cfg.initialCell;
            so.tolerance = 0;  // the harness stops on the true error; the sampler runs to pixel accuracy
            so.maxRays = std::uint64_t(std::ceil(suite.maxRaysPerPixel * double(pixels)));
            so.validate();
            OutOfCoreOptions budgets;
            budgets.gpuBudgetBytes = std::size_t(entry.gpuMiB * double(1 << 20));
            budgets.hostBudgetBytes = std::size_t(entry.hostMiB * double(1 << 20));
            ProgressiveRender pr(so, false, budgets);
            pr.begin(sc, sc.camera);
            double raycast = 0, estimate = 0, mark = 0;
            bool savedEqual = false;
            while (!pr.done()) {
                checkInterrupt();
                IterationStats st = pr.step();
                raycast += st.raycastSeconds;
                estimate += st.estimateSeconds;
                mark += st.markSeconds;
                Image recon = samplerImage(pr.sampler());
                const double trueEta = imageError(recon, reference).etaRel;
                nlohmann::json r = {{"suite", suite.name}, {"scene", entry.name}, {"config", cfg.label},
                                    {"method", estimatorName(cfg.estimator)},
                                    {"m", cfg.estimator == Estimator::Uniform ? nlohmann::json(nullptr) : nlohmann::json(cfg.m)},
                                    {"initial_cell", pr.sampler().initialCell()}, {"integrator", integrator},
                                    {"codec", codec}, {"gpu_budget_mib", entry.store ? nlohmann::json(entry.gpuMiB) : nullptr},
                                    {"host_budget_mib", entry.store ? nlohmann::json(entry.hostMiB) : nullptr},
                                    {"width", sc.width}, {"height", sc.height}, {"iteration", st.iteration},
                                    {"rays", st.rays}, {"samples", st.samples}, {"seconds_raycast", raycast},
                                    {"seconds_estimate", estimate}, {"seconds_mark", mark},
                                    {"seconds", raycast + estimate + mark}, {"eta_est", st.etaRel}, {"eta_true", trueEta},
                                    {"effectivity", trueEta > 0 ? nlohmann::json(st.etaRel / trueEta) : nlohmann::json(nullptr)}};
                if (const BrickedRaycaster* br = pr.outOfCore()) {
                    r["bricks_loaded"] = br->stats().bricksLoaded;
                    r["bricks_decompressed"] = br->stats().hostMisses;
                    r["bytes_decompressed"] = br->stats().bytesDecompressed;
                } else {
                    r["bricks_loaded"] = r["bricks_decompressed"] = r["bytes_decompressed"] = 0;
                }
                rows.push_back(r);
                if (opt.progress)
                    std::fprintf(stderr, "bench: %s / %s: iteration %d, %llu rays, eta_true %.3g, eta_est %.3g\n",
                                 entry.name.c_str(), cfg.label.c_str(), st.iteration, (unsigned long long)st.rays, trueEta,
                                 st.etaRel);
                // The reconstruction at (about) fem's ray count for 1e-2, next to its error map.
                const bool firstFem = cfg.estimator == Estimator::Fem && equalRays == 0;
                // A run ends at the smallest target, at pixel accuracy or the ray budget, or when the
                // sampler's estimate is far below every target: the reconstruction then equals the
                // kernel's own per-pixel image wherever it refines, and the true error left is the
                // integrator's, which more rays cannot reduce.
                const bool converged = st.etaRel <= 0.01 * suite.targets.back();
                const bool ending = trueEta <= suite.targets.back() || pr.done() || converged;
                if (!savedEqual && ((firstFem && (trueEta <= equalTarget || ending)) ||
                                    (!firstFem && equalRays > 0 && (st.rays >= equalRays || ending)))) {
                    if (firstFem) equalRays = std::size_t(st.rays);
                    const std::string base = slug(entry.name) + "_" + slug(cfg.label);
                    writePng(recon, (fs::path(opt.out) / "images" / (base + "_equal_rays.png")).string());
                    writePng(errorMap(recon, reference), (fs::path(opt.out) / "images" / (base + "_equal_rays_error.png")).string());
                    sideBySide.push_back({{"config", cfg.label}, {"rays", st.rays}, {"eta_true", trueEta},
                                          {"image", "images/" + base + "_equal_rays.png"},
                                          {"error", "images/" + base + "_equal_rays_error.png"}});
                    savedEqual = true;
                }
                if (ending) break;
            }
        }

        // Step doubling: integration tolerance against error and samples, every pixel.
        if (std::find(suite.sweepScenes.begin(), suite.sweepScenes.end(), entry.name) != suite.sweepScenes.end()) {
            ctx.reset();  // renderScene makes its own context
            for (double tol : suite.sweepTolerances) {
                checkInterrupt();
                Scene sc = scene;
                sc.settings.integrator.kind = IntegratorKind::StepDoubling;
                sc.settings.integrator.tolerance = tol;
                if (suite.sweepHMax) sc.settings.integrator.hMax = *suite.sweepHMax;
                sc.settings.integrator.validate();
                RenderOptions ro;
                ro.progress = false;
                ro.gpuBudgetMiB = std::size_t(std::ceil(entry.gpuMiB));
                ro.hostBudgetMiB = std::size_t(std::ceil(entry.hostMiB));
                RenderReport rep = renderScene(sc, ro);
                const double eta = imageError(rep.image, reference).etaRel;
                sweepRows.push_back({{"suite", suite.name}, {"scene", entry.name}, {"tolerance", tol},
                                     {"samples", rep.summary["samples"]}, {"rays", rep.summary["rays"]},
                                     {"seconds", rep.summary["seconds"]["raycast"]}, {"eta_true", eta}});
                if (opt.progress)
                    std::fprintf(stderr, "bench: %s step doubling tol %g: %llu samples, eta_true %.3g\n", entry.name.c_str(),
                                 tol, rep.summary["samples"].get<unsigned long long>(), eta);
            }
        }
        scenesJson.push_back({{"name", entry.name}, {"scene", entry.sceneFile}, {"width", scene.width},
                              {"height", scene.height}, {"volume", scene.toJson()["volume"]}, {"reference", refInfo},
                              {"equal_rays", sideBySide}});
    }

    // Outputs: rows, tables, meta, then the plots.
    const nlohmann::json table = costTable(rows, suite.targets);
    nlohmann::json meta = {{"suite", suite.name}, {"suite_file", suite.file}, {"date", today()},
                           {"machine", machineLine(glRenderer)}, {"targets", suite.targets},
                           {"reference_step", suite.referenceStep}, {"seconds", secondsSince(tSuite)}, {"scenes", scenesJson}};
    writeTextAtomically((fs::path(opt.out) / "rows.json").string(), nlohmann::json(rows).dump(1) + "\n");
    writeTextAtomically((fs::path(opt.out) / "rows.csv").string(), toCsv(rows, kColumns));
    writeTextAtomically((fs::path(opt.out) / "sweep.csv").string(),
              toCsv(sweepRows, {"suite", "scene", "tolerance", "rays", "samples", "seconds", "eta_true"}));
    writeTextAtomically((fs::path(opt.out) / "summary.csv").string(),
              toCsv(std::vector<nlohmann::json>(table.begin(), table.end()),
                    {"scene", "config", "method", "integrator", "target", "reached", "iteration", "rays", "samples",
                     "bricks_decompressed", "seconds", "eta_true", "rays_vs_uniform", "seconds_vs_uniform"}));
    writeTextAtomically((fs::path(opt.out) / "meta.json").string(), meta.dump(2) + "\n");

    std::ostringstream md;
    md << "# What accuracy costs: " << suite.name << "\n\n"
       << "Machine: " << meta["machine"].get<std::string>() << ". Date: " << meta["date"].get<std::string>()
       << ". Suite: `" << suite.file << "`, " << fmt(secondsSince(tSuite), "%.0f") << " s.\n\n"
       << "Each method runs until its true η_rel (against the reference: every pixel, fixed step "
       << fmt(suite.referenceStep) << ", full level of detail) reaches each target; — where it never did"
       << " (within " << fmt(suite.maxRaysPerPixel) << " ray(s) per pixel, or below the integrator's own error).\n\n"
       << "| scene | method | target η_rel | rays | samples | bricks decompressed | seconds | rays / uniform | seconds / uniform |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& e : table) {
        md << "| " << e["scene"].get<std::string>() << " | " << e["config"].get<std::string>() << " | "
           << fmt(e["target"].get<double>()) << " | ";
        if (!e["reached"].get<bool>()) {
            md << "— | — | — | — | — | — |\n";
            continue;
        }
        md << e["rays"].get<std::uint64_t>() << " | " << e["samples"].get<std::uint64_t>() << " | "
           << e["bricks_decompressed"].get<std::uint64_t>() << " | " << fmt(e["seconds"].get<double>(), "%.2f") << " | "
           << (e.contains("rays_vs_uniform") ? fmt(e["rays_vs_uniform"].get<double>(), "%.2f") : "—") << " | "
           << (e.contains("seconds_vs_uniform") ? fmt(e["seconds_vs_uniform"].get<double>(), "%.2f") : "—") << " |\n";
    }
    if (!sweepRows.empty()) {
        md << "\n## Step doubling: integration tolerance against error and samples (every pixel)\n\n"
           << "| scene | tolerance | samples | samples per ray | true η_rel | seconds |\n|---|---|---|---|---|---|\n";
        for (const auto& r : sweepRows)
            md << "| " << r["scene"].get<std::string>() << " | " << fmt(r["tolerance"].get<double>()) << " | "
               << r["samples"].get<std::uint64_t>() << " | "
               << fmt(r["samples"].get<double>() / std::max(1.0, r["rays"].get<double>()), "%.1f") << " | "
               << fmt(r["eta_true"].get<double>()) << " | " << fmt(r["seconds"].get<double>(), "%.2f") << " |\n";
    }
    // Effectivity: estimated over true error, over every iteration of each method.
    md << "\n## Effectivity index (estimated / true η_rel)\n\n| scene | method | min | median | max |\n|---|---|---|---|---|\n";
    std::map<std::string, std::vector<double>> eff;
    std::vector<std::string> effOrder;
    for (const auto& r : rows) {
        if (r["effectivity"].is_null()) continue;
        std::string k = r["scene"].get<std::string>() + " | " + r["config"].get<std::string>();
        if (!eff.count(k)) effOrder.push_back(k);
        eff[k].push_back(r["effectivity"].get<double>());
    }
    for (const std::string& k : effOrder) {
        auto v = eff[k];
        std::sort(v.begin(), v.end());
        md << "| " << k << " | " << fmt(v.front()) << " | " << fmt(v[v.size() / 2]) << " | " << fmt(v.back()) << " |\n";
    }
    writeTextAtomically((fs::path(opt.out) / "summary.md").string(), md.str());

    nlohmann::json summary = {{"meta", meta}, {"rows", rows.size()}, {"cost", table}, {"sweep", sweepRows},
                              {"outputs", {"rows.csv", "rows.json", "summary.md", "summary.csv", "sweep.csv", "meta.json"}}};
    if (opt.plots) {
        const std::string script = (fs::path(gl::shaderDirectory()).parent_path() / "tools" / "bench_plots.py").string();
        const std::string cmd = "/usr/bin/python3 '" + script + "' '" + opt.out + "'";
        const int rc = std::system(cmd.c_str());
        summary["plots"] = rc == 0;
        if (rc != 0) std::fprintf(stderr, "bench: the plots failed (%s exited with %d); the tables are written\n", script.c_str(), rc);
    }
    return summary;
}

}  // namespace brickcast::app
