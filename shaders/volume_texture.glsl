// SPDX-License-Identifier: MIT
// The in-core volume access of raycast_points.comp (BC_VOLUME_TEXTURE): the hooks listed at the
// top of the kernel, for a volume held whole in one 3D texture. Every brick is always there, so a
// ray never waits and never suspends.

layout(binding = 0) uniform sampler3D uVolume;

/// Hook: the value at world position p (texture coordinates over the box, clamp to edge).
float volumeValue(vec3 p)
{
    vec3 tc = (p - P.boxMin.xyz) / gBoxSize;
#ifdef BC_TEXEL_NORMALIZED
    // Integer textures: float weights (the same arithmetic as the brick pool), clamp to edge.
    ivec3 n = textureSize(uVolume, 0);
    vec3 u = clamp(tc * vec3(n) - 0.5, vec3(0.0), vec3(n - 1));
    vec3 f = floor(u);
    return trilinearFetch(uVolume, ivec3(f), u - f, n - 1) * P.voxelWorld.w;
#else
    return texture(uVolume, tc).r * P.voxelWorld.w;
#endif
}

#if defined(BC_EFFECT_SHADING) || defined(BC_EFFECT_ISO_SURFACE)
/// Hook: the central-difference spacing, one voxel.
vec3 gradientStep() { return P.voxelWorld.xyz; }
#endif

/// Hook: one level, nothing to choose.
void beginSample(float t) {}

/// Hook: every sample's data is resident.
bool stepReady(float ta, float tb, float tc, bool withMid, float h) { return true; }

#ifdef BC_EFFECT_ISO_SURFACE
/// Hook: the data around a crossing is resident.
bool isoReady(float ta, float tb) { return true; }
#endif

/// Hooks: points are cast in order, in one pass; no ray is resumed or suspended.
uint rayIndex(uint i) { return uFirstPoint + i; }
bool resuming() { return false; }
void loadState(uint i) {}
void suspend(uint i) {}
