// SPDX-License-Identifier: MIT
// The bricked volume access of raycast_points.comp (BC_VOLUME_BRICKED): the hooks listed at the
// top of the kernel, for a brick store in a GPU pool. Bricks of B^3 voxels plus an
// apron of A voxels live in slots of an atlas texture; the page table has one entry per brick per
// level (record order of the store's index): 0 not resident, BC_PAGE_CONSTANT for a constant
// brick (resident without a slot: every value is its minimum), else 1 + the slot's atlas grid
// position packed as x | y << 10 | z << 20, with
// BC_PAGE_EMPTY set when the transfer function makes the brick fully transparent, so integration
// samples there need no data, and BC_PAGE_FAILED when it could not be read (--tolerate-missing).
// In a preview pass (BP.lod.z = 1) rays never suspend: a missing brick is replaced by the finest
// coarser level that is resident, and the brick is noted in requested[] for the host. Trilinear
// reconstruction inside a slot uses the same weights as the in-core path (the fraction of
// tc * N - 1/2), so the image equals the in-core one.
//
// The bookkeeping is paid per brick a ray enters, not per sample: the brick of the ray's last
// general step is kept (its page entry, slot and the box of coordinates it owns). Once a step has
// found every brick it reads resident, its own sample (BC_FAST_FIRST, below) and the steps after
// it whose lookups (with shading, the gradient's too) fall in that brick's slot run with
// fastReady() and volumeValueFast(): no page table, no needs, the in-core sample loop on the
// slot's coordinates.
// Empty bricks are skipped to where the ray leaves them (emptyUntil()).
//
// BC_TEXEL_ZFP (--gpu-decode direct): slots hold bricks as their zfp payloads (a storage buffer,
// BP.codec: words per slot, bits per block, blocks per axis) and every lookup decodes the 4^3
// blocks its trilinear corners lie in that the ray has not kept: each ray keeps its last eight
// decoded blocks (consecutive lookups and a sample's gradient mostly read the same ones). A slot's
// "origin" is then the word where its payload starts.

layout(std140, binding = 2) uniform BrickBlock { BrickParams BP; };
layout(std430, binding = 4) readonly buffer PageBlock { uint pages[]; };
layout(std430, binding = 5) buffer StateBlock { RayState states[]; };
layout(std430, binding = 6) buffer SuspendBlock { uint suspendedCount; uint suspendedRays[]; };
layout(std430, binding = 7) writeonly buffer NeedBlock { uint needs[]; };
layout(std430, binding = 8) readonly buffer RayListBlock { uint rayList[]; };
layout(std430, binding = 9) buffer TouchBlock { uint touched[]; };
// Per record its minimum (a constant brick's value) and its leap word (BC_BLOCK_EMPTY in
// raycast_layout.h; set with the page flags for each transfer function).
struct BrickCell {
    float min;
    uint leap;
};
layout(std430, binding = 10) readonly buffer BrickCellBlock { BrickCell brickCells[]; };
layout(std430, binding = 11) buffer RequestBlock { uint requested[]; };
layout(std430, binding = 12) buffer UsedBlock { uint used[]; };
#ifdef BC_DATA_LOD
// Each record's row of the slack table (DataSlackBlock): its level's difference from level 0.
layout(std430, binding = 3) readonly buffer DataRowBlock { uint dataRows[]; };
uint gBrickRow = 0u;  // the current brick's
#endif
#ifdef BC_TEXEL_QUANTISED
// (--gpu-decode direct with q8/q16) slots hold the codes as unsigned integer texels; each slot's
// brick min and step (value = min + code * step) are in slotScales[], by slot grid position.
layout(binding = 2) uniform usampler3D uAtlas;
layout(std430, binding = 13) readonly buffer SlotScaleBlock { vec2 slotScales[]; };
#else
layout(binding = 2) uniform sampler3D uAtlas;
#endif
layout(location = 2) uniform uint uResume;
#ifdef BC_TEXEL_ZFP
// Decoding is the cost of a lookup here, not the page table: no fast steps, and lookups in loops
// so the decoder is compiled into few places (raycast_points.comp, integrate_step.glsl).
#define BC_NO_FAST_STEPS
#define BC_LOOKUP_IN_LOOPS
layout(std430, binding = 13) readonly buffer PayloadBlock { uint payloadWords[]; };
layout(std430, binding = 14) buffer DecodeCountBlock { uint decodedBlocks; };
uint gZfpBase = 0u;  // the payload zfpDecodeBlock reads
#define BC_NO_BLOCK 0xFFFFFFFFu
#define BC_ZFP_WORD(i) payloadWords[gZfpBase + (i)]
#include "zfp_decode.glsl"
// The ray's last eight decoded blocks (a lookup's corners lie in at most eight; a shaded
// sample's seven lookups, one voxel apart, too), replaced oldest first.
// The blocks live in a scratch buffer, eight per invocation of a dispatch (512 floats a ray, too
// many to keep in registers).
layout(std430, binding = 15) buffer ZfpCacheBlock { float zfpCache[]; };
#define BC_ZFP_CACHE(e, i) zfpCache[(gl_GlobalInvocationID.x * 8u + (e)) * 64u + (i)]
uint gZfpCacheBase[8] = uint[8](BC_NO_BLOCK, BC_NO_BLOCK, BC_NO_BLOCK, BC_NO_BLOCK, BC_NO_BLOCK, BC_NO_BLOCK, BC_NO_BLOCK, BC_NO_BLOCK);
uint gZfpCacheIndex[8];
uint gZfpNext = 0u;
uint gZfpDecodes = 0u;  // blocks this ray decoded in this pass
// llvmpipe ends every loop of an invocation once they have run 65535 iterations together
// (gallivm's loop limiter, one per shader invocation and SIMD vector), and a block's decoding
// runs hundreds. So a ray counts the loop iterations it may have spent (bounds, below) and, past
// uWorkBudget (the host's share of the limit for one SIMD lane, directWorkBudget()), suspends
// before its next step as if it waited for a brick; the next pass resumes it. Elsewhere the
// budget is unlimited.
layout(location = 3) uniform uint uWorkBudget;
uint gWork = 0u;
// A step's loops besides its lookups: each sample's needs (seven with shading), each compared
// with the up to BC_MAX_NEEDS noted before; then 128 for the lookup loops (3 x 8), empty-space
// skips and entering bricks, which take a few dozen. The host leaves 4096 iterations of the limit
// to what is not counted at all.
#ifdef BC_INTEGRATOR_STEP_DOUBLING
#define BC_STEP_SAMPLES 3u
#else
#define BC_STEP_SAMPLES 1u
#endif
#ifdef BC_EFFECT_SHADING
#define BC_SAMPLE_NEEDS 7u
#else
#define BC_SAMPLE_NEEDS 1u
#endif
#define BC_STEP_ITERATIONS (BC_STEP_SAMPLES * BC_SAMPLE_NEEDS * uint(BC_MAX_NEEDS + 1) + 128u)
// The cache search (9) and the copy of a decoded block (65), besides the decoder.
#define BC_BLOCK_ITERATIONS (ZFP_DECODE_ITERATIONS + 74u)

