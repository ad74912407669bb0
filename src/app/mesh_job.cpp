// SPDX-License-Identifier: MIT
#include "app/mesh_job.h"

#include <sys/resource.h>

namespace brickcast::app {

namespace {

double ratioOf(std::uint64_t uncompressed, std::uint64_t bytes)
{
    return bytes ? double(uncompressed) / double(bytes) : 0.0;
}

std::uint64_t peakRss()
{
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return std::uint64_t(u.ru_maxrss) * 1024;  // Linux gives KiB
}

}  // namespace

double MeshJobResult::ratio() const
{
    return ratioOf(report.uncompressedBytes(), report.bytes());
}

MeshJobResult runMeshJob(const MeshJobOptions& options)
{
    const auto store = BrickStore::open(options.store);
    MeshJobResult r;
    r.store = options.store;
    r.output = options.output;
    r.options = options.mesh;
    r.report = mesh::writeMeshes(*store, options.output, options.mesh);
    r.peakRssBytes = peakRss();
    for (const LevelInfo& l : store->info().levels) r.levelDims.push_back(l.dims);
    return r;
}

nlohmann::json meshSummary(const MeshJobResult& r)
{
    nlohmann::json levels = nlohmann::json::array();
    for (std::size_t k = 0; k < r.report.levels.size(); ++k) {
        const mesh::LevelMeshReport& l = r.report.levels[k];
        const Dims& d = r.levelDims.at(k);
        levels.push_back({{"level", k},
                          {"dims", {d.x, d.y, d.z}},
                          {"bricks", l.bricks},
                          {"bricks_meshed", l.bricksMeshed},
                          {"fragments", l.fragments},
                          {"triangles", l.triangles},
                          {"vertices", l.vertices},
                          {"bytes", l.bytes},
                          {"uncompressed_bytes", l.uncompressedBytes},
                          {"ratio", ratioOf(l.uncompressedBytes, l.bytes)}});
    }
    nlohmann::json out = {{"store", r.store},
                          {"output", r.output},
                          {"iso", r.options.iso},
                          {"quantization_bits", r.options.quantizationBits},
                          {"normals", r.options.normals},
                          {"compression_level", r.options.draco.compressionLevel},
                          {"levels", levels},
                          {"triangles", r.report.triangles()},
                          {"bytes", r.report.bytes()},
                          {"uncompressed_bytes", r.report.uncompressedBytes()},
                          {"ratio", r.ratio()},
                          {"seconds", r.report.seconds},
                          {"peak_rss_bytes", r.peakRssBytes},
                          {"glb", nullptr}};
    if (!r.options.glbPath.empty())
        out["glb"] = {{"path", r.options.glbPath},
                      {"level", r.options.glbLevel},
                      {"triangles", r.report.glbTriangles},
                      {"bytes", r.report.glbBytes}};
    if (!r.report.leftover.empty()) out["warnings"] = {r.report.leftover};
    return out;
}

}  // namespace brickcast::app
