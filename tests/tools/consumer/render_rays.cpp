// SPDX-License-Identifier: MIT
// Renders a generated volume with the GLSL ray caster on a headless context and checks it
// against the CPU reference: what another program does with the renderer library.
#include "gl/context.h"
#include "render/cpu_raycaster.h"
#include "render/gpu_raycaster.h"
#include "render/render_volume.h"
#include "sources/generators.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

int main()
{
    using namespace brickcast;
    try {
        const auto context = gl::createHeadlessContext(gl::ContextKind::Auto);
        const RenderVolume volume(generateVolume("marschner-lobb", {24, 24, 24}, ValueType::F32));
        const TransferFunction tf({{0.0, {0, 0, 0}, 0.0}, {1.0, {1.0, 0.6, 0.3}, 6.0}});
        const RenderSettings settings;
        const CameraFrame frame = CameraFrame::make(Camera{}, 16, 16);
        std::vector<glm::vec2> points;
        std::vector<glm::dvec2> pointsCpu;
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 16; ++x) {
                points.emplace_back(x + 0.5f, y + 0.5f);
                pointsCpu.emplace_back(x + 0.5, y + 0.5);
            }
        GpuRaycaster gpu(volume, tf, settings);
        const CpuRaycaster cpu(volume, tf, settings);
        const auto a = gpu.castPoints(frame, points);
        const auto b = cpu.castPoints(frame, pointsCpu);
        double diff = 0, alpha = 0;
        for (std::size_t i = 0; i < a.size(); ++i) {
            for (int c = 0; c < 4; ++c) {
                const double d = std::abs(a[i].color[c] - b[i].color[c]);
                // A NaN stays (std::max would drop it), so the check fails on it.
                diff = std::isnan(d) || std::isnan(diff) ? std::nan("") : std::max(diff, d);
            }
            alpha = std::max(alpha, a[i].color.a);
        }
        std::printf("rays %zu max_alpha %.4f max_diff %.3g renderer %s\n", a.size(), alpha, diff,
                    context->renderer().c_str());
    } catch (const Error& e) {
        std::fprintf(stderr, "render_rays: %s\n", e.what());
        return 1;
    }
    return 0;
}