/// The cache entry holding block index of the brick whose payload starts at word base, decoded
/// into the oldest entry if none holds it.
uint zfpEntry(uint base, uint index)
{
    for (uint e = 0u; e < 8u; ++e)
        if (gZfpCacheBase[e] == base && gZfpCacheIndex[e] == index) return e;
    uint e = gZfpNext;
    gZfpNext = (gZfpNext + 1u) & 7u;
    gZfpBase = base;
    float decoded[64];
    zfpDecodeBlock(index * uint(BP.codec.y), uint(BP.codec.y), decoded);
    for (uint i = 0u; i < 64u; ++i) BC_ZFP_CACHE(e, i) = decoded[i];
    gZfpCacheBase[e] = base;
    gZfpCacheIndex[e] = index;
    gWork += BC_BLOCK_ITERATIONS;
    ++gZfpDecodes;
    return e;
}

/// Hook (kernel end of a ray or a pass): adds the blocks the ray decoded to the pass's count.
void noteDecodes()
{
    if (gZfpDecodes != 0u) atomicAdd(decodedBlocks, gZfpDecodes);
    gZfpDecodes = 0u;
}
#else
void noteDecodes() {}
#if defined(BC_INTEGRATOR_FIXED) && !defined(BC_STAND_INS)
// A fixed step's sample, once stepReady() found every brick it reads resident, is read with fast
// lookups too: it lies in the current brick (emptyUntil() entered it), so a general step only
// does the bookkeeping (leaps, level, needs). A fast lookup reads the current brick's slot (or its
// constant: a brick left out as empty reads its minimum, as a general lookup does) and, for the
// gradient, a face neighbour that holds data; stepReady() found the neighbour a gradient lookup
// reaches resident, so it reads the bricks a general lookup reads, filtered as fast steps filter
// (float atlases: the texture unit). A sample in a brick the transfer function makes empty takes
// no gradient needs; should lossy slot values put it just outside the brick's range, its gradient
// near a face without a resident neighbour reads up to half a voxel beyond the apron (still in
// the atlas), weighted by that sample's near-zero opacity. Not where a lookup may read another
// brick than the one it addresses (BC_STAND_INS: a preview pass's coarser stand-in, a failed
// brick's minimum): those passes take general first samples. Step doubling keeps general first
// steps (raycast_points.comp).
#define BC_FAST_FIRST
#endif
#endif

int gLevel = 0;
// The brick of the ray's last integration sample (gBrickLevel -1: none yet).
int gBrickLevel = -1;
vec3 gBrickLo = vec3(BC_FAR), gBrickHi = vec3(-BC_FAR);  // the level coordinates it owns
vec3 gFastLo = vec3(BC_FAR), gFastHi = vec3(-BC_FAR);    // where fast steps may sample in it
uint gBrickRec = 0u, gBrickPage = 0u;
ivec3 gBrickCoord = ivec3(0);  // its position in its level's brick grid
ivec3 gBrickOrigin = ivec3(0);   // the atlas texel of its slot's first voxel
vec3 gBrickOffset = vec3(0.0);   // level coordinate - slot-local coordinate
bool gBrickReady = false;        // a general step found it, and every brick it read, resident
vec3 gUScale = vec3(0.0), gUBias = vec3(0.0), gULast = vec3(0.0);  // world position -> its level coordinate
vec3 gAtlasScale = vec3(0.0), gAtlasBias = vec3(0.0);  // level coordinate -> atlas texture coordinate
bool gBrickSlotted = false;      // it has a slot (else it is constant: gBrickConstant)
float gBrickConstant = 0.0;      // a constant brick's one value
#ifdef BC_EFFECT_SHADING
// Its six face neighbours (-x, +x, -y, +y, -z, +z), read by gradient lookups beyond its faces.
bool gFaceUsable[6];             // in the grid and resident with data
ivec3 gFaceOrigin[6];
vec3 gFaceOffset[6], gFaceBias[6];
bool gFaceSlotted[6];            // the neighbour has a slot (else it is constant: gFaceValue)
float gFaceValue[6];             // a constant neighbour's value
uint gFaceRec[6];
uint gFacesRead = 0u;            // bit f: fast lookups read the neighbour beyond face f
#endif
uint gNeeds[BC_MAX_NEEDS];
uint gNeedCount = 0u;  // bricks noted; the first gRequired are the ones the next step reads
uint gRequired = 0u;
uint gMissing = 0u;    // of the noted bricks, how many are not resident
uint gLastNoted = 0xFFFFFFFFu;  // the brick need() last marked in touched[] or used[] (one atomic per brick change)

