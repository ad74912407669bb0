// SPDX-License-Identifier: MIT
// Ray/box clipping shared by the CPU reference; common_ray.glsl implements the same rule.
// Axis-parallel rays are handled without 0*inf: a zero direction component only tests whether the
// origin lies within that slab (boundary included). Rays start at t = 0, so a camera inside the
// box starts integrating at its own position. A zero-length overlap (touching an edge or corner)
// is a miss.
#pragma once

#include <glm/glm.hpp>

#include <algorithm>
#include <limits>

namespace brickcast {

struct RayInterval {
    double tNear = 0, tFar = 0;
    bool hit() const { return tNear < tFar; }
};

inline RayInterval clipRayToBox(const glm::dvec3& o, const glm::dvec3& d, const glm::dvec3& bmin,
                                const glm::dvec3& bmax)
{
    RayInterval r{0.0, std::numeric_limits<double>::infinity()};
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (o[a] < bmin[a] || o[a] > bmax[a]) return {0, 0};
            continue;
        }
        double t0 = (bmin[a] - o[a]) / d[a];
        double t1 = (bmax[a] - o[a]) / d[a];
        if (t0 > t1) std::swap(t0, t1);
        r.tNear = std::max(r.tNear, t0);
        r.tFar = std::min(r.tFar, t1);
    }
    if (!r.hit()) return {0, 0};
    return r;
}

}  // namespace brickcast
