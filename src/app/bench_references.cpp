// SPDX-License-Identifier: MIT
#include "app/bench_references.h"

#include "app/render_job.h"
#include "store/brick_store.h"
#include "sources/slice_source.h"
#include "core/error.h"
#include "core/stopwatch.h"
#include "gl/shader.h"
#include "image/image_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace brickcast::app::bench {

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

/// Hash of every shader file: a kernel change invalidates the references.
std::string shaderHash()
{
    std::string all;
    for (const auto& [name, text] : gl::shaderFiles()) all += name + "\n" + text;
    return hashHex(all);
}

}  // namespace

std::string slug(std::string s)
{
    for (char& c : s)
        if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '.') c = '_';
    return s;
}

std::string ensureStore(const StoreSpec& st, const std::string& cache, bool refresh, bool progress)
{
    nlohmann::json key = {{"generate", st.generate},
                          {"brick_size", st.brickSize},
                          {"apron", st.apron},
                          {"codec", st.codec},
                          {"format", kStoreFormatVersion}};
    if (!st.gpuCodecs.empty()) {
        key["gpu_codecs"] = nlohmann::json::array();
        for (const GpuCodec& c : st.gpuCodecs) key["gpu_codecs"].push_back(c.name());
    }
    if (!st.source.empty()) {
        if (!fs::exists(st.source)) throw IoError(st.source + ": no such file");
        key["source"] = st.source;
        key["source_size"] = fs::is_directory(st.source) ? 0 : fs::file_size(st.source);
        key["source_mtime"] = fs::last_write_time(st.source).time_since_epoch().count();
    }
    const std::string stem =
        slug(!st.generate.empty() ? st.generate : fs::path(st.source).filename().string());
    const std::string path =
        (fs::path(cache) / "stores" / (stem + "-" + hashHex(key.dump()) + ".bcs")).string();
    if (fs::exists(fs::path(path) / "manifest.json") && !refresh) return path;
    fs::create_directories(fs::path(path).parent_path());
    std::unique_ptr<SliceSource> src =
        !st.generate.empty() ? openGeneratorSource(st.generate) : openSourceFile(st.source);
    if (!src)
        throw ValueError(st.source +
                         ": the bench reads .nrrd, .nii(.gz), .tif or folders of .tif sources");
    ConvertOptions opt;
    opt.brickSize = st.brickSize;
    opt.apron = st.apron;
    opt.codec = parseCodec(st.codec);
    opt.gpuCodecs = st.gpuCodecs;
    opt.force = true;
    opt.progress = progress;
    if (progress)
        std::fprintf(stderr, "bench: converting %s into %s\n", stem.c_str(), path.c_str());
    convertToStore(*src, path, opt);
    return path;
}

Image ensureReference(const Scene& scene, const std::string& name, double step,
                      const std::string& cache, bool refresh, bool progress, nlohmann::json& info)
{
    Scene ref = scene;
    ref.settings.integrator.kind = IntegratorKind::Fixed;
    ref.settings.integrator.step = step;
    ref.settings.integrator.maxSteps =
        std::max<int>(ref.settings.integrator.maxSteps, int(std::ceil(2.0 / step)) + 16);
    if (ref.volume.kind == VolumeSource::Kind::Store) ref.volume.lod = "full";
    nlohmann::json key = ref.toJson();
    if (ref.volume.kind == VolumeSource::Kind::Store)
        key["store_manifest"] = readText((fs::path(ref.volume.store) / "manifest.json").string());
    key["shaders"] = shaderHash();
    const std::string path =
        (fs::path(cache) / "references" / (name + "-" + hashHex(key.dump()) + ".exr")).string();
    info = {{"path", path}, {"step", step}, {"cached", true}};
    if (fs::exists(path) && !refresh) return readExr(path);
    fs::create_directories(fs::path(path).parent_path());
    RenderOptions opt;  // written below, once it is known to be whole
    opt.progress = progress;
    if (ref.volume.kind == VolumeSource::Kind::Store) {
        // Out of core: its rays walk brick by brick, which llvmpipe's loop budget does not cut
        // short at the reference's fine step (in core it did: BC_FLAG_TRUNCATED).
        opt.gpuBudgetMiB = 1024;
        opt.hostBudgetMiB = 2048;
    }
    if (progress)
        std::fprintf(stderr, "bench: reference for %s (%dx%d, step %g)\n", name.c_str(), ref.width,
                     ref.height, step);
    auto t0 = Clock::now();
    RenderReport r = renderScene(ref, opt);
    const auto truncated = r.summary["rays_truncated"].get<unsigned long long>();
    if (truncated > 0)
        throw ValueError("bench: the reference for " + name + " lost " + std::to_string(truncated) +
                         " rays to the OpenGL driver's loop limit at step " + std::to_string(step) +
                         "; give the suite a larger reference_step, or the scene a store (references of stores "
                         "render out of core)");
    writeOutputs(r.image, {path});
    info["cached"] = false;
    info["seconds"] = secondsSince(t0);
    info["samples"] = r.summary["samples"];
    return r.image;
}

}  // namespace brickcast::app::bench