/// The level a sample at ray parameter t uses: 0 for lod "full"; for "footprint" the level whose
/// voxel is closest to (not larger than) the pixel footprint at that distance.
int levelAt(float t)
{
    if (BP.atlas.w == 0) return 0;
    float footprint = P.counts.x == 0 ? t * BP.lod.x : BP.lod.y;  // in level-0 voxels
    int L = int(floor(log2(max(footprint, 1.0))));
    return clamp(L, 0, BP.geometry.w - 1);
}

/// Hook: a resume pass lists the suspended rays in rayList[]; a first pass casts points in order.
uint rayIndex(uint i) { return uResume != 0u ? rayList[uFirstPoint + i] : uFirstPoint + i; }

/// Hook: true in a pass that resumes suspended rays (their state is in states[]).
bool resuming() { return uResume != 0u; }

/// Records in the ray's flags that it read level L (finest and coarsest, see RayResult).
void noteLevel(int L)
{
    uint finest = max((gFlags >> BC_FLAG_LEVEL_SHIFT) & 15u, uint(15 - L));
    uint coarsest = max((gFlags >> (BC_FLAG_LEVEL_SHIFT + 4)) & 15u, uint(L));
    gFlags = (gFlags & 0xFFFFu) | (finest << BC_FLAG_LEVEL_SHIFT) | (coarsest << (BC_FLAG_LEVEL_SHIFT + 4));
}

/// Hook: each sample reads the level its distance calls for (first steps read it with fast
/// lookups, so it is noted here; general lookups note the level they read).
void beginSample(float t)
{
    gLevel = levelAt(t);
#ifdef BC_FAST_FIRST
    noteLevel(gLevel);
#endif
}

#if defined(BC_EFFECT_SHADING) || defined(BC_EFFECT_ISO_SURFACE)
vec3 gradientStep() { return P.voxelWorld.xyz * float(1 << gLevel); }
#endif

/// Level-L voxel coordinates of world position p, clamped to the outermost voxel centres:
/// trilinear there equals clamp-to-edge texturing (gradient lookups reach a voxel beyond the box).
vec3 levelCoord(vec3 p, int L) { return voxelCoord(p, BP.levelScale[L].xyz, vec3(BP.levelDims[L].xyz - 1)); }

/// The record of brick b of level L (the store's record order).
uint recordAt(ivec3 b, int L)
{
    ivec3 nb = BP.levelBricks[L].xyz;
    return uint(BP.levelDims[L].w) + uint(b.x + nb.x * (b.y + nb.y * b.z));
}

/// The record of the level-L brick that owns coordinate u, and its brick position b.
uint recordOf(vec3 u, int L, out ivec3 b)
{
    b = ownerBlock(u, BP.levelDims[L].xyz, BP.levelBricks[0].w);  // B is a power of two
    return recordAt(b, L);
}

/// Level-L voxel coordinates of world position p and its brick record.
uint brickOf(vec3 p, int L, out vec3 u, out ivec3 b)
{
    u = levelCoord(p, L);
    return recordOf(u, L, b);
}

bool hasSlot(uint page)
{
    uint slot = page & BC_PAGE_SLOT_MASK;
    return slot != 0u && slot != BC_PAGE_CONSTANT;
}

#ifdef BC_TEXEL_ZFP
/// The value at slot-local coordinate local of the slot whose payload starts at word origin.x:
/// the eight corners from the blocks they lie in, in the order and with the weights of
/// trilinearFetch, so a decoded brick gives what a cached one does.
float slotValue(ivec3 origin, vec3 local)
{
    vec3 f = floor(local);
    vec3 w = local - f;
    ivec3 i = ivec3(f);
    uint base = uint(origin.x);
    int nb = BP.codec.z;
    float c[8];
    for (int k = 0; k < 8; ++k) {
        ivec3 v = i + ivec3(k & 1, (k >> 1) & 1, k >> 2);
        ivec3 b = v >> 2;
        uint e = zfpEntry(base, uint(b.x + nb * (b.y + nb * b.z)));
        c[k] = BC_ZFP_CACHE(e, uint((v.x & 3) + 4 * (v.y & 3) + 16 * (v.z & 3)));
    }
    gWork += 9u + 8u * 9u;  // the corner loop and its cache searches
    float c00 = mix(c[0], c[1], w.x), c10 = mix(c[2], c[3], w.x), c01 = mix(c[4], c[5], w.x), c11 = mix(c[6], c[7], w.x);
    return mix(mix(c00, c10, w.y), mix(c01, c11, w.y), w.z);
}

