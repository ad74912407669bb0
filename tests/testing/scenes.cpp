// SPDX-License-Identifier: MIT
#include "testing/scenes.h"

#include "render/gpu_raycaster.h"

#include <algorithm>
#include <cmath>

namespace brickcast::testing {

Volume constantVolume(Dims dims, double value, ValueType type)
{
    Volume v(dims, type);
    for (std::size_t i = 0; i < v.voxelCount(); ++i) v.set(i, value);
    return v;
}

TransferFunction constantTf(double e, double a)
{
    return TransferFunction({{0.0, {e, e, e}, a}});
}

Camera orthoDownZ(double height)
{
    Camera c;
    c.projection = Projection::Orthographic;
    c.position = {0, 0, 2};
    c.lookAt = {0, 0, 0};
    c.up = {0, 1, 0};
    c.orthoHeight = height;
    return c;
}

std::vector<glm::dvec2> pixelCentresD(int width, int height)
{
    std::vector<glm::dvec2> p;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) p.emplace_back(x + 0.5, y + 0.5);
    return p;
}

Comparison compareGpuCpu(const RenderVolume& vol, const TransferFunction& tf,
                         const RenderSettings& s, const CameraFrame& frame,
                         const std::vector<glm::dvec2>& points, std::vector<RayOutput>* gpuOut,
                         std::vector<RayOutput>* cpuOut)
{
    GpuRaycaster gpu(vol, tf, s);
    std::vector<glm::vec2> fp(points.begin(), points.end());
    std::vector<RayOutput> g = gpu.castPoints(frame, fp);
    std::vector<RayOutput> c = CpuRaycaster(vol, tf, s).castPoints(frame, points);
    Comparison cmp;
    for (std::size_t i = 0; i < g.size(); ++i)
        for (int k = 0; k < 4; ++k) {
            if (!std::isfinite(g[i].color[k]) || !std::isfinite(c[i].color[k]))
                cmp.anyNonFinite = true;
            double d = std::fabs(g[i].color[k] - c[i].color[k]);
            if (d > cmp.maxDiff) {
                cmp.maxDiff = d;
                cmp.worst = i;
            }
        }
    if (gpuOut) *gpuOut = std::move(g);
    if (cpuOut) *cpuOut = std::move(c);
    return cmp;
}

double maxColorDiff(const std::vector<RayOutput>& a, const std::vector<RayOutput>& b)
{
    double m = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
        for (int k = 0; k < 4; ++k) m = std::max(m, std::fabs(a[i].color[k] - b[i].color[k]));
    return m;
}

}  // namespace brickcast::testing
