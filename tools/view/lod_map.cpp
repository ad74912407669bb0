// SPDX-License-Identifier: MIT
// The level-of-detail display: preview rays per pixel block, their levels as colours.
#include "tools/view/lod_map.h"

#include "render/bricked_raycaster.h"
#include "shaders/raycast_layout.h"

#include <algorithm>
#include <cstddef>
#include <cstdio>

namespace brickcast::tools {

namespace {

constexpr int kStep = 8;  ///< pixels a side of the block one ray stands for

/// Prints what the map shows, as shares of its rays.
void printShares(const std::vector<RayOutput>& rays, int levels)
{
    std::vector<std::size_t> perLevel(std::size_t(levels), 0);
    std::size_t standIn = 0, missing = 0, empty = 0;
    for (const RayOutput& r : rays) {
        const int level = rayLevels(r.flags).first;
        if (level < 0)
            ++empty;
        else
            ++perLevel[std::size_t(std::min(level, levels - 1))];
        standIn += (r.flags & BC_FLAG_STAND_IN) ? 1 : 0;
        missing += (r.flags & BC_FLAG_MISSING) ? 1 : 0;
    }
    const double n = double(rays.size());
    std::printf("lod map:");
    for (std::size_t l = 0; l < perLevel.size(); ++l)
        std::printf(" level %zu %.0f%%,", l, 100 * double(perLevel[l]) / n);
    std::printf(" no sample %.0f%%; stand-in %.0f%%, missing %.0f%%\n", 100 * double(empty) / n,
                100 * double(standIn) / n, 100 * double(missing) / n);
}

/// The colour of pixel (@p x, @p y) whose block's ray is @p r.
glm::vec3 lodColour(const RayOutput& r, int x, int y, int levels)
{
    const int level = rayLevels(r.flags).first;
    if (r.flags & BC_FLAG_MISSING) return {1.0f, 0.0f, 1.0f};
    if (level < 0) return {0.0f, 0.0f, 0.0f};
    const float t = levels > 1 ? float(level) / float(levels - 1) : 0.0f;
    glm::vec3 c = glm::mix(glm::vec3(0.1f, 0.2f, 0.9f), glm::vec3(1.0f, 0.9f, 0.1f), t);
    if (r.flags & BC_FLAG_STAND_IN)
        c *= (x + y) % 8 < 4 ? 1.0f : 0.5f;  // hatched: a coarser level stood in
    return c;
}

}  // namespace

std::vector<glm::vec3> lodMap(BrickedRaycaster* br, const Scene& scene, int levels, bool verbose)
{
    const int w = scene.width, h = scene.height, step = kStep;
    std::vector<glm::vec3> out(std::size_t(w) * h, glm::vec3(0.1f, 0.2f, 0.9f));
    if (!br) return out;
    std::vector<glm::vec2> points;
    for (int y = step / 2; y < h + step / 2; y += step)
        for (int x = step / 2; x < w + step / 2; x += step)
            points.emplace_back(std::min(x, w - 1) + 0.5f, std::min(y, h - 1) + 0.5f);
    std::vector<std::size_t> requested;
    std::vector<RayOutput> rays =
        br->castPointsPreview(CameraFrame::make(scene.camera, w, h), points, requested, true);
    if (verbose) printShares(rays, levels);
    const int bw = (w + step - 1) / step;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            out[std::size_t(y) * w + x] =
                lodColour(rays[std::size_t(y / step) * bw + std::size_t(x / step)], x, y, levels);
    return out;
}

}  // namespace brickcast::tools