/// The first payload word of the slot a page entry with a slot names.
ivec3 slotOrigin(uint page)
{
    uint slot = (page & BC_PAGE_SLOT_MASK) - 1u;
    uint index = (slot & 1023u) + uint(BP.atlas.x) * (((slot >> 10) & 1023u) + uint(BP.atlas.y) * (slot >> 20));
    return ivec3(int(index * uint(BP.codec.x)), 0, 0);
}
#else
#ifdef BC_TEXEL_QUANTISED
/// A code of a quantised slot as the value it stands for, computed as the cached decode pass
/// does (shaders/quant_decode_bricks.comp: precise, so no fused multiply-add).
float quantisedValue(ivec3 texel, vec2 scale)
{
    precise float v = scale.x + float(texelFetch(uAtlas, texel, 0).r) * scale.y;
    return v;
}

/// The value at slot-local coordinate local of the quantised slot whose first voxel is atlas
/// texel origin: the eight corners decoded, then trilinearFetch's weights and order.
float slotValue(ivec3 origin, vec3 local)
{
    vec3 f = floor(local);
    vec3 w = local - f;
    ivec3 i = origin + ivec3(f);
    ivec3 g = origin / BP.geometry.z;
    vec2 s = slotScales[g.x + BP.atlas.x * (g.y + BP.atlas.y * g.z)];
    ivec3 j = i + 1;  // the apron holds every upper neighbour
    float c000 = quantisedValue(i, s), c100 = quantisedValue(ivec3(j.x, i.y, i.z), s);
    float c010 = quantisedValue(ivec3(i.x, j.y, i.z), s), c110 = quantisedValue(ivec3(j.x, j.y, i.z), s);
    float c001 = quantisedValue(ivec3(i.x, i.y, j.z), s), c101 = quantisedValue(ivec3(j.x, i.y, j.z), s);
    float c011 = quantisedValue(ivec3(i.x, j.y, j.z), s), c111 = quantisedValue(j, s);
    float c00 = mix(c000, c100, w.x), c10 = mix(c010, c110, w.x), c01 = mix(c001, c101, w.x), c11 = mix(c011, c111, w.x);
    return mix(mix(c00, c10, w.y), mix(c01, c11, w.y), w.z);
}
#else
/// The value at slot-local coordinate local of the slot whose first voxel is atlas texel origin.
float slotValue(ivec3 origin, vec3 local)
{
    vec3 f = floor(local);
    ivec3 i = origin + ivec3(f);
    // The apron holds every upper neighbour, so the upper corner never needs clamping.
    return trilinearFetch(uAtlas, i, local - f, i + 1) * P.voxelWorld.w;
}
#endif

/// The atlas texel of the first voxel of the slot a page entry with a slot names (the slot's grid
/// position is packed into the entry: no integer division).
ivec3 slotOrigin(uint page)
{
    uint slot = (page & BC_PAGE_SLOT_MASK) - 1u;
    return ivec3(slot & 1023u, (slot >> 10) & 1023u, slot >> 20) * BP.geometry.z;
}
#endif

/// Makes the level-L brick owning coordinate u the ray's current brick.
void enterBrick(vec3 u, int L)
{
    ivec3 b;
    gBrickRec = recordOf(u, L, b);
    gBrickCoord = b;
    gBrickPage = pages[gBrickRec];
    gBrickLevel = L;
#ifdef BC_DATA_LOD
    gBrickRow = dataRows[gBrickRec];
#endif
    blockBox(b, BP.levelBricks[L].xyz, BP.levelBricks[0].w, gBrickLo, gBrickHi);
    gBrickOrigin = hasSlot(gBrickPage) ? slotOrigin(gBrickPage) : ivec3(0);
    gBrickOffset = vec3(b * BP.geometry.x - BP.geometry.y);
    gBrickSlotted = hasSlot(gBrickPage);  // a flag, not a NaN: GPU compilers may fold isnan away
    gBrickConstant = brickCells[gBrickRec].min;
    gBrickReady = false;
    gUScale = BP.levelScale[L].xyz / gBoxSize;
    gUBias = -P.boxMin.xyz * gUScale - 0.5;
    gULast = vec3(BP.levelDims[L].xyz - 1);
    gAtlasScale = 1.0 / vec3(BP.atlas.xyz * BP.geometry.z);
    gAtlasBias = (vec3(gBrickOrigin) - gBrickOffset + 0.5) * gAtlasScale;
    // Fast steps sample inside the box the brick owns (so they skip what the in-core path skips).
    gFastLo = gBrickLo;
    gFastHi = gBrickHi;
#ifdef BC_EFFECT_SHADING
    // A gradient lookup beyond a face reads the face neighbour's slot where it holds data. Where
    // it does not, fast samples keep the lookups in this slot: its apron A covers trilinear reads
    // from b B - A to (b + 1) B + A - 1, and a sixteenth of a voxel more covers the rounding of
    // their coordinates for grids up to 2^16 voxels a side.
    int B = BP.geometry.x, A = BP.geometry.y;
    ivec3 nb = BP.levelBricks[L].xyz;
    for (int f = 0; f < 6; ++f) {
        int a = f >> 1;
        bool up = (f & 1) != 0;
        ivec3 c = b;
        c[a] += up ? 1 : -1;
        bool inGrid = c[a] >= 0 && c[a] < nb[a];
        uint rec = recordAt(clamp(c, ivec3(0), nb - 1), L);  // a record to read even where the neighbour is outside
        uint page = pages[rec];
        gFaceRec[f] = rec;
        gFaceUsable[f] = inGrid && (page & BC_PAGE_SLOT_MASK) != 0u && (page & BC_PAGE_FAILED) == 0u;
        gFaceOrigin[f] = hasSlot(page) ? slotOrigin(page) : ivec3(0);
        gFaceOffset[f] = vec3(c * B - A);
        gFaceBias[f] = (vec3(gFaceOrigin[f]) - gFaceOffset[f] + 0.5) * gAtlasScale;
        gFaceSlotted[f] = hasSlot(page);
        gFaceValue[f] = brickCells[rec].min;
        if (gFaceUsable[f] || !inGrid) continue;
        if (up) gFastHi[a] = min(gBrickHi[a], float((b[a] + 1) * B + A - 2) - 0.0625);
        else gFastLo[a] = max(gBrickLo[a], float(b[a] * B - A + 1) + 0.0625);
    }
#endif
}

