// SPDX-License-Identifier: MIT
#include "scene/scene.h"

#include "store/brick_store.h"
#include "sources/generators.h"
#include "core/error.h"
#include "core/json_reader.h"

#include <filesystem>

namespace brickcast {

namespace {

glm::dvec3 toVec(const std::array<double, 3>& a)
{
    return {a[0], a[1], a[2]};
}

nlohmann::json fromVec(const glm::dvec3& v)
{
    return nlohmann::json::array({v.x, v.y, v.z});
}

/// Runs @p f, turning a ValueError into a FormatError at @p obj's path.
template <typename F>
void atPath(const JsonObject& obj, const std::string& key, F&& f)
{
    try {
        f();
    } catch (const ValueError& e) {
        obj.fail(key, e.what());
    }
}

Dims parseDims(const JsonObject& o, const std::string& key)
{
    const nlohmann::json& v = o.raw(key);
    if (!v.is_array() || v.size() != 3)
        o.fail(key, "expected an array of 3 positive integers, got " + v.dump());
    std::size_t d[3];
    for (int i = 0; i < 3; ++i) {
        if (!v[i].is_number_integer() || v[i].get<long long>() < 1)
            o.fail(key, "expected an array of 3 positive integers, got " + v.dump());
        d[i] = v[i].get<std::size_t>();
    }
    Dims dims{d[0], d[1], d[2]};
    atPath(o, key, [&] { checkedVoxelCount(dims, 4, "dims"); });
    return dims;
}

std::string resolvePath(const std::string& path, const std::string& baseDir)
{
    std::filesystem::path p(path);
    return p.is_absolute() || baseDir.empty() ? path : (std::filesystem::path(baseDir) / p).string();
}

VolumeSource parseVolume(const JsonObject& o, const std::string& baseDir)
{
    VolumeSource src;
    if (int(o.has("generator")) + int(o.has("raw")) + int(o.has("store")) != 1)
        o.fail("", "expected exactly one of 'generator', 'raw' or 'store'");
    auto resolve = [&](const std::string& path) { return resolvePath(path, baseDir); };
    if (o.has("store")) {
        src.kind = VolumeSource::Kind::Store;
        src.store = resolve(o.string("store"));
        src.lod = o.choice("lod", {"full", "footprint"}, "full");
        try {
            src.gpuCodec = GpuCodec::parse(o.string("gpu_codec", "raw"));
        } catch (const ValueError& e) {
            o.fail("gpu_codec", e.what());
        }
        src.gpuDecode = parseGpuDecode(o.choice("gpu_decode", {"cached", "direct"}, "cached"));
        src.gpuDecodedShare = o.number("gpu_decoded_share", kDefaultDecodedShare);
        if (!(src.gpuDecodedShare > 0 && src.gpuDecodedShare < 1))
            o.fail("gpu_decoded_share", "expected a share of the GPU budget in (0, 1), e.g. 0.125");
        o.finish({"store", "lod", "gpu_codec", "gpu_decode", "gpu_decoded_share"});
        return src;
    }
    if (o.has("spacing")) {
        src.spacing = o.vector<3>("spacing");
        for (double s : src.spacing)
            if (!(s > 0)) o.fail("spacing", "expected 3 positive numbers");
    }
    if (o.has("generator")) {
        src.type = parseValueType(o.choice("type", {"u8", "u16", "f32"}, "f32"));
        src.kind = VolumeSource::Kind::Generator;
        src.generator = o.choice("generator", generatorNames());
        src.dims =
            o.has("dims") ? parseDims(o, "dims") : makeGenerator(src.generator)->defaultDims();
        o.finish({"generator", "dims", "type", "spacing"});
        return src;
    }
    src.kind = VolumeSource::Kind::Raw;
    src.raw.path = resolve(o.string("raw"));
    src.raw.dims = src.dims = parseDims(o, "dims");
    // Raw files may also hold signed 16-bit values (stored as f32).
    std::string rt = o.choice("type", {"u8", "u16", "i16", "f32"}, "u8");
    src.raw.type = parseRawType(rt);
    src.type = rt == "u8" ? ValueType::U8 : rt == "u16" ? ValueType::U16 : ValueType::F32;
    src.raw.endian =
        o.choice("endian", {"little", "big"}, "little") == "big" ? Endian::Big : Endian::Little;
    src.raw.offset = std::size_t(o.integer("offset", 0, (1LL << 40), 0));
    src.raw.spacing = src.spacing;
    o.finish({"raw", "dims", "type", "endian", "offset", "spacing"});
    return src;
}

MeshSpec parseMesh(const JsonObject& m, const std::string& baseDir)
{
    MeshSpec spec;
    spec.source = resolvePath(m.string("source"), baseDir);
    spec.color = m.vector<3>("color", spec.color);
    for (double c : spec.color)
        if (!(c >= 0)) m.fail("color", "expected 3 non-negative numbers");
    spec.opacity = m.number("opacity", spec.opacity);
    if (!(spec.opacity > 0 && spec.opacity <= 1)) m.fail("opacity", "expected a number in (0, 1]");
    if (m.has("level")) {
        const nlohmann::json& level = m.raw("level");
        if (level.is_string()) {
            spec.footprint = m.choice("level", {"full", "footprint"}) == "footprint";
            spec.level = 0;
        } else {
            spec.level = int(m.integer("level", 0, 31));
        }
    }
    spec.visible = m.boolean("visible", spec.visible);
    m.finish({"source", "color", "opacity", "level", "visible"});
    return spec;
}

TransferFunction parseTf(const JsonObject& o)
{
    std::vector<TfPoint> pts;
    for (const JsonObject& p : o.objectArray("points")) {
        TfPoint tp;
        tp.value = p.number("value");
        tp.emission = p.vector<3>("emission", {0, 0, 0});
        tp.absorption = p.number("absorption", 0);
        p.finish({"value", "emission", "absorption"});
        pts.push_back(tp);
    }
    o.finish({"points"});
    TransferFunction tf;
    atPath(o, "points", [&] { tf = TransferFunction(pts); });
    return tf;
}

Camera parseCamera(const JsonObject& o)
{
    Camera c = defaultCamera();
    c.projection =
        o.choice("projection", {"perspective", "orthographic"}, "perspective") == "perspective"
            ? Projection::Perspective
            : Projection::Orthographic;
    c.position = toVec(o.vector<3>("position", {c.position.x, c.position.y, c.position.z}));
    c.lookAt = toVec(o.vector<3>("look_at", {c.lookAt.x, c.lookAt.y, c.lookAt.z}));
    c.up = toVec(o.vector<3>("up", {c.up.x, c.up.y, c.up.z}));
    if (c.projection == Projection::Perspective) {
        c.fovY = o.number("fov_y", c.fovY);
    } else {
        c.orthoHeight = o.number("height", c.orthoHeight);
    }
    o.finish({"projection", "position", "look_at", "up", "fov_y", "height"});
    atPath(o, "", [&] { c.validate(); });
    return c;
}

IntegratorSettings parseIntegrator(const JsonObject& o)
{
    IntegratorSettings in;
    in.kind = o.choice("method", {"fixed", "step-doubling"}, "fixed") == "fixed"
                  ? IntegratorKind::Fixed
                  : IntegratorKind::StepDoubling;
    in.step = o.number("step", in.step);
    in.termination = o.number("termination", in.termination);
    in.maxSteps = int(o.integer("max_steps", 1, 1 << 24, in.maxSteps));
    if (in.kind == IntegratorKind::StepDoubling) {
        in.tolerance = o.number("tolerance", in.tolerance);
        in.hMin = o.number("h_min", in.hMin);
        in.hMax = o.number("h_max", in.hMax);
    }
    o.finish({"method", "step", "termination", "max_steps", "tolerance", "h_min", "h_max"});
    atPath(o, "", [&] { in.validate(); });
    return in;
}

}  // namespace

Volume VolumeSource::load() const
{
    if (kind == Kind::Raw) return readRaw(raw);
    if (kind == Kind::Store) return readStoreLevel(*BrickStore::open(store), 0);
    return generateVolume(generator, dims, type, spacing);
}

Camera defaultCamera()
{
    Camera c;
    c.projection = Projection::Perspective;
    c.position = {1.3, 0.9, 1.7};
    c.lookAt = {0, 0, 0};
    c.up = {0, 1, 0};
    c.fovY = 38;
    return c;
}

Scene Scene::load(const std::string& path)
{
    nlohmann::json doc = readJsonFile(path);
    return parse(doc, path, std::filesystem::path(path).parent_path().string());
}

Scene Scene::parse(const nlohmann::json& doc, const std::string& file, const std::string& baseDir)
{
    JsonObject root(doc, file, "");
    Scene s;
    s.camera = defaultCamera();
    s.volume = parseVolume(root.object("volume"), baseDir);
    s.transferFunction = parseTf(root.object("transfer_function"));
    if (root.has("camera")) s.camera = parseCamera(root.object("camera"));
    if (root.has("image")) {
        JsonObject im = root.object("image");
        s.width = int(im.integer("width", 1, kMaxImageSize));
        s.height = int(im.integer("height", 1, kMaxImageSize));
        im.finish({"width", "height"});
    }
    if (root.has("integrator")) s.settings.integrator = parseIntegrator(root.object("integrator"));
    if (root.has("background")) {
        auto bg = root.vector<3>("background");
        for (double c : bg)
            if (!(c >= 0)) root.fail("background", "expected 3 non-negative numbers");
        s.settings.background = bg;
    }
    if (root.has("filter")) {
        std::string name = root.string("filter");
        atPath(root, "filter", [&] { s.settings.filter = parseFilter(name); });
    }
    if (root.has("effects")) {
        std::vector<std::string> names = root.stringArray("effects");
        atPath(root, "effects", [&] { s.settings.effects = parseEffects(names); });
    }
    if (root.has("shading")) {
        JsonObject o = root.object("shading");
        ShadingSettings& sh = s.settings.shading;
        sh.ambient = o.number("ambient", sh.ambient);
        sh.diffuse = o.number("diffuse", sh.diffuse);
        sh.specular = o.number("specular", sh.specular);
        sh.shininess = o.number("shininess", sh.shininess);
        sh.gradientReference = o.number("gradient_reference", sh.gradientReference);
        o.finish({"ambient", "diffuse", "specular", "shininess", "gradient_reference"});
        atPath(root, "shading", [&] { sh.validate(); });
    }
    if (root.has("iso_surface")) {
        JsonObject o = root.object("iso_surface");
        IsoSettings& iso = s.settings.iso;
        iso.value = o.number("value", iso.value);
        iso.color = o.vector<3>("color", iso.color);
        iso.refineSteps = int(o.integer("refine_steps", 0, 40, iso.refineSteps));
        o.finish({"value", "color", "refine_steps"});
        atPath(root, "iso_surface", [&] { iso.validate(); });
    }
    if (root.has("meshes"))
        for (const JsonObject& m : root.objectArray("meshes")) s.meshes.push_back(parseMesh(m, baseDir));
    // A scene's meshes are its meshes effect.
    if (s.settings.effects.meshes && s.meshes.empty())
        root.fail("effects", "names 'meshes', but the scene lists no \"meshes\"");
    s.settings.effects.meshes = !s.meshes.empty();
    root.finish({"volume", "transfer_function", "camera", "image", "integrator", "background",
                 "filter", "effects", "shading", "iso_surface", "meshes"});
    return s;
}

nlohmann::json Scene::toJson() const
{
    nlohmann::json j;
    nlohmann::json v;
    if (volume.kind == VolumeSource::Kind::Store) {
        j["volume"] = {{"store", volume.store}, {"lod", volume.lod}, {"gpu_codec", volume.gpuCodec.name()},
                       {"gpu_decode", gpuDecodeName(volume.gpuDecode)}, {"gpu_decoded_share", volume.gpuDecodedShare}};
    } else if (volume.kind == VolumeSource::Kind::Generator) {
        v["generator"] = volume.generator;
        v["type"] = valueTypeName(volume.type);
    } else {
        v["raw"] = volume.raw.path;
        const char* rt[] = {"u8", "u16", "i16", "f32"};
        v["type"] = rt[int(volume.raw.type)];
        v["endian"] = volume.raw.endian == Endian::Big ? "big" : "little";
        v["offset"] = volume.raw.offset;
    }
    if (volume.kind != VolumeSource::Kind::Store) {
        v["dims"] = {volume.dims.x, volume.dims.y, volume.dims.z};
        v["spacing"] = volume.spacing;
        j["volume"] = v;
    }
    nlohmann::json pts = nlohmann::json::array();
    for (const TfPoint& p : transferFunction.points())
        pts.push_back({{"value", p.value}, {"emission", p.emission}, {"absorption", p.absorption}});
    j["transfer_function"] = {{"points", pts}};
    nlohmann::json cam = {
        {"projection",
         camera.projection == Projection::Perspective ? "perspective" : "orthographic"},
        {"position", fromVec(camera.position)},
        {"look_at", fromVec(camera.lookAt)},
        {"up", fromVec(camera.up)}};
    if (camera.projection == Projection::Perspective)
        cam["fov_y"] = camera.fovY;
    else
        cam["height"] = camera.orthoHeight;
    j["camera"] = cam;
    j["image"] = {{"width", width}, {"height", height}};
    const IntegratorSettings& in = settings.integrator;
    nlohmann::json integ = {
        {"method", in.kind == IntegratorKind::Fixed ? "fixed" : "step-doubling"},
        {"step", in.step},
        {"termination", in.termination},
        {"max_steps", in.maxSteps}};
    if (in.kind == IntegratorKind::StepDoubling) {
        integ["tolerance"] = in.tolerance;
        integ["h_min"] = in.hMin;
        integ["h_max"] = in.hMax;
    }
    j["integrator"] = integ;
    j["background"] = settings.background;
    j["filter"] = filterName(settings.filter);
    j["effects"] = effectNames(settings.effects);
    const ShadingSettings& sh = settings.shading;
    j["shading"] = {{"ambient", sh.ambient},
                    {"diffuse", sh.diffuse},
                    {"specular", sh.specular},
                    {"shininess", sh.shininess},
                    {"gradient_reference", sh.gradientReference}};
    j["iso_surface"] = {{"value", settings.iso.value},
                        {"color", settings.iso.color},
                        {"refine_steps", settings.iso.refineSteps}};
    if (!meshes.empty()) {
        nlohmann::json list = nlohmann::json::array();
        for (const MeshSpec& m : meshes)
            list.push_back({{"source", m.source},
                            {"color", m.color},
                            {"opacity", m.opacity},
                            {"level", m.footprint ? nlohmann::json("footprint") : nlohmann::json(m.level)},
                            {"visible", m.visible}});
        j["meshes"] = list;
    }
    return j;
}

Scene defaultScene()
{
    Scene s;
    s.volume.kind = VolumeSource::Kind::Generator;
    s.volume.generator = "marschner-lobb";
    s.volume.dims = {64, 64, 64};
    s.volume.type = ValueType::F32;
    // A thin shell around 0.5 (the classic Marschner-Lobb iso-surface) and a faint blue haze at the
    // top.
    s.transferFunction = TransferFunction({{0.0, {0, 0, 0}, 0},
                                           {0.42, {0, 0, 0}, 0},
                                           {0.5, {72, 48, 24}, 80},
                                           {0.58, {0, 0, 0}, 0},
                                           {0.8, {0, 0, 0}, 0},
                                           {0.9, {0.6, 1.6, 4.8}, 6},
                                           {1.0, {0.6, 1.6, 4.8}, 6}});
    s.camera = defaultCamera();
    s.width = 512;
    s.height = 512;
    s.settings.integrator.kind = IntegratorKind::StepDoubling;
    s.settings.integrator.step = 1.0 / 256;
    s.settings.integrator.tolerance = 2e-3;
    s.settings.integrator.hMin = 1.0 / 2048;
    s.settings.integrator.hMax = 1.0 / 64;
    s.settings.effects.shading = true;
    s.settings.background = {0.02, 0.02, 0.03};
    return s;
}

}  // namespace brickcast
