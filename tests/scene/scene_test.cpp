// SPDX-License-Identifier: MIT
#include "scene/scene.h"

#include "core/error.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace brickcast {
namespace {

const char* kMinimal = R"({
  "volume": {"generator": "ramp", "dims": [8, 8, 8]},
  "transfer_function": {"points": [{"value": 0, "emission": [1, 1, 1], "absorption": 1}]}
})";

nlohmann::json minimal()
{
    return nlohmann::json::parse(kMinimal);
}

std::string errorOf(const nlohmann::json& doc)
{
    try {
        Scene::parse(doc, "scene.json", "");
    } catch (const FormatError& e) {
        return e.what();
    }
    return "(no error)";
}

TEST(Scene, MinimalSceneGetsDefaults)
{
    Scene s = Scene::parse(minimal(), "scene.json", "");
    EXPECT_EQ(s.volume.generator, "ramp");
    EXPECT_EQ(s.width, 256);
    EXPECT_EQ(s.settings.integrator.kind, IntegratorKind::Fixed);
    EXPECT_FALSE(s.settings.effects.shading);
}

TEST(Scene, RoundTripsThroughJson)
{
    Scene a = defaultScene();
    Scene b = Scene::parse(a.toJson(), "scene.json", "");
    EXPECT_EQ(b.toJson(), a.toJson());
    EXPECT_TRUE(b.settings.effects.shading);
    EXPECT_EQ(b.transferFunction.points().size(), a.transferFunction.points().size());
}

TEST(Scene, FilterIsAutoUnlessNamed)
{
    EXPECT_EQ(Scene::parse(minimal(), "scene.json", "").settings.filter, Filter::Auto);
    for (Filter f : {Filter::Auto, Filter::Texture, Filter::Exact}) {
        auto d = minimal();
        d["filter"] = filterName(f);
        Scene s = Scene::parse(d, "scene.json", "");
        EXPECT_EQ(s.settings.filter, f);
        EXPECT_EQ(Scene::parse(s.toJson(), "scene.json", "").settings.filter, f) << "round trip";
    }
    auto d = minimal();
    d["filter"] = "cubic";
    EXPECT_EQ(errorOf(d), "scene.json: /filter: expected auto, texture or exact, got 'cubic'");
}

TEST(Scene, ErrorsNameTheJsonPath)
{
    auto d = minimal();
    d["volume"]["dimz"] = 3;
    EXPECT_EQ(errorOf(d).rfind("scene.json: /volume/dimz: unknown key", 0), 0u) << errorOf(d);

    d = minimal();
    d["image"] = {{"width", 0}, {"height", 10}};
    EXPECT_EQ(errorOf(d), "scene.json: /image/width: expected an integer in [1, 16384], got 0");
    d["image"] = {{"width", 16385}, {"height", 10}};
    EXPECT_EQ(errorOf(d), "scene.json: /image/width: expected an integer in [1, 16384], got 16385");
    d["image"] = {{"width", "wide"}, {"height", 10}};
    EXPECT_NE(errorOf(d).find("/image/width: expected an integer"), std::string::npos);

    d = minimal();
    d["transfer_function"]["points"] = nlohmann::json::array();
    EXPECT_NE(errorOf(d).find(
                  "/transfer_function/points: transfer function: needs at least one control point"),
              std::string::npos)
        << errorOf(d);
    d["transfer_function"]["points"] = nlohmann::json::parse(R"([{"value": 1}, {"value": 0}])");
    EXPECT_NE(errorOf(d).find("strictly increasing"), std::string::npos) << errorOf(d);

    d = minimal();
    d["effects"] = {"shading", "caustics"};
    EXPECT_NE(errorOf(d).find("/effects: unknown effect 'caustics' (expected one of: "
                              "emission-absorption, shading, iso-surface, meshes)"),
              std::string::npos)
        << errorOf(d);

    d = minimal();
    d["camera"] = {{"position", {0, 0, 2}}, {"look_at", {0, 0, 2}}};
    EXPECT_NE(errorOf(d).find("/camera: camera: position and look_at coincide"), std::string::npos)
        << errorOf(d);
    d["camera"] = {{"position", {0, 2, 0}}, {"look_at", {0, 0, 0}}, {"up", {0, 1, 0}}};
    EXPECT_NE(errorOf(d).find("up is parallel"), std::string::npos) << errorOf(d);
    d["camera"] = {{"projection", "perspective"}, {"height", 2}};
    EXPECT_NE(errorOf(d).find("/camera/height: key is not used in this context"), std::string::npos)
        << errorOf(d);

    d = minimal();
    d["volume"]["dims"] = {0, 8, 8};
    EXPECT_NE(errorOf(d).find("/volume/dims: expected an array of 3 positive integers"),
              std::string::npos)
        << errorOf(d);
    d["volume"]["dims"] = {4294967296LL, 4294967296LL, 8};
    EXPECT_NE(errorOf(d).find("/volume/dims: dims: dims 4294967296x4294967296x8 overflow"),
              std::string::npos)
        << errorOf(d);
    d["volume"] = {{"generator", "dragon"}};
    EXPECT_NE(errorOf(d).find("/volume/generator: expected one of marschner-lobb"),
              std::string::npos)
        << errorOf(d);

    d = minimal();
    d["integrator"] = {{"method", "step-doubling"}, {"h_min", 0.1}, {"h_max", 0.01}};
    EXPECT_NE(errorOf(d).find("/integrator: integrator h_max"), std::string::npos) << errorOf(d);
    d["integrator"] = {{"method", "fixed"}, {"tolerance", 0.1}};
    EXPECT_NE(errorOf(d).find("/integrator/tolerance: key is not used"), std::string::npos)
        << errorOf(d);
}