/// Hook: after a run of fast steps, notes the face neighbours they read as used (as general
/// lookups note every brick they read), once per run rather than per lookup.
void endFastSteps()
{
#ifdef BC_EFFECT_SHADING
    for (int f = 0; f < 6; ++f)
        if ((gFacesRead & (1u << uint(f))) != 0u) atomicOr(used[gFaceRec[f] >> 5], 1u << (gFaceRec[f] & 31u));
    gFacesRead = 0u;
#endif
}

/// Hook: true when the integration sample at t (with shading, its gradient too) can be read with
/// volumeValueFast(): a general step found the current brick ready and the sample is in its box.
bool fastReady(float t)
{
#ifdef BC_NO_FAST_STEPS
    return false;
#endif
    int L = gBrickLevel;
    return gBrickReady && levelAt(t) == L && inBox(levelCoord(at(t), L), gFastLo, gFastHi);
}

/// The value at level coordinate u of a slot (atlas texel origin, level coordinate offset and
/// atlas coordinate bias). Float atlases are filtered by the texture unit, as the in-core texture
/// is; integer ones from texel fetches with float weights, as in core.
float readSlot(vec3 u, ivec3 origin, vec3 offset, vec3 bias)
{
#if defined(BC_TEXEL_NORMALIZED) || defined(BC_TEXEL_ZFP) || defined(BC_TEXEL_QUANTISED)
    return slotValue(origin, u - offset);
#else
    return texture(uAtlas, u * gAtlasScale + bias).r * P.voxelWorld.w;
#endif
}

/// Level coordinate of p on the current brick's level: exact filtering computes it as the general
/// lookups and the in-core path do, so the weights agree to the bit.
vec3 fastCoord(vec3 p)
{
#if defined(BC_TEXEL_NORMALIZED) || defined(BC_TEXEL_ZFP) || defined(BC_TEXEL_QUANTISED)
    return levelCoord(p, gBrickLevel);
#else
    return clamp(p * gUScale + gUBias, vec3(0.0), gULast);
#endif
}

/// Hook: the value at p, read from the current brick (valid where fastReady() holds).
float volumeValueFast(vec3 p)
{
    float v = readSlot(fastCoord(p), gBrickOrigin, gBrickOffset, gAtlasBias);
#ifdef BC_DATA_LOD
    gValueRow = gBrickRow;
#endif
    return gBrickSlotted ? v : gBrickConstant;
}

#ifdef BC_EFFECT_SHADING
/// Hook: the value at p, a gradient step from a fast sample towards face f of the current brick
/// (-x, +x, -y, +y, -z, +z): beyond that face, read from the neighbour (fastReady() made sure it is
/// there), else from the current brick.
float volumeValueFastNear(vec3 p, int f)
{
    vec3 u = fastCoord(p);
    int a = f >> 1;
    bool across = gFaceUsable[f] && ((f & 1) != 0 ? u[a] >= gBrickHi[a] : u[a] < gBrickLo[a]);
    // Choose the slot first, so one read serves both cases (a branch would run both reads on a
    // SIMD CPU, and in a warp whose lanes differ).
    float v = readSlot(u, across ? gFaceOrigin[f] : gBrickOrigin, across ? gFaceOffset[f] : gBrickOffset,
                       across ? gFaceBias[f] : gAtlasBias);
    bool slotted = across ? gFaceSlotted[f] : gBrickSlotted;
    float c = across ? gFaceValue[f] : gBrickConstant;
    gFacesRead |= across ? 1u << uint(f) : 0u;
#ifdef BC_DATA_LOD
    gValueRow = across ? dataRows[gFaceRec[f]] : gBrickRow;
#endif
    return slotted ? v : c;
}
#elif defined(BC_EFFECT_ISO_SURFACE)
// Iso-surface crossings are shaded by general steps: fast steps take no gradient.
float volumeValueFastNear(vec3 p, int f) { return volumeValueFast(p); }
#endif

bool inBrick(vec3 u, int L) { return L == gBrickLevel && inBox(u, gBrickLo, gBrickHi); }

