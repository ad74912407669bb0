// SPDX-License-Identifier: MIT
// Brick-store volumes for raycast_points.comp (BC_VOLUME_BRICKED). Bricks of B^3 voxels plus an
// apron of A voxels live in slots of an atlas texture; the page table has one entry per brick per
// level (record order of the store's index): 0 not resident, slot + 1 resident, with
// BC_PAGE_EMPTY set when the transfer function makes the brick fully transparent, so integration
// samples there need no data. Trilinear reconstruction inside a slot uses the same weights as the
// in-core path (the fraction of tc * N - 1/2), so the image equals the in-core one.

layout(std140, binding = 2) uniform BrickBlock { BrickParams BP; };
layout(std430, binding = 4) readonly buffer PageBlock { uint pages[]; };
layout(std430, binding = 5) buffer StateBlock { RayState states[]; };
layout(std430, binding = 6) buffer SuspendBlock { uint suspendedCount; uint suspendedRays[]; };
layout(std430, binding = 7) writeonly buffer NeedBlock { uint needs[]; };
layout(std430, binding = 8) readonly buffer RayListBlock { uint rayList[]; };
layout(std430, binding = 9) buffer TouchBlock { uint touched[]; };
layout(std430, binding = 10) readonly buffer BrickMinBlock { float brickMin[]; };
layout(binding = 2) uniform sampler3D uAtlas;
layout(location = 2) uniform uint uResume;

int gLevel = 0;
uint gNeeds[BC_MAX_NEEDS];
uint gNeedCount = 0u;

/// The level a sample at ray parameter t uses: 0 for lod "full"; for "footprint" the level whose
/// voxel is closest to (not larger than) the pixel footprint at that distance.
int levelAt(float t)
{
    if (BP.atlas.w == 0) return 0;
    float footprint = P.counts.x == 0 ? t * BP.lod.x : BP.lod.y;  // in level-0 voxels
    int L = int(floor(log2(max(footprint, 1.0))));
    return clamp(L, 0, BP.geometry.w - 1);
}

void selectLevel(float t) { gLevel = levelAt(t); }

#if defined(BC_EFFECT_SHADING) || defined(BC_EFFECT_ISO_SURFACE)
vec3 gradientStep() { return P.voxelWorld.xyz * float(1 << gLevel); }
#endif

/// Level-L voxel coordinates of world position p (voxel centres at integers) and its brick record.
uint brickOf(vec3 p, int L, out vec3 u, out ivec3 b)
{
    vec3 tc = (p - P.boxMin.xyz) / gBoxSize;
    u = tc * BP.levelScale[L].xyz - 0.5;
    ivec3 n = BP.levelDims[L].xyz;
    ivec3 vox = clamp(ivec3(floor(u + 0.5)), ivec3(0), n - 1);
    b = vox / BP.geometry.x;
    ivec3 nb = BP.levelBricks[L].xyz;
    return uint(BP.levelDims[L].w) + uint(b.x + nb.x * (b.y + nb.y * b.z));
}

float volumeValue(vec3 p)
{
    vec3 u;
    ivec3 b;
    uint rec = brickOf(p, gLevel, u, b);
    uint page = pages[rec];
    uint slot = page & ~BC_PAGE_EMPTY;
    if (slot == 0u) return brickMin[rec];  // empty under the transfer function: any value in range is transparent
    slot -= 1u;
    ivec3 sa = BP.atlas.xyz;
    ivec3 origin = ivec3(int(slot) % sa.x, (int(slot) / sa.x) % sa.y, int(slot) / (sa.x * sa.y)) * BP.geometry.z;
    vec3 local = u - vec3(b * BP.geometry.x - BP.geometry.y);
    vec3 f = floor(local);
    vec3 w = local - f;
    ivec3 i = origin + ivec3(f);
    float c000 = texelFetch(uAtlas, i, 0).r, c100 = texelFetch(uAtlas, i + ivec3(1, 0, 0), 0).r;
    float c010 = texelFetch(uAtlas, i + ivec3(0, 1, 0), 0).r, c110 = texelFetch(uAtlas, i + ivec3(1, 1, 0), 0).r;
    float c001 = texelFetch(uAtlas, i + ivec3(0, 0, 1), 0).r, c101 = texelFetch(uAtlas, i + ivec3(1, 0, 1), 0).r;
    float c011 = texelFetch(uAtlas, i + ivec3(0, 1, 1), 0).r, c111 = texelFetch(uAtlas, i + ivec3(1, 1, 1), 0).r;
    float c00 = mix(c000, c100, w.x), c10 = mix(c010, c110, w.x), c01 = mix(c001, c101, w.x), c11 = mix(c011, c111, w.x);
    return mix(mix(c00, c10, w.y), mix(c01, c11, w.y), w.z) * P.voxelWorld.w;
}

