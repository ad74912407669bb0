// SPDX-License-Identifier: MIT
// Data layouts shared by the ray-cast kernel and its C++ driver, defined once so they cannot drift.
// Valid GLSL 4.50 and C++17. Only vec4-sized members, so std140 and std430 agree with C++.
#ifdef __cplusplus
#pragma once
#include <cstdint>
#include <glm/glm.hpp>
namespace brickcast::gpu {
using vec2 = glm::vec2;
using vec4 = glm::vec4;
using ivec4 = glm::ivec4;
using uvec4 = glm::uvec4;
using uint = std::uint32_t;
#endif

// Per-frame parameters (uniform block, binding 0).
struct RaycastParams {
    vec4 camPosition;   // xyz: eye (perspective) or image-plane centre (orthographic)
    vec4 camForward;    // xyz: unit view direction
    vec4 camRight;      // xyz: unit right
    vec4 camUp;         // xyz: unit up
    vec4 camExtent;     // x: half width, y: half height (tan of half-angles or world units), z: W, w: H
    vec4 boxMin;        // xyz: world-space volume box
    vec4 boxMax;
    vec4 voxelWorld;    // xyz: one voxel in world units (for gradients), w: value scale (texel -> data units)
    vec4 background;    // rgb
    vec4 integrator;    // x: fixed step or initial step, y: tolerance, z: h_min, w: h_max
    vec4 termination;   // x: transmittance below which a ray stops, y: iso value, z: shading gradient reference,
                        // w: BC_DATA_ERROR: the most light a ray still gathers beyond where it stops, over its
                        // transmittance there (DataSlack::lightBeyond)
    vec4 shading;       // ambient, diffuse, specular, shininess
    vec4 isoColor;      // rgb
    ivec4 counts;       // x: projection (0 perspective, 1 orthographic), y: TF points, z: max steps, w: iso refinement steps
    vec4 dataError;     // BC_DATA_ERROR: x: value of slack bin 0's start, y: bins per data unit, z: bins a row
                        // (DataSlackBlock), w: the transfer function's largest emission (over rgb)
    vec4 dataDeltas[4]; // BC_DATA_ERROR: the value error of slack row r in [r / 4][r % 4] (gradients, iso crossings)
};

// One transfer-function control point (uniform block TfBlock, binding 1: uniform reads are much
// faster than storage-buffer reads on llvmpipe, 58 -> 93 M samples/s in bench/kernel_unshaded.json).
struct TfPoint {
    vec4 emissionAbsorption;  // rgb: emission per world unit, a: absorption per world unit
    vec4 position;            // x: scalar value in data units
};

// Data error (BC_DATA_ERROR, storage block DataSlackBlock, binding 0): for values v in bin k of
// row r, xy bound how much emission (largest over rgb) and absorption can change when v is off by
// up to row r's value error (src/render/error_bounds.h). One row, the volume's value error, but
// under BC_DATA_LOD: BC_DATA_LOD_ROWS, row r > 0 adding the r-th step of a ladder of the levels'
// differences from level 0, each brick reading its own (DataRowBlock, binding 3).
#define BC_DATA_SLACK_BINS 1024  // two a vec4
#define BC_DATA_LOD_ROWS 16

// One ray's result (storage buffer, binding 2).
struct RayResult {
    vec4 color;    // rgb: radiance composited over the background, a: opacity 1 - T
    vec4 error;    // x: the integrator's error estimate (rayErrorEstimate() of raycast_points.comp),
                   // y: first-order bound of the colour error from the data (BC_DATA_ERROR), both rgb norms
    uint samples;  // integration samples (volume lookups that define segments)
    uint lookups;  // all volume lookups: samples + gradient + iso refinement
    uint steps;    // integrator iterations (accepted and rejected steps)
    uint flags;    // BC_FLAG_* bits below; brick stores: bits 16..19 hold 15 - the finest level the ray read,
                   // bits 20..23 the coarsest level (both 0 when it took no sample)
};

// Brick-store volumes (uniform block BrickBlock, binding 2; volume_bricked.glsl).
#define BC_MAX_LEVELS 16
#define BC_MAX_NEEDS 24  // per suspended ray: 1 count of required needs + 23 bricks
#define BC_PAGE_EMPTY 0x80000000u      // the transfer function makes the brick fully transparent
#define BC_PAGE_FAILED 0x40000000u     // the brick could not be read (--tolerate-missing): rays read its minimum
#define BC_PAGE_SLOT_MASK 0x3FFFFFFFu  // 1 + (x | y << 10 | z << 20) of the slot in the atlas grid, or 0 when not resident
#define BC_PAGE_CONSTANT 0x3FFFFFFFu   // slot bits of a constant brick: resident without a slot, its value is its minimum
// Leap words (src/render/empty_space.h leapWords): per block of the in-core min/max grid, per brick
// of a level. A block the transfer function makes transparent holds BC_BLOCK_EMPTY | e, e >= 1: no
// block within chessboard distance e - 1 holds anything visible, so a ray leaps over all of them at
// once. Any other block holds its reach r >= 1: none within r - 1 is transparent.
#define BC_BLOCK_EMPTY 0x80000000u
struct BrickParams {
    ivec4 geometry;                     // x: brick size B, y: apron A, z: edge E = B + 2A, w: levels
    ivec4 atlas;                        // xyz: slots per axis of the atlas texture, w: lod (0 full, 1 footprint)
    ivec4 codec;                        // BC_TEXEL_ZFP: x: payload words per slot, y: bits per 4^3 block, z: blocks per axis, w: 4 (a block's side)
    vec4 lod;                           // x: footprint per unit distance / voxel (perspective), y: constant footprint / voxel (orthographic),
                                        // z: 1 for a preview pass (missing bricks: a coarser resident level stands in, rays never suspend)
    vec4 levelScale[BC_MAX_LEVELS];     // xyz: level-0 voxels / 2^L (texture coordinate -> level voxels)
    ivec4 levelDims[BC_MAX_LEVELS];     // xyz: voxels of level L, w: index of its brick (0,0,0)
    ivec4 levelBricks[BC_MAX_LEVELS];   // xyz: bricks per axis of level L; [0].w: log2 B
};

// A suspended ray's state (storage buffer, binding 5): enough to resume exactly.
struct RayState {
    vec4 color;      // rgb: radiance so far, a: transmittance
    vec4 interval;   // x: tNear, y: tFar, z: position (step doubling), w: step (step doubling)
    uvec4 counters;  // samples, lookups, steps, flags
    uvec4 progress;  // x: next segment (fixed), y: have previous sample, z: cached midpoint valid, w: level of the last sample
                     // (a pending iso-surface hit, BC_FLAG_ISO_PENDING, is bisected between prev and cached)
    vec4 prev;       // x: t, y: value of the previous accepted sample, z: the last step's spread (gPrevSpread),
                     // w: (BC_DATA_LOD) its slack row
    vec4 prevEa;
    vec4 cached;     // x: t, y: value of the cached midpoint sample, z: (BC_DATA_LOD) its slack row
    vec4 cachedEa;
    vec4 errors;     // x: summed local error estimates (step doubling), y, z: data error sums (gDataSums),
                     // w: the companion's pending group (gCompGroup, exact in a float below 2^24)
    vec4 companion;  // fixed step: the companion rule's colour and transmittance (gComp)
    vec4 compSeg0;   // fixed step: the companion's pending segments (gCompSeg0, gCompSeg1)
    vec4 compSeg1;
    vec4 dataColor;  // rgb: data error sum weighted by the colour so far (gDataColor), a: gDataIsoT
    vec4 dataHi;     // the data error bound's cap: brighter colour change and largest transmittance (gDataHi)
    vec4 dataLo;     // darker colour change and smallest transmittance (gDataLo)
    vec4 jumps;      // step doubling: jumps between steps, rgb: gJumpU, w: gJumpW
};

#ifdef __cplusplus
static_assert(sizeof(BrickParams) == 4 * 16 + 3 * BC_MAX_LEVELS * 16, "BrickParams must match std140");
static_assert(sizeof(RayState) == 16 * 16, "RayState must match std430");
static_assert(sizeof(RaycastParams) == 19 * 16, "RaycastParams must match std140");
static_assert(sizeof(TfPoint) == 32, "TfPoint must match std430");
static_assert(sizeof(RayResult) == 48, "RayResult must match std430");
}  // namespace brickcast::gpu
#endif

#define BC_MAX_TF_POINTS 256
#define BC_FLAG_HIT_BOX 1u
#define BC_FLAG_TERMINATED 2u
#define BC_FLAG_HIT_ISO 4u
#define BC_FLAG_STEP_CAP 8u
#define BC_FLAG_STAND_IN 16u  // brick stores, preview pass: a coarser level stood in for a missing brick
#define BC_FLAG_MISSING 32u   // brick stores: the ray read a brick that could not be loaded
#define BC_FLAG_ISO_PENDING 64u  // brick stores: suspended at an iso-surface crossing, waiting for its bricks
#define BC_FLAG_HIT_MESH 128u      // the ray met a mesh surface (BC_EFFECT_MESHES)
#define BC_FLAG_MESH_PENDING 256u  // the ray's first segment ends at a mesh surface not yet composited
#define BC_FLAG_COMPANION_MISS 512u  // fixed step: the iso-surface the ray hit lies between the companion rule's samples
#define BC_FLAG_TRUNCATED 1024u      // the driver ended the ray's loop before the ray did (llvmpipe's loop budget)
#define BC_FLAG_LEVEL_SHIFT 16
