// SPDX-License-Identifier: MIT
// The viewer's state: transfer-function and sampler edits, restarts, the frame's slice of
// refinement, camera moves and screenshots.
#include "tools/view/view_state.h"

#include "tools/view/camera_control.h"
#include "app/render_job.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "image/image_io.h"

#include <algorithm>
#include <cstdio>
#include <utility>

namespace brickcast::tools {

void ViewState::setTransferFunction(const TransferFunction& tf)
{
    scene.transferFunction = tf;
    dirty = true;
}

void ViewState::addTfPoint(std::size_t i)
{
    std::vector<TfPoint> pts = scene.transferFunction.points();
    if (i >= pts.size()) throw ValueError("no point " + std::to_string(i));
    TfPoint next = i + 1 < pts.size() ? pts[i + 1]
                                      : TfPoint{std::max(valueMax, pts[i].value + 1),
                                                pts[i].emission, pts[i].absorption};
    TfPoint mid{0.5 * (pts[i].value + next.value), {}, 0.5 * (pts[i].absorption + next.absorption)};
    for (std::size_t k = 0; k < 3; ++k)
        mid.emission[k] = 0.5 * (pts[i].emission[k] + next.emission[k]);
    pts.insert(pts.begin() + std::ptrdiff_t(i + 1), mid);
    setTransferFunction(TransferFunction(pts));
}

void ViewState::removeTfPoint(std::size_t i)
{
    std::vector<TfPoint> pts = scene.transferFunction.points();
    if (i >= pts.size()) throw ValueError("no point " + std::to_string(i));
    if (pts.size() <= 2) throw ValueError("a transfer function keeps at least two points");
    pts.erase(pts.begin() + std::ptrdiff_t(i));
    setTransferFunction(TransferFunction(pts));
}

void ViewState::setSampler(const SamplerOptions& o)
{
    render->setOptions(o);
    sampler = o;
    dirty = true;
}

void ViewState::setMeshVisible(std::size_t index, bool visible)
{
    if (index >= scene.meshes.size())
        throw ValueError("no mesh " + std::to_string(index) + " (the scene has " +
                         std::to_string(scene.meshes.size()) + ")");
    scene.meshes[index].visible = visible;
    dirty = true;
}

void ViewState::restart()
{
    const bool had = render->started();
    const std::pair<std::size_t, std::size_t> pending =
        had ? render->sampler().progress() : std::pair<std::size_t, std::size_t>{0, 0};
    const int iteration = had ? render->sampler().iteration() : 0;
    render->begin(scene, scene.camera);
    dirty = false;
    if (verbose) {
        if (pending.second > pending.first)
            std::printf(
                "restart: iteration counter reset (iteration %d abandoned at %zu of %zu nodes)\n",
                iteration, pending.first, pending.second);
        else
            std::printf("restart: iteration counter reset\n");
    }
}

bool ViewState::work(Clock::time_point deadline)
{
    if (dirty) restart();
    if (render->done()) return false;
    const bool completed = render->advance(deadline);
    if (const BrickedRaycaster* br = render->outOfCore();
        br && br->failedBricks().size() != failedReported) {
        failedReported = br->failedBricks().size();
        std::printf("bricks failed to load: %zu (shown in the HUD; they read their minimum): %s\n",
                    failedReported, br->failedBricks().back().message.c_str());
    }
    if (completed && verbose) {
        const IterationStats& st = render->sampler().last();
        std::printf("iteration %d: %llu rays, eta_rel %.4g, %.1f ms casting%s\n", st.iteration,
                    (unsigned long long)st.rays, st.etaRel, 1e3 * st.raycastSeconds,
                    st.done ? (" (" + st.stopReason + ")").c_str() : "");
    }
    return completed;
}

void ViewState::orbit(double yawDeg, double pitchDeg)
{
    orbitCamera(scene.camera, yawDeg, pitchDeg);
    dirty = true;
}

void ViewState::pan(double fx, double fy)
{
    panCamera(scene.camera, scene.width, scene.height, fx, fy);
    dirty = true;
}

void ViewState::zoom(double factor)
{
    zoomCamera(scene.camera, factor);
    dirty = true;
}

void ViewState::reset()
{
    scene.camera = home;
    dirty = true;
}

void ViewState::fit()
{
    scene.camera = fitCamera(scene.camera);
    dirty = true;
}

void ViewState::screenshot(const std::string& prefix)
{
    const AdaptiveSampler& s = render->sampler();
    Image img = app::samplerImage(s);
    writeExr(img, prefix + ".exr");
    writePng(img, prefix + ".png");
    writeTextAtomically(prefix + ".json", scene.toJson().dump(2) + "\n");
    std::printf(
        "screenshot %s.exr %s.png %s.json (brickcast render %s.json --sampler %s --m %zu --tol "
        "%g%s)\n",
        prefix.c_str(), prefix.c_str(), prefix.c_str(), prefix.c_str(),
        estimatorName(sampler.estimator), sampler.m, sampler.tolerance,
        s.done() ? ""
                 : (", which refines further: this shot is iteration " +
                    std::to_string(s.last().iteration))
                       .c_str());
}

}  // namespace brickcast::tools