/// Hook: where the empty space around the empty brick holding the integration sample at t ends
/// along the ray (t when it is not empty), and its minimum, which samples there read. A footprint
/// level of detail also ends the space where the level changes (a little before, so rounding never
/// crosses it).
float emptyUntil(float t, out float value)
{
    int L = levelAt(t);
    vec3 u = levelCoord(at(t), L);
    if (!inBrick(u, L)) enterBrick(u, L);
    value = 0.0;
    if ((gBrickPage & BC_PAGE_EMPTY) == 0u) return t;
    value = brickCells[gBrickRec].min;
    // Leap over every brick within e - 1 of this one (all empty; their ranges overlap, so their
    // values lie on the side of an iso value that this minimum does), as the in-core path does.
    ivec3 r = ivec3((brickCells[gBrickRec].leap & ~BC_BLOCK_EMPTY) - 1u);
    ivec3 nb = BP.levelBricks[L].xyz;
    vec3 lo, hi;
    blockSpanBox(max(gBrickCoord - r, ivec3(0)), min(gBrickCoord + r, nb - 1), nb, BP.levelBricks[0].w, lo, hi);
    float te = boxExit(t, u, lo, hi, BP.levelScale[L].xyz);
    if (BP.atlas.w != 0 && P.counts.x == 0 && L + 1 < BP.geometry.w)
        te = min(te, exp2(float(L + 1)) / BP.lod.x * (1.0 - 1e-5));
    return te;
}

float volumeValue(vec3 p)
{
    int L = gLevel;
    vec3 u;
    ivec3 b;
    uint rec = brickOf(p, L, u, b);
    uint page = pages[rec];
    if (BP.lod.z != 0.0 && page == 0u) {
        // Preview: the finest coarser level that holds data (the host keeps the coarsest resident).
        gFlags |= BC_FLAG_STAND_IN;
        while (page == 0u && L + 1 < BP.geometry.w) {
            ++L;
            rec = brickOf(p, L, u, b);
            page = pages[rec];
        }
    }
    noteLevel(L);
#ifdef BC_DATA_LOD
    gValueRow = dataRows[rec];
#endif
    if (!hasSlot(page)) {
        if ((page & BC_PAGE_FAILED) != 0u) gFlags |= BC_FLAG_MISSING;
#ifdef BC_DATA_STRICT
        // A brick read as its minimum that need not be constant (left out as empty, or failed).
        if ((page & (BC_PAGE_EMPTY | BC_PAGE_FAILED)) != 0u) gValueStandIn = true;
#endif
        // Constant: every value is the minimum. Empty under the transfer function: any value in
        // range is transparent.
        return brickCells[rec].min;
    }
    // Weights from the brick-local coordinate (small numbers, as exact as the in-core path's).
    return slotValue(slotOrigin(page), u - vec3(b * BP.geometry.x - BP.geometry.y));
}

/// Whether an integration sample in the brick of page entry @p page is skipped as empty: the
/// transfer function makes the brick empty and it has no slot. A constant brick is resident
/// without a slot; where it is empty it counts as skipped, as a brick without data there would.
bool skipsAsEmpty(uint page)
{
    uint slot = page & BC_PAGE_SLOT_MASK;
    return (slot == 0u || slot == BC_PAGE_CONSTANT) && (page & BC_PAGE_EMPTY) != 0u;
}

/// Marks brick @p rec as skipped (@p skip) or read this pass, once per change of brick.
void noteRead(uint rec, bool skip)
{
    if (rec == gLastNoted) return;
    gLastNoted = rec;
    if (skip) atomicOr(touched[rec >> 5], 1u << (rec & 31u));
    else atomicOr(used[rec >> 5], 1u << (rec & 31u));
}

/// Notes the brick holding p at level L as read by the step (resident or not, so the host keeps
/// the resident ones while it loads the others), unless an integration sample may skip it as
/// empty under the transfer function. Counts the ones that are missing.
bool noteRecord(uint rec, bool allowEmpty)
{
    uint page = pages[rec];
    bool resident = (page & BC_PAGE_SLOT_MASK) != 0u;
    bool slotless = !resident || (page & BC_PAGE_SLOT_MASK) == BC_PAGE_CONSTANT;
    bool skip = allowEmpty && skipsAsEmpty(page);
    if (skip || resident) noteRead(rec, skip);
    const bool empty = (page & BC_PAGE_EMPTY) != 0u;
    if (skip) return true;
    if ((page & BC_PAGE_FAILED) != 0u) return empty;  // never loads; rays read its minimum
    if (!resident && BP.lod.z != 0.0) {
        gFlags |= BC_FLAG_STAND_IN;
        atomicOr(requested[rec >> 5], 1u << (rec & 31u));
        return empty;
    }
    if (resident && slotless) return empty;  // constant: always there, so never a need
    for (uint k = 0u; k < gNeedCount; ++k)
        if (gNeeds[k] == rec) return empty;
    if (!resident) ++gMissing;
    if (gNeedCount < uint(BC_MAX_NEEDS) - 1u) gNeeds[gNeedCount++] = rec;
    return empty;
}

bool need(vec3 p, int L, bool allowEmpty)
{
    vec3 u;
    ivec3 b;
    return noteRecord(brickOf(p, L, u, b), allowEmpty);
}

