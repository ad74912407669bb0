// SPDX-License-Identifier: MIT
#include "app/bench_suite.h"

#include "core/error.h"
#include "core/json_reader.h"
#include "scene/scene.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

namespace brickcast::app::bench {

namespace fs = std::filesystem;

namespace {

std::vector<long long> intList(const JsonObject& o, const std::string& key, long long lo,
                               long long hi, std::vector<long long> fallback)
{
    if (!o.has(key)) return fallback;
    const nlohmann::json& v = o.raw(key);
    std::vector<long long> out;
    if (!v.is_array() || v.empty())
        o.fail(key, "expected a non-empty array of integers, got " + v.dump());
    for (const auto& e : v) {
        if (!e.is_number_integer() || e.get<long long>() < lo || e.get<long long>() > hi)
            o.fail(key, "expected integers in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                            "], got " + v.dump());
        out.push_back(e.get<long long>());
    }
    return out;
}

std::vector<double> numberList(const JsonObject& o, const std::string& key, double lo, double hi,
                               std::vector<double> fallback)
{
    if (!o.has(key)) return fallback;
    const nlohmann::json& v = o.raw(key);
    std::vector<double> out;
    if (!v.is_array() || v.empty())
        o.fail(key, "expected a non-empty array of numbers, got " + v.dump());
    for (const auto& e : v) {
        if (!e.is_number() || !(e.get<double>() > lo) || e.get<double>() > hi)
            o.fail(key, "expected numbers in (" + std::to_string(lo) + ", " + std::to_string(hi) +
                            "], got " + v.dump());
        out.push_back(e.get<double>());
    }
    return out;
}

std::string resolve(const std::string& dir, const std::string& path)
{
    fs::path p(path);
    return p.is_absolute() ? path : (fs::path(dir) / p).lexically_normal().string();
}

SceneEntry parseScene(const JsonObject& o, const Suite& s)
{
    SceneEntry e;
    e.name = o.string("name");
    e.sceneFile = resolve(s.dir, o.string("scene"));
    e.optional = o.boolean("optional", false);
    e.width = int(o.integer("width", 1, Scene::kMaxImageSize, s.width));
    e.height =
        int(o.integer("height", 1, Scene::kMaxImageSize, o.has("width") ? e.width : s.height));
    e.gpuMiB = o.number("gpu_budget_mib", 512);
    e.hostMiB = o.number("host_budget_mib", 1024);
    e.m = intList(o, "m", 1, 1ll << 40, {});
    if (!(e.gpuMiB > 0) || !(e.hostMiB > 0))
        o.fail("gpu_budget_mib", "budgets must be positive MiB");
    if (o.has("store")) {
        JsonObject so = o.object("store");
        StoreSpec st;
        st.generate = so.string("generate", "");
        st.source = so.has("source") ? resolve(s.dir, so.string("source")) : "";
        if (st.generate.empty() == st.source.empty())
            so.fail("generate", "give exactly one of generate or source");
        st.brickSize = int(so.integer("brick_size", 4, 256, 32));
        // zfp's 4^3 blocks fit bricks of B + 2 * 2 voxels without padding (docs/brick-store.md).
        const bool zfp = std::any_of(s.gpuCodecs.begin(), s.gpuCodecs.end(),
                                     [](const GpuCodecEntry& g) { return g.codec.kind == GpuCodec::Kind::Zfp; });
        st.apron = int(so.integer("apron", 1, 2, zfp ? 2 : 1));
        for (const GpuCodecEntry& g : s.gpuCodecs)
            if (!g.codec.raw() && std::none_of(st.gpuCodecs.begin(), st.gpuCodecs.end(),
                                               [&](const GpuCodec& c) { return c.name() == g.codec.name(); }))
                st.gpuCodecs.push_back(g.codec);
        st.codec = so.choice("codec", {"blosc", "zip", "none"}, "blosc");
        so.finish({"generate", "source", "brick_size", "apron", "codec"});
        e.store = st;
    }
    o.finish({"name", "scene", "store", "optional", "width", "height", "gpu_budget_mib",
              "host_budget_mib", "m"});
    for (const SceneEntry& other : s.scenes)
        if (other.name == e.name) o.fail("name", "scene name '" + e.name + "' is used twice");
    return e;
}

MethodEntry parseMethod(const JsonObject& o)
{
    MethodEntry m;
    m.estimator = parseEstimator(o.choice("method", {"fem", "levoy", "uniform"}));
    m.m = intList(o, "m", 1, 1ll << 40, m.m);
    m.initialCell = intList(o, "initial_cell", 0, 4096, m.initialCell);
    o.finish({"method", "m", "initial_cell"});
    return m;
}

IntegratorEntry parseIntegrator(const JsonObject& o)
{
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
    return ie;
}

GpuCodecEntry parseGpuCodec(const JsonObject& o)
{
    GpuCodecEntry g;
    const std::string name = o.string("codec");
    try {
        g.codec = GpuCodec::parse(name);
        if (o.has("decode")) g.decode = parseGpuDecode(o.string("decode"));
    } catch (const ValueError& e) {
        o.fail(o.has("decode") ? "decode" : "codec", e.what());
    }
    o.finish({"codec", "decode"});
    if (g.codec.raw() && o.has("decode")) o.fail("decode", "raw bricks are not decoded");
    g.label = g.codec.raw() ? "raw" : g.codec.name() + " " + gpuDecodeName(g.decode);
    return g;
}

void parseSweep(const JsonObject& o, Suite& s)
{
    s.sweepScenes = o.stringArray("scenes");
    s.sweepTolerances = numberList(o, "tolerances", 0, 1, {});
    if (o.has("h_max")) s.sweepHMax = o.number("h_max");
    o.finish({"scenes", "tolerances", "h_max"});
    for (const std::string& n : s.sweepScenes)
        if (std::none_of(s.scenes.begin(), s.scenes.end(),
                         [&](const SceneEntry& e) { return e.name == n; }))
            o.fail("scenes", "no scene named '" + n + "' in the suite");
}

}  // namespace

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
    if (!(s.referenceStep > 0) || s.referenceStep > 0.1)
        root.fail("reference_step", "expected a step in (0, 0.1]");
    s.targets = numberList(root, "targets", 0, 1, s.targets);
    std::sort(s.targets.rbegin(), s.targets.rend());
    s.maxRaysPerPixel = root.number("max_rays_per_pixel", 1.0);
    if (!(s.maxRaysPerPixel > 0) || s.maxRaysPerPixel > 4)
        root.fail("max_rays_per_pixel", "expected a number in (0, 4]");
    s.strictDataBound = root.boolean("strict_data_bound", false);
    if (root.has("gpu_codecs")) {
        for (const JsonObject& o : root.objectArray("gpu_codecs")) {
            s.gpuCodecs.push_back(parseGpuCodec(o));
            for (std::size_t i = 0; i + 1 < s.gpuCodecs.size(); ++i)
                if (s.gpuCodecs[i].label == s.gpuCodecs.back().label)
                    o.fail("codec", "'" + s.gpuCodecs.back().label + "' is listed twice");
        }
        if (s.gpuCodecs.empty()) root.fail("gpu_codecs", "expected at least one codec (raw: as stored)");
    } else {
        s.gpuCodecs.push_back(GpuCodecEntry{});
    }
    for (const JsonObject& o : root.objectArray("scenes")) s.scenes.push_back(parseScene(o, s));
    if (s.scenes.empty()) root.fail("scenes", "expected at least one scene");
    for (const JsonObject& o : root.objectArray("methods")) s.methods.push_back(parseMethod(o));
    if (s.methods.empty()) root.fail("methods", "expected at least one method");
    if (root.has("integrators")) {
        for (const JsonObject& o : root.objectArray("integrators"))
            s.integrators.push_back(parseIntegrator(o));
    } else {
        s.integrators.push_back(IntegratorEntry{});
    }
    if (root.has("step_doubling_sweep")) parseSweep(root.object("step_doubling_sweep"), s);
    root.finish({"name", "width", "height", "reference_step", "targets", "max_rays_per_pixel", "strict_data_bound",
                 "scenes", "methods", "integrators", "gpu_codecs", "step_doubling_sweep"});
    return s;
}

