// SPDX-License-Identifier: MIT
// Blocks of a voxel grid seen along a ray: the block that owns a sample (the one holding its
// nearest voxel), the box of voxel coordinates it owns, and where the ray leaves that box. The
// in-core access (blocks of its min/max grid) and the bricked access (bricks of a level) both use
// these rules, so for equal block sizes they skip the same space and take the same samples (a ray
// alone in its SIMD group: raycast_points.comp, BC_FAST_GROUP).
// Needs gDir, gBoxSize and P.

const float BC_FAR = 1e30;  // a bound no coordinate or distance reaches

/// Voxel coordinates of world position p (voxel centres at integers) in a grid spanning the box
/// with scale voxels per box side, clamped to the outermost centres [0, last].
vec3 voxelCoord(vec3 p, vec3 scale, vec3 last)
{
    return clamp((p - P.boxMin.xyz) / gBoxSize * scale - 0.5, vec3(0.0), last);
}

/// The block (2^log2Size voxels a side) that owns coordinate u of a grid of n voxels.
ivec3 ownerBlock(vec3 u, ivec3 n, int log2Size)
{
    return clamp(ivec3(floor(u + 0.5)), ivec3(0), n - 1) >> log2Size;
}

/// The coordinates the blocks first..last (inclusive) of nb own together: lo <= u < hi (unbounded
/// beyond the grid's outer faces, where coordinates are clamped into the outermost blocks).
void blockSpanBox(ivec3 first, ivec3 last, ivec3 nb, int log2Size, out vec3 lo, out vec3 hi)
{
    for (int a = 0; a < 3; ++a) {
        lo[a] = first[a] == 0 ? -BC_FAR : float(first[a] << log2Size) - 0.5;
        hi[a] = last[a] + 1 == nb[a] ? BC_FAR : float((last[a] + 1) << log2Size) - 0.5;
    }
}

/// The coordinates block b of nb owns.
void blockBox(ivec3 b, ivec3 nb, int log2Size, out vec3 lo, out vec3 hi) { blockSpanBox(b, b, nb, log2Size, lo, hi); }

bool inBox(vec3 u, vec3 lo, vec3 hi) { return all(greaterThanEqual(u, lo)) && all(lessThan(u, hi)); }

/// The ray parameter where the ray, at parameter t and coordinate u inside the box [lo, hi), leaves
/// it (coordinates change by gDir / gBoxSize * scale per unit of t). Clamped coordinates at the
/// grid's edge give an earlier exit, never a later one.
float boxExit(float t, vec3 u, vec3 lo, vec3 hi, vec3 scale)
{
    vec3 du = gDir / gBoxSize * scale;
    float dt = BC_FAR;
    for (int a = 0; a < 3; ++a) {
        if (du[a] > 0.0) dt = min(dt, (hi[a] - u[a]) / du[a]);
        else if (du[a] < 0.0) dt = min(dt, (lo[a] - u[a]) / du[a]);
    }
    return t + dt;
}
