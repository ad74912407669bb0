// SPDX-License-Identifier: MIT
// Scene files (docs/scenes.md): a JSON document naming the volume source, transfer function,
// camera, image size, integrator, background and optical effects. Parsing is strict: unknown keys
// and wrong types are errors naming the JSON path and what was expected.
#pragma once

#include "sources/raw_reader.h"
#include "sources/volume.h"
#include "store/gpu_codec.h"
#include "render/camera.h"
#include "render/mesh_set.h"
#include "render/render_settings.h"
#include "render/transfer_function.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace brickcast {

struct VolumeSource {
    enum class Kind { Generator, Raw, Store } kind = Kind::Generator;
    std::string generator = "marschner-lobb";
    Dims dims{64, 64, 64};
    ValueType type = ValueType::F32;
    std::array<double, 3> spacing{1, 1, 1};
    RawSpec raw;  ///< for Kind::Raw (path resolved against the scene file's folder)
    std::string store;         ///< for Kind::Store: the brick store (resolved like raw paths)
    std::string lod = "full";  ///< for Kind::Store: "full" or "footprint"
    /// For Kind::Store: the form bricks take on the GPU (store/gpu_codec.h), decoded there; the
    /// store must carry its payloads (convert --gpu-codec).
    GpuCodec gpuCodec;
    GpuDecode gpuDecode = GpuDecode::Cached;  ///< for a codec other than raw: how the GPU decodes it
    /// Cached decoding: the share of the GPU budget for decoded (float) slots; the rest holds
    /// payloads. Larger: fewer passes, fewer bricks on the GPU.
    double gpuDecodedShare = kDefaultDecodedShare;

    /// The whole volume in core (a store: its level 0, for the CPU reference and small stores).
    /// @throw IoError / FormatError / ValueError from the reader or generator.
    Volume load() const;
};

struct Scene {
    VolumeSource volume;
    TransferFunction transferFunction;
    Camera camera;
    int width = 256, height = 256;
    RenderSettings settings;
    /// Meshes shown with the volume (settings.effects.meshes is set where there are any).
    std::vector<MeshSpec> meshes;

    static constexpr int kMaxImageSize = 16384;

    /// @throw IoError if unreadable, FormatError naming the file and JSON path of any problem.
    static Scene load(const std::string& path);
    /// @param file the name used in errors; @param baseDir the folder relative paths resolve
    /// against.
    static Scene parse(const nlohmann::json& doc, const std::string& file,
                       const std::string& baseDir);

    /// The document that parses back to this scene (paths as stored).
    nlohmann::json toJson() const;
};

/// The built-in default scene: Marschner-Lobb 64^3 f32, shaded, step doubling, 512x512.
Scene defaultScene();

/// A camera looking at the unit volume box from a three-quarter view, framing all of it.
Camera defaultCamera();

}  // namespace brickcast
