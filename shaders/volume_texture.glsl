// SPDX-License-Identifier: MIT
// The in-core volume access of raycast_points.comp (BC_VOLUME_TEXTURE): the hooks listed at the
// top of the kernel, for a volume held whole in one 3D texture. Every brick is always there, so a
// ray never waits and never suspends.

// Fast lookups are the general ones: a fast step is valid at every point (raycast_points.comp).
#define BC_FAST_ANYWHERE

layout(binding = 0) uniform sampler3D uVolume;
// The min/max grid (src/render/empty_space.h): per block its leap word (BC_BLOCK_EMPTY | e: the
// transfer function makes it and every block within e - 1 transparent; else its reach r: no block
// within r - 1 is) and its lowest value; uBlocks.xyz blocks per axis, .w log2 of the block size,
// or -1 when nothing is skipped.
layout(std430, binding = 3) readonly buffer BlockReachBlock { uint blockReach[]; };
layout(std430, binding = 4) readonly buffer BlockMinBlock { float blockMin[]; };
layout(location = 3) uniform ivec4 uBlocks;

// The block the ray's last integration sample fell in (transparent: the box of transparent
// blocks around it), looked up once per block it enters, and the box of blocks around it that fast
// steps may sample through (none transparent).
vec3 gBlockLo = vec3(BC_FAR), gBlockHi = vec3(-BC_FAR);
vec3 gFastLo = vec3(BC_FAR), gFastHi = vec3(-BC_FAR);
bool gBlockEmpty = false;
float gBlockValue = 0.0;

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

/// Hook: where the empty space that the integration sample at t lies in ends along the ray (t
/// when the sample is not in empty space), and the value samples there read (the block's lowest).
float emptyUntil(float t, out float value)
{
    value = 0.0;
    if (uBlocks.w < 0) {
        gBlockLo = gFastLo = vec3(-BC_FAR);  // one block: every step may be fast
        gBlockHi = gFastHi = vec3(BC_FAR);
        return t;
    }
    ivec3 n = textureSize(uVolume, 0);
    vec3 scale = vec3(n);
    vec3 u = voxelCoord(at(t), scale, scale - 1.0);
    if (!inBox(u, gBlockLo, gBlockHi)) {
        ivec3 b = ownerBlock(u, n, uBlocks.w);
        blockBox(b, uBlocks.xyz, uBlocks.w, gBlockLo, gBlockHi);
        uint k = uint(b.x + uBlocks.x * (b.y + uBlocks.y * b.z));
        uint word = blockReach[k];
        gBlockEmpty = (word & BC_BLOCK_EMPTY) != 0u;
        gBlockValue = blockMin[k];
        ivec3 r = ivec3((word & ~BC_BLOCK_EMPTY) - 1u);
        vec3 lo, hi;
        blockSpanBox(max(b - r, ivec3(0)), min(b + r, uBlocks.xyz - 1), uBlocks.xyz, uBlocks.w, lo, hi);
        // Transparent: the box of transparent blocks around it (their ranges overlap their
        // neighbours', so all its values lie on the side of an iso value that this minimum does).
        gBlockLo = gBlockEmpty ? lo : gBlockLo;
        gBlockHi = gBlockEmpty ? hi : gBlockHi;
        gFastLo = gBlockEmpty ? vec3(BC_FAR) : lo;
        gFastHi = gBlockEmpty ? vec3(-BC_FAR) : hi;
    }
    if (!gBlockEmpty) return t;
    value = gBlockValue;
    return boxExit(t, u, gBlockLo, gBlockHi, scale);
}

/// Hook: true when the sample at t lies in the blocks around the last general step's that hold no
/// empty space (fast steps then stop where a general step looks up the next block).
bool fastReady(float t)
{
    vec3 scale = vec3(textureSize(uVolume, 0));
    return inBox(voxelCoord(at(t), scale, scale - 1.0), gFastLo, gFastHi);
}

/// Hook: nothing to note after fast steps.
void endFastSteps() {}

/// Hooks: every lookup is as fast as it gets.
float volumeValueFast(vec3 p) { return volumeValue(p); }
float volumeValueFastNear(vec3 p, int face) { return volumeValue(p); }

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

/// Hook: nothing is decoded in core.
void noteDecodes() {}