#ifdef BC_EFFECT_ISO_SURFACE
/// The iso-surface is bisected between the samples at ta and tb and shaded with a gradient where
/// it is hit: those lookups may fall anywhere in the box around that segment widened by one
/// gradient step, so every brick overlapping that box must be resident (at most 2 x 2 x 2: the
/// constructor limits steps to B - 2 voxels). Bricks that are empty under the transfer function and
/// do not contain the iso value may stay out: their values lie on one side of it, so bisection
/// decides the same with their minimum.
bool isoReady(float ta, float tb)  // hook
{
    gNeedCount = 0u;
    gMissing = 0u;
#ifdef BC_TEXEL_ZFP
    // The bisection and its gradient: lookups in at most eight blocks around the crossing. Begun
    // in a pass with that much budget left, else in the next (waiting for nothing).
    // (Fixed steps: one lookup more, the companion rule's next sample, perhaps in a ninth block;
    // the strict data bound: two more gradients, beside the crossing.)
#ifdef BC_DATA_STRICT
    const int isoLookups = 8 + 12;
#else
    const int isoLookups = 8;
#endif
    if (gWork != 0u && gWork + 9u * BC_BLOCK_ITERATIONS + uint(P.counts.w + isoLookups) * 81u >= uWorkBudget) {
        gRequired = 0u;
        return false;
    }
#endif
    vec3 h = gradientStep();
    vec3 pa = at(ta), pb = at(tb);
    vec3 u;
    ivec3 b0, b1;
    brickOf(min(pa, pb) - h, gLevel, u, b0);
    brickOf(max(pa, pb) + h, gLevel, u, b1);
    for (int z = b0.z; z <= b1.z; ++z)
        for (int y = b0.y; y <= b1.y; ++y)
            for (int x = b0.x; x <= b1.x; ++x) noteRecord(recordAt(ivec3(x, y, z), gLevel), true);
    gRequired = gNeedCount;
    return gMissing == 0u;
}
#endif

void needSample(float t)
{
    int L = levelAt(t);
    vec3 p = at(t);
    bool empty = need(p, L, true);
#ifdef BC_EFFECT_SHADING
    // The gradient's six neighbours need real values, so empty bricks count as missing there. A
    // sample in an empty brick reads a value the transfer function makes transparent, and
    // transparent samples take no gradient, so it needs no neighbours.
    if (empty) return;
    vec3 h = P.voxelWorld.xyz * float(1 << L);
    need(p + vec3(h.x, 0, 0), L, false);
    need(p - vec3(h.x, 0, 0), L, false);
    need(p + vec3(0, h.y, 0), L, false);
    need(p - vec3(0, h.y, 0), L, false);
    need(p + vec3(0, 0, h.z), L, false);
    need(p - vec3(0, 0, h.z), L, false);
#endif
}

/// Notes, as optional needs so one pass can serve many steps, the bricks the ray's next samples
/// cross over about two bricks' length (spacing h) after the one at tb.
void noteAhead(float tb, float h)
{
    float reach = 2.0 * float(BP.geometry.x) * min(P.voxelWorld.x, min(P.voxelWorld.y, P.voxelWorld.z));
    int count = min(256, int(ceil(reach / max(h, 1e-6))));
#ifdef BC_TEXEL_ZFP
    count = min(count, 16);  // its loop iterations count towards the pass's limit (uWorkBudget)
    gWork += uint(count) * uint(BC_MAX_NEEDS + 1);
#endif
    for (int k = 1; k <= count && gNeedCount < uint(BC_MAX_NEEDS) - 1u; ++k) {
        float t = tb + float(k) * h;
        if (t >= gTFar) break;
        need(at(t), levelAt(t), true);
    }
}

#ifdef BC_FAST_FIRST
// A fixed step's sample lies in the current brick (emptyUntil() entered it), so the bricks it reads
// are that brick and, with shading, the face neighbours its gradient's lookups reach, one voxel of
// its level away: enterBrick() read their pages. stepReady() checks those without a page-table
// lookup; where one is missing, suspend() lists them (a SIMD group runs the listing's code only
// once a ray, not on every step).
float gPendingT = 0.0, gPendingH = 0.0;  // the step a ray suspended at, whose needs suspend() lists
bool gPending = false;

/// Bit f (-x, +x, -y, +y, -z, +z): the gradient of a sample at level coordinate u of the current
/// brick reaches the face neighbour f (one voxel beyond: its box ends at lo and hi, unbounded at
/// the grid's faces, where lookups are clamped into this brick). The fast lookups then read that
/// neighbour where they cross the face; where they do not (a coordinate rounded to this side),
/// this brick's apron holds their corners: it covers half a voxel beyond the box.
uint gradientFaces(vec3 u)
{
    uint m = 0u;
    for (int a = 0; a < 3; ++a) {
        m |= u[a] - 1.0 < gBrickLo[a] ? 1u << uint(2 * a) : 0u;
        m |= u[a] + 1.0 >= gBrickHi[a] ? 2u << uint(2 * a) : 0u;
    }
    return m;
}

/// The bricks the step's sample at t reads, noted: the current brick, and unless the transfer
/// function makes it transparent (a transparent sample takes no gradient), the faces its
/// gradient reaches.
void noteStepBricks(float t)
{
    bool empty = noteRecord(gBrickRec, true);
#ifdef BC_EFFECT_SHADING
    if (empty) return;
    uint faces = gradientFaces(levelCoord(at(t), gBrickLevel));
    for (int f = 0; f < 6; ++f)
        if ((faces & (1u << uint(f))) != 0u) noteRecord(gFaceRec[f], false);
#endif
}

/// Hook (fixed steps): true when the bricks the sample at ta reads are there (see above). The
/// sample's own brick is marked as read or skipped, once per brick, and the face neighbours its
/// gradient reaches as read after its run of fast steps (endFastSteps()).
bool stepReady(float ta, float tb, float tc, bool withMid, float h)  // hook
{
    uint page = gBrickPage;
    bool resident = (page & BC_PAGE_SLOT_MASK) != 0u;
    bool empty = (page & BC_PAGE_EMPTY) != 0u;
    bool skip = skipsAsEmpty(page);
    bool ready = resident || skip;
#ifdef BC_EFFECT_SHADING
    uint faces = empty ? 0u : gradientFaces(levelCoord(at(ta), gBrickLevel));
    uint usable = 0u;
    for (int f = 0; f < 6; ++f) usable |= gFaceUsable[f] ? 1u << uint(f) : 0u;
    ready = ready && (faces & ~usable) == 0u;
    gFacesRead |= ready ? faces : 0u;  // read or not, the faces it needs count as used (endFastSteps())
#endif
    if (ready) noteRead(gBrickRec, skip);
    gBrickReady = ready && resident;
    gPending = !ready;
    gPendingT = ta;
    gPendingH = h;
    return ready;
}