/// Notes the brick holding p at level L as needed unless it is resident (or, for integration
/// samples, empty under the transfer function).
void need(vec3 p, int L, bool allowEmpty)
{
    vec3 u;
    ivec3 b;
    uint rec = brickOf(p, L, u, b);
    uint page = pages[rec];
    if ((page & ~BC_PAGE_EMPTY) != 0u) return;
    if (allowEmpty && (page & BC_PAGE_EMPTY) != 0u) {
        atomicOr(touched[rec >> 5], 1u << (rec & 31u));
        return;
    }
    for (uint k = 0u; k < gNeedCount; ++k)
        if (gNeeds[k] == rec) return;
    if (gNeedCount < uint(BC_MAX_NEEDS)) gNeeds[gNeedCount++] = rec;
}

void needSample(float t)
{
    int L = levelAt(t);
    vec3 p = at(t);
    need(p, L, true);
#ifdef BC_EFFECT_SHADING
    // The gradient's six neighbours need real values, so empty bricks count as missing there.
    vec3 h = P.voxelWorld.xyz * float(1 << L);
    need(p + vec3(h.x, 0, 0), L, false);
    need(p - vec3(h.x, 0, 0), L, false);
    need(p + vec3(0, h.y, 0), L, false);
    need(p - vec3(0, h.y, 0), L, false);
    need(p + vec3(0, 0, h.z), L, false);
    need(p - vec3(0, 0, h.z), L, false);
#endif
}

/// True when every brick the next step's samples (at ta, tb and, with withMid, tc) read is there.
bool stepReady(float ta, float tb, float tc, bool withMid)
{
    gNeedCount = 0u;
    needSample(ta);
    if (tb != ta) needSample(tb);
    if (withMid) needSample(tc);
    return gNeedCount == 0u;
}

void loadState(uint i)
{
    RayState s = states[i];
    gColor = s.color.rgb;
    gT = s.color.a;
    gTNear = s.interval.x;
    gTFar = s.interval.y;
    gPos = s.interval.z;
    gStep = s.interval.w;
    gSamples = s.counters.x;
    gLookups = s.counters.y;
    gSteps = s.counters.z;
    gFlags = s.counters.w;
    gSegment = s.progress.x;
    gHavePrev = s.progress.y != 0u;
    gCacheValid = s.progress.z != 0u;
    gPrev = Sample(s.prev.x, s.prev.y, s.prevEa);
    gCached = Sample(s.cached.x, s.cached.y, s.cachedEa);
}

void suspend(uint i)
{
    RayState s;
    s.color = vec4(gColor, gT);
    s.interval = vec4(gTNear, gTFar, gPos, gStep);
    s.counters = uvec4(gSamples, gLookups, gSteps, gFlags);
    s.progress = uvec4(gSegment, gHavePrev ? 1u : 0u, gCacheValid ? 1u : 0u, gNeedCount);
    s.prev = vec4(gPrev.t, gPrev.value, 0.0, 0.0);
    s.prevEa = gPrev.ea;
    s.cached = vec4(gCached.t, gCached.value, 0.0, 0.0);
    s.cachedEa = gCached.ea;
    states[i] = s;
    // The suspended list and its needs are compact: entry k is the k-th ray to suspend this pass.
    uint slot = atomicAdd(suspendedCount, 1u);
    suspendedRays[slot] = i;
    for (uint k = 0u; k < uint(BC_MAX_NEEDS); ++k)
        needs[slot * uint(BC_MAX_NEEDS) + k] = k < gNeedCount ? gNeeds[k] : 0xFFFFFFFFu;
}
