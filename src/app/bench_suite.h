// SPDX-License-Identifier: MIT
// The bench harness's suite file (docs/bench.md): scenes (each optionally converted into a brick
// store), sampler methods with their parameters, integrators and the step-doubling sweep; and the
// runs a suite asks for on each scene. Internal to the harness (bench_job.cpp).
#pragma once

#include "render/render_settings.h"
#include "store/gpu_codec.h"
#include "sampler/adaptive_sampler.h"

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace brickcast::app::bench {

struct StoreSpec {
    std::string generate, source;  ///< exactly one
    int brickSize = 32, apron = 1;
    std::string codec = "blosc";
    std::vector<GpuCodec> gpuCodecs;  ///< GPU payloads to write: the suite's codecs but raw
};

struct SceneEntry {
    std::string name, sceneFile;
    std::optional<StoreSpec> store;
    bool optional = false;  ///< skipped when its source file is not installed
    int width = 0, height = 0;
    double gpuMiB = 512, hostMiB = 1024;
    std::vector<long long>
        m;  ///< replaces the methods' m for this scene (large images need larger m)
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

/// A form of the bricks on the GPU and how it is decoded (a store scene's runs are repeated for
/// each; in-core scenes run raw only).
struct GpuCodecEntry {
    GpuCodec codec;
    GpuDecode decode = GpuDecode::Cached;
    std::string label = "raw";  ///< "raw", or the codec and the decoding, e.g. "zfp:8 direct"
};

struct Suite {
    std::string name, file, dir;
    int width = 512, height = 512;
    double referenceStep = 1.0 / 4096;
    std::vector<double> targets{1e-1, 3e-2, 1e-2, 3e-3};  ///< sorted, largest first
    double maxRaysPerPixel = 1.0;
    bool strictDataBound = false;  ///< runs on lossy values bound shading and iso-surfaces too (RenderSettings)
    std::vector<SceneEntry> scenes;
    std::vector<MethodEntry> methods;
    std::vector<IntegratorEntry> integrators;  ///< at least the scene's own
    std::vector<GpuCodecEntry> gpuCodecs;      ///< at least raw
    std::vector<std::string> sweepScenes;
    std::vector<double> sweepTolerances;
    std::optional<double> sweepHMax;
};

/// Reads a suite file; paths in it are relative to its folder.
/// @throw IoError / FormatError naming the file and the JSON path of a bad or unknown field.
Suite loadSuite(const std::string& path);

/// One run of a scene: a method with one m and initial cell, under one integrator, with one GPU
/// codec.
struct RunConfig {
    std::string label;  ///< the method, with what tells it from the suite's other runs
    Estimator estimator;
    std::size_t m;
    int initialCell;
    const IntegratorEntry* integrator;
    const GpuCodecEntry* gpu;
};

/// The runs of @p scene, fem first: its ray count at 1e-2 sets the equal-ray-count comparison.
std::vector<RunConfig> configsOf(const Suite& s, const SceneEntry& scene);

}  // namespace brickcast::app::bench