TEST(Scene, StoreVolumesNameTheirGpuCodecDecodingAndDecodedShare)
{
    auto d = minimal();
    d["volume"] = {{"store", "ct.bcs"}, {"gpu_codec", "zfp:8"}, {"gpu_decode", "cached"}, {"gpu_decoded_share", 0.5}};
    const Scene s = Scene::parse(d, "scene.json", "");
    EXPECT_EQ(s.volume.gpuCodec.name(), "zfp:8");
    EXPECT_EQ(s.volume.gpuDecode, GpuDecode::Cached);
    EXPECT_EQ(s.volume.gpuDecodedShare, 0.5);
    EXPECT_EQ(Scene::parse(s.toJson(), "scene.json", "").volume.gpuDecodedShare, 0.5) << "round trip";
    d["volume"].erase("gpu_decoded_share");
    EXPECT_EQ(Scene::parse(d, "scene.json", "").volume.gpuDecodedShare, kDefaultDecodedShare);
    for (double bad : {0.0, 1.0, -0.5}) {
        d["volume"]["gpu_decoded_share"] = bad;
        EXPECT_NE(errorOf(d).find("/volume/gpu_decoded_share: expected a share of the GPU budget in (0, 1)"),
                  std::string::npos)
            << errorOf(d);
    }
    d["volume"]["gpu_decoded_share"] = 0.5;
    d["volume"]["gpu_decode"] = "sometimes";
    EXPECT_NE(errorOf(d).find("/volume/gpu_decode"), std::string::npos) << errorOf(d);
}

TEST(Scene, RawPathsResolveAgainstTheSceneFolder)
{
    auto d = nlohmann::json::parse(
        R"({"volume": {"raw": "ct.raw", "dims": [4, 4, 4], "type": "i16", "endian": "big"},
        "transfer_function": {"points": [{"value": 0}]}})");
    Scene s = Scene::parse(d, "/data/scene.json", "/data");
    EXPECT_EQ(s.volume.raw.path, "/data/ct.raw");
    EXPECT_EQ(s.volume.raw.type, RawType::I16);
    EXPECT_EQ(s.volume.raw.endian, Endian::Big);
}

TEST(Scene, MeshesAreTheMeshesEffectAndRoundTrip)
{
    auto d = minimal();
    d["meshes"] = nlohmann::json::parse(
        R"([{"source": "bone.mesh", "color": [1, 0.9, 0.8], "opacity": 0.5, "level": 2},
            {"source": "/abs/implant.ply", "visible": false, "level": "full"}])");
    Scene s = Scene::parse(d, "/data/scene.json", "/data");
    ASSERT_EQ(s.meshes.size(), 2u);
    EXPECT_TRUE(s.settings.effects.meshes);
    EXPECT_EQ(s.meshes[0].source, "/data/bone.mesh");
    EXPECT_EQ(s.meshes[0].level, 2);
    EXPECT_DOUBLE_EQ(s.meshes[0].opacity, 0.5);
    EXPECT_EQ(s.meshes[1].source, "/abs/implant.ply");
    EXPECT_EQ(s.meshes[1].level, 0);
    EXPECT_FALSE(s.meshes[1].visible);
    const Scene back = Scene::parse(s.toJson(), "scene.json", "");
    EXPECT_EQ(back.meshes, s.meshes);
    EXPECT_EQ(back.toJson(), s.toJson());
    // Without meshes the effect is off, and naming it alone is an error.
    EXPECT_FALSE(Scene::parse(minimal(), "scene.json", "").settings.effects.meshes);
    auto e = minimal();
    e["effects"] = {"meshes"};
    EXPECT_NE(errorOf(e).find("/effects: names 'meshes', but the scene lists no \"meshes\""), std::string::npos)
        << errorOf(e);
    auto bad = d;
    bad["meshes"][0]["opacity"] = 0;
    EXPECT_NE(errorOf(bad).find("/meshes/0/opacity: expected a number in (0, 1]"), std::string::npos) << errorOf(bad);
    auto fp = d;
    fp["meshes"][0]["level"] = "footprint";
    const Scene f = Scene::parse(fp, "scene.json", "");
    EXPECT_TRUE(f.meshes[0].footprint);
    EXPECT_EQ(Scene::parse(f.toJson(), "scene.json", "").meshes, f.meshes);
    bad = d;
    bad["meshes"][0]["level"] = "coarse";
    EXPECT_NE(errorOf(bad).find("/meshes/0/level:"), std::string::npos) << errorOf(bad);
    bad = d;
    bad["meshes"][0]["colour"] = {1, 1, 1};
    EXPECT_NE(errorOf(bad).find("/meshes/0/colour: unknown key"), std::string::npos) << errorOf(bad);
}

TEST(Scene, ShippedScenesParse)
{
    // The examples in docs/ and the benchmark scenes must stay valid as the format evolves.
    int count = 0;
    for (const char* dir : {"/docs/examples", "/bench"})
        for (const auto& entry : std::filesystem::directory_iterator(std::string(BRICKCAST_SOURCE_DIR) + dir))
            if (entry.path().extension() == ".json") {
                EXPECT_NO_THROW(Scene::load(entry.path().string())) << entry.path();
                ++count;
            }
    EXPECT_GE(count, 4);
}

}  // namespace
}  // namespace brickcast
