// SPDX-License-Identifier: MIT
#include "tools/cli_common.h"
#include "tools/commands.h"
#include "app/mesh_job.h"

#include <cstdio>

namespace brickcast::tools {

namespace {

void printMeshes(const app::MeshJobResult& r)
{
    const mesh::MeshReport& rep = r.report;
    std::printf("%s -> %s: iso-surface %g, %zu levels\n", r.store.c_str(), r.output.c_str(),
                r.options.iso, rep.levels.size());
    for (std::size_t k = 0; k < rep.levels.size(); ++k) {
        const mesh::LevelMeshReport& l = rep.levels[k];
        std::printf("  level %zu: %llu triangles in %llu fragments (%llu of %llu bricks meshed), "
                    "%.1f kB\n",
                    k, (unsigned long long)l.triangles, (unsigned long long)l.fragments,
                    (unsigned long long)l.bricksMeshed, (unsigned long long)l.bricks, l.bytes / 1e3);
    }
    std::printf("%llu triangles, %.1f kB Draco (ratio %.1f against float positions and uint32 "
                "indices) in %.2f s, peak memory %.0f MB\n",
                (unsigned long long)rep.triangles(), rep.bytes() / 1e3, r.ratio(), rep.seconds,
                r.peakRssBytes / 1e6);
    if (!r.options.glbPath.empty())
        std::printf("%s: level %d, %llu triangles, %.1f kB\n", r.options.glbPath.c_str(),
                    r.options.glbLevel, (unsigned long long)rep.glbTriangles, rep.glbBytes / 1e3);
    if (!rep.leftover.empty()) std::fprintf(stderr, "brickcast mesh: warning: %s\n", rep.leftover.c_str());
}

}  // namespace

int runMesh(const std::vector<std::string>& args)
{
    CLI::App app{"Extract an iso-surface of a brick store, brick by brick at every level, as "
                 "Draco-compressed meshes in neuroglancer's multi-resolution format "
                 "(docs/meshes.md); optionally one level as a glTF binary.",
                 "brickcast mesh"};
    app::MeshJobOptions o;
    bool json = false, noProgress = false;
    app.add_option("store", o.store, "the brick store")->required();
    app.add_option("--iso", o.mesh.iso, "the surface's value: voxels >= it are inside")->required();
    app.add_option("-o,--output", o.output, "the mesh folder to write")->required();
    app.add_option("--quantization-bits", o.mesh.quantizationBits,
                   "bits per position coordinate within a fragment: 10 or 16 (also Draco's "
                   "position bits in the glTF file)")
        ->capture_default_str();
    app.add_flag("--normals", o.mesh.normals,
                 "also store a normal per vertex (the volume's gradient; neuroglancer ignores it)");
    app.add_option("--compression-level", o.mesh.draco.compressionLevel,
                   "Draco's compression level, 0 (fastest) to 10 (smallest)")
        ->capture_default_str();
    app.add_option("--glb", o.mesh.glbPath,
                   "also write one level as a glTF 2.0 binary (KHR_draco_mesh_compression)");
    app.add_option("--level", o.mesh.glbLevel, "the level the glTF file holds")->capture_default_str();
    app.add_flag("--force", o.mesh.force, "replace an existing mesh folder");
    app.add_flag("--json", json, "print a JSON summary");
    app.add_flag("--no-progress", noProgress, "never show a progress display");
    if (int rc = parseArgs(app, args); rc >= 0) return rc;
    o.mesh.draco.positionBits = o.mesh.quantizationBits;
    o.mesh.progress = !noProgress && !json;
    const app::MeshJobResult r = app::runMeshJob(o);
    if (json)
        std::printf("%s\n", app::meshSummary(r).dump(2).c_str());
    else
        printMeshes(r);
    return 0;
}

}  // namespace brickcast::tools