namespace {
const GpuCodecEntry kRaw;
}  // namespace

std::vector<RunConfig> configsOf(const Suite& s, const SceneEntry& scene)
{
    std::vector<RunConfig> out;
    // Scenes in core have no GPU codecs: they run once, as raw.
    const std::size_t codecs = scene.store ? s.gpuCodecs.size() : 1;
    for (std::size_t g = 0; g < codecs; ++g)
    for (const IntegratorEntry& ie : s.integrators)
        for (const MethodEntry& me : s.methods)
            for (long long m : me.estimator == Estimator::Uniform ? std::vector<long long>{0}
                               : scene.m.empty()                  ? me.m
                                                                  : scene.m)
                for (long long ic : me.initialCell) {
                    const GpuCodecEntry* gpu = scene.store ? &s.gpuCodecs[g] : &kRaw;
                    RunConfig c{estimatorName(me.estimator), me.estimator,
                                m > 0 ? std::size_t(m) : 1000, int(ic), &ie, gpu};
                    if (me.estimator != Estimator::Uniform &&
                        (me.m.size() > 1 || s.methods.size() > 3))
                        c.label += " m=" + std::to_string(m);
                    if (me.initialCell.size() > 1)
                        c.label += " cell=" + (ic ? std::to_string(ic) : std::string("auto"));
                    if (s.integrators.size() > 1) c.label += " [" + ie.label + "]";
                    if (s.gpuCodecs.size() > 1) c.label += " (" + gpu->label + ")";
                    out.push_back(c);
                }
    // fem first: its ray count at 1e-2 sets the equal-ray-count comparison.
    std::stable_sort(out.begin(), out.end(), [](const RunConfig& a, const RunConfig& b) {
        return (a.estimator == Estimator::Fem) > (b.estimator == Estimator::Fem);
    });
    return out;
}

}  // namespace brickcast::app::bench