/// The needs of the step a ray suspended at (stepReady()): the bricks it checked, then the ones ahead.
void listPendingNeeds()
{
    if (!gPending) return;
    gNeedCount = 0u;
    gMissing = 0u;
    noteStepBricks(gPendingT);
    gRequired = gNeedCount;
    noteAhead(gPendingT, gPendingH);
}
#else
void listPendingNeeds() {}

/// True when every brick the next step's samples (at ta, tb and, with withMid, tc) read is there.
/// Otherwise the needs are noted and, so one pass can serve many steps, the bricks the ray's next
/// samples cross over about two bricks' length (spacing h) are added as optional needs.
bool stepReady(float ta, float tb, float tc, bool withMid, float h)  // hook
{
    gNeedCount = 0u;
    gMissing = 0u;
#ifdef BC_TEXEL_ZFP
    // This pass's share of loop iterations is spent: suspend, waiting for nothing (a preview
    // pass, whose rays never wait for bricks, resumes them at once).
    if (gWork >= uWorkBudget) {
        gRequired = 0u;
        return false;
    }
    gWork += BC_STEP_ITERATIONS;
#endif
    needSample(ta);
    if (tb != ta) needSample(tb);
    if (withMid) needSample(tc);
    if (gMissing == 0u) {
        // Always in a preview pass: need() noted the missing bricks. The current brick (the first
        // sample's, from emptyUntil()) serves the fast steps after this one where it holds data
        // (a slot, or a constant brick: resident without one).
        gBrickReady = (gBrickPage & BC_PAGE_SLOT_MASK) != 0u && (gBrickPage & BC_PAGE_FAILED) == 0u;
        return true;
    }
    gRequired = gNeedCount;
    noteAhead(tb, h);
    return false;
}
#endif

/// Hook: the state a suspended ray saved.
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
    gPrev = BC_SAMPLE(s.prev.x, s.prev.y, s.prevEa);
    gPrevSpread = s.prev.z;
#ifdef BC_DATA_LOD
    gPrev.row = uint(s.prev.w);  // (iso crossings ask its value's error again: noteIsoNear)
#endif
    gJumpU = s.jumps.xyz;
    gJumpW = s.jumps.w;
    gCached = BC_SAMPLE(s.cached.x, s.cached.y, s.cachedEa);
#ifdef BC_DATA_LOD
    gCached.row = uint(s.cached.z);
#endif
    gLevel = int(s.progress.w);
    gRayError = s.errors.x;
    gDataSums = s.errors.yz;
    gDataColor = s.dataColor.rgb;
    gDataIsoT = s.dataColor.w;
    gDataHi = s.dataHi;
    gDataLo = s.dataLo;
    gComp = s.companion;
    gCompSeg0 = s.compSeg0;
    gCompSeg1 = s.compSeg1;
    gCompGroup = uint(s.errors.w);  // (gCompR: the first step after a resume is general)
}

/// Hook: saves the ray's state and lists it, with the bricks it waits for, for the host.
void suspend(uint i)
{
    noteDecodes();
    listPendingNeeds();
    RayState s;
    s.color = vec4(gColor, gT);
    s.interval = vec4(gTNear, gTFar, gPos, gStep);
    s.counters = uvec4(gSamples, gLookups, gSteps, gFlags);
    s.progress = uvec4(gSegment, gHavePrev ? 1u : 0u, gCacheValid ? 1u : 0u, uint(gLevel));
#ifdef BC_DATA_LOD
    s.prev = vec4(gPrev.t, gPrev.value, gPrevSpread, float(gPrev.row));
    s.cached = vec4(gCached.t, gCached.value, float(gCached.row), 0.0);
#else
    s.prev = vec4(gPrev.t, gPrev.value, gPrevSpread, 0.0);
    s.cached = vec4(gCached.t, gCached.value, 0.0, 0.0);
#endif
    s.prevEa = gPrev.ea;
    s.cachedEa = gCached.ea;
    s.errors = vec4(gRayError, gDataSums, float(gCompGroup));  // exact: groups < 2^24
    s.companion = gComp;
    s.compSeg0 = gCompSeg0;
    s.compSeg1 = gCompSeg1;
    s.dataColor = vec4(gDataColor, gDataIsoT);
    s.dataHi = gDataHi;
    s.dataLo = gDataLo;
    s.jumps = vec4(gJumpU, gJumpW);
    states[i] = s;
    // The suspended list and its needs are compact: entry k is the k-th ray to suspend this pass.
    uint slot = atomicAdd(suspendedCount, 1u);
    suspendedRays[slot] = i;
    // Entry 0: how many of the following are required; then the bricks, 0xFFFFFFFF-terminated.
    needs[slot * uint(BC_MAX_NEEDS)] = gRequired;
    for (uint k = 0u; k + 1u < uint(BC_MAX_NEEDS); ++k)
        needs[slot * uint(BC_MAX_NEEDS) + 1u + k] = k < gNeedCount ? gNeeds[k] : 0xFFFFFFFFu;
}
