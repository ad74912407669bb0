#version 450
// SPDX-License-Identifier: MIT
// Casts one ray per image-plane point: points[] in, results[] out. Full images pass every pixel
// centre; the adaptive sampler passes its new quadtree nodes. Emission-absorption always; the
// variant's defines (src/render/shader_variant.cpp makes them) add code only where a scene asks:
//   BC_INTEGRATOR_FIXED / BC_INTEGRATOR_STEP_DOUBLING   the integrator (exactly one)
//   BC_EFFECT_SHADING       gradient Blinn-Phong with a headlight on every sample with A > 0
//   BC_EFFECT_ISO_SURFACE   first crossing of the iso value, bisected, shaded, opaque
//   BC_EFFECT_MESHES        the nearest mesh surface at the ray's pixel (rasterised beforehand,
//                           src/render/mesh_layer.h) ends the volume's segment, is shaded and
//                           composited with its opacity; below 1, the ray goes on behind it
//   BC_VOLUME_TEXTURE / BC_VOLUME_BRICKED   the volume access (exactly one), a file of its own
//   BC_TEXEL_NORMALIZED     trilinear from texel fetches with float weights (u8/u16 volumes and
//                           atlases under "filter": "auto", every volume under "exact")
//   BC_TEXEL_ZFP            (bricked) slots hold zfp payloads, decoded per lookup (--gpu-decode direct)
//   BC_TEXEL_QUANTISED      (bricked) slots hold q8/q16 codes as integer texels, each corner decoded
//                           with its brick's min and step (--gpu-decode direct)
//   BC_RAY_ERROR            each ray also returns an estimate of its integration error (the
//                           sampler's renders: docs/error.md)
//   BC_DATA_ERROR           (with BC_RAY_ERROR) the volume's values are lossy (quantised, half, a
//                           lossy GPU codec): each ray also returns a bound of its colour error from them
//   BC_DATA_LOD             (bricked, with BC_DATA_ERROR) footprint level of detail: each brick's
//                           values also differ from level 0's by up to its own bound, so each
//                           sample reads the slack table's row of the brick it read (dataRows[])
//   BC_DATA_STRICT          (with BC_DATA_ERROR, shading or iso-surface) the bound also covers what
//                           the value error does to gradients and iso crossings (docs/error.md)
//   BC_STAND_INS            (bricked) a lookup may read another brick than the one it addresses (a
//                           preview pass's coarser level, a failed brick's minimum): each fixed
//                           step's first sample takes general lookups (BC_FAST_FIRST is not defined)
//
// Error estimates (docs/error.md): step doubling returns the sum of its accepted steps' local
// error estimates. A fixed-step ray also composites a companion rule from its own samples, the
// midpoint rule with step 3h on every third one (k = 3j + 1, the centre of segments 3j..3j+2;
// a group cut short by the ray's end, a surface or termination keeps the ray's own segments),
// and returns the difference scaled by what the two rules' orders make of it.
//
// A volume access provides these hooks (volume_texture.glsl, volume_bricked.glsl):
//   float volumeValue(vec3 p)    the value at world position p (general: any p, any time)
//   bool fastReady(float t)      the integration sample at t, and its gradient, can be read with
//                                volumeValueFast (inside the current brick, after a general step)
//   BC_FAST_ANYWHERE             (defined by an access whose fast lookups read every point, in
//                                core) fastReady() only says where the next general step may
//                                find empty space to leap over; fast steps are valid anywhere
//   BC_FAST_FIRST                (defined, for fixed steps, by an access whose fast lookups also
//                                read a step's sample once stepReady() found its bricks there: out
//                                of core) the fixed step after the checks reads its sample with
//                                fast lookups: a general step is then only the bookkeeping
//   float volumeValueFast(vec3 p)   the value at p, read from the current brick
//   float volumeValueFastNear(vec3 p, int face)   (shading) a gradient lookup of a fast sample
//                                towards face (-x, +x, -y, +y, -z, +z): the brick beyond it or this
//   void endFastSteps()          after each run of fast steps (bookkeeping they left for later)
//   vec3 gradientStep()          central-difference spacing (with shading or iso-surface)
//   float emptyUntil(float t, out float value)
//                                where the empty space (transparent under the transfer function)
//                                holding the integration sample at t ends along the ray, t when
//                                it is not in empty space; value: what samples there read
//   void beginSample(float t)    before each sample at ray parameter t (the level to read)
//   bool stepReady(float ta, float tb, float tc, bool withMid, float h)
//                                true when every sample of the next step (ta, tb and, withMid, tc;
//                                spacing h) can be read; false: the ray suspends before taking any
//   bool isoReady(float ta, float tb)   (iso-surface) the data around a crossing can be read
//   uint rayIndex(uint i)        the point invocation i casts
//   bool resuming()              this pass resumes suspended rays
//   void loadState(uint i)       restores ray i's saved state (resuming passes)
//   void suspend(uint i)         saves ray i's state for a later pass
//   void noteDecodes()           when a ray ends: adds what it decoded to the pass's counters
// A ray that suspends resumes exactly where it stopped, so no sample is taken twice. Integration
// samples in empty space are skipped without reading them, all but the last before the data (so
// the sample an iso-surface crossing is tested against holds a value read from the volume); the
// image is the same bit for bit, since a transparent segment changes neither colour nor
// transmittance. Skipped samples count as steps, not as samples or lookups. In core, fixed steps
// leave a run of fast steps for a general one (and its leap) only when no ray of their SIMD group
// still runs in its own (BC_FAST_GROUP): samples of empty space that a ray then takes are
// transparent, so the image is the same; only its sample count depends on its neighbours.
// The CPU reference (src/render/cpu_raycaster.cpp) follows the same steps in double precision.

// Votes across a SIMD group (anyInvocationARB), where the driver has them: BC_FAST_GROUP.
#extension GL_ARB_shader_group_vote : enable

layout(local_size_x = 64) in;

#include "raycast_layout.h"

layout(std140, binding = 0) uniform ParamsBlock { RaycastParams P; };
layout(std430, binding = 1) readonly buffer PointsBlock { vec2 points[]; };
layout(std430, binding = 2) writeonly buffer ResultsBlock { RayResult results[]; };
layout(std140, binding = 1) uniform TfBlock { TfPoint tfPoints[BC_MAX_TF_POINTS]; };
#ifdef BC_DATA_ERROR
layout(std430, binding = 0) readonly buffer DataSlackBlock { vec4 dataSlack[]; };
#endif
layout(location = 0) uniform uint uFirstPoint;
layout(location = 1) uniform uint uPointCount;

#include "common_ray.glsl"
#include "common_tf.glsl"
#include "common_integrate.glsl"

struct Sample {
    float t, value;
    vec4 ea;
#ifdef BC_DATA_ERROR
    vec2 slack;  // how much its (lit) emission and its absorption can change (take(): valueSlack(), litSlack())
#endif
#ifdef BC_DATA_LOD
    uint row;  // the slack table's row of the brick its value was read from
#endif
};
#if defined(BC_DATA_LOD)
#define BC_SAMPLE(t, v, ea) Sample(t, v, ea, vec2(0.0), 0u)
uint gValueRow = 0u;  // the row of the brick of the last volume lookup (volumeValue, volumeValueFast[Near])
uint gRowMax = 0u;    // the largest row of the lookups since take() began (its gradient's)
#define BC_KEEP_ROW(s) s.row = gRowMax = gValueRow
#define BC_NOTE_ROW() gRowMax = max(gRowMax, gValueRow)
#define BC_ROW(s) s.row
#define BC_ROW_MAX() gRowMax
#elif defined(BC_DATA_ERROR)
#define BC_SAMPLE(t, v, ea) Sample(t, v, ea, vec2(0.0))
#define BC_KEEP_ROW(s)
#define BC_NOTE_ROW()
#define BC_ROW(s) 0u
#define BC_ROW_MAX() 0u
#else
#define BC_SAMPLE(t, v, ea) Sample(t, v, ea)
#define BC_KEEP_ROW(s)
#define BC_NOTE_ROW()
#endif

// Per-ray state. The integrator's position lives here too, so a bricked ray can suspend and resume.
vec3 gOrigin = vec3(0.0), gDir = vec3(0.0, 0.0, 1.0), gBoxSize = vec3(1.0);
vec3 gColor = vec3(0.0);
float gT = 1.0;
uint gSamples = 0u, gLookups = 0u, gSteps = 0u, gFlags = 0u;
float gTNear = 0.0, gTFar = 0.0;
uint gSegment = 0u;             // fixed step: the next segment
float gPos = 0.0, gStep = 0.0;  // step doubling: position and step
Sample gPrev = BC_SAMPLE(0.0, 0.0, vec4(0.0)), gCached = BC_SAMPLE(0.0, 0.0, vec4(0.0));
bool gHavePrev = false, gCacheValid = false;
float gRayError = 0.0;        // step doubling: summed local error estimates of the accepted steps
float gPrevSpread = 0.0;      // step doubling: |ea(b) - ea(a)| of the last accepted step (noteCrossStepJump)
vec3 gJumpU = vec3(0.0);      // step doubling: jumps between steps, sum of w C_t - s T dc (noteCrossStepJump)
float gJumpW = 0.0;           // and the sum of w
vec4 gComp = vec4(0.0, 0.0, 0.0, 1.0);  // fixed: the companion rule's colour (rgb) and transmittance
vec4 gCompSeg0 = vec4(0, 0, 0, 1), gCompSeg1 = vec4(0, 0, 0, 1);  // fixed: the ray's segments 3g, 3g + 1 (segment())
uint gCompGroup = 0u;                             // fixed: the pending group g (segments 3g..3g+2)
uint gCompR = 0u;  // fixed: the place in its group of the sample the companion expects next
vec2 gDataSums = vec2(0.0);   // BC_DATA_ERROR: x: sum h T dE, y: sum h dA
vec3 gDataColor = vec3(0.0);  // BC_DATA_ERROR: sum h dA C (C: the colour before the segment)
// BC_DATA_ERROR, the bound's cap: how much brighter (gDataHi) and darker (gDataLo) the ray can be
// (rgb), with the transmittance it can have at most and at least (a): the ray again with every
// sample's emission raised (lowered) and absorption lowered (raised) by its slack.
vec4 gDataHi = vec4(0.0, 0.0, 0.0, 1.0), gDataLo = vec4(0.0, 0.0, 0.0, 1.0);
float gDataIsoT = 0.0;  // BC_DATA_ERROR: gDataHi.a where the exact ray's iso-surface may first differ (noteIsoNear)
#ifdef BC_DATA_STRICT
bool gValueStandIn = false;  // a lookup read a brick's minimum for values that need not be constant (hitIso)
#endif

vec3 at(float t) { return gOrigin + t * gDir; }

#include "common_trilinear.glsl"
#include "common_blocks.glsl"
#if defined(BC_VOLUME_BRICKED)
#include "volume_bricked.glsl"
#elif defined(BC_VOLUME_TEXTURE)
#include "volume_texture.glsl"
#else
#error "a variant names its volume access: BC_VOLUME_TEXTURE or BC_VOLUME_BRICKED"
#endif

float lookup(vec3 p)
{
    ++gLookups;
    float v = volumeValue(p);
    BC_NOTE_ROW();
    return v;
}

float lookupFast(vec3 p)
{
    ++gLookups;
    float v = volumeValueFast(p);
    BC_NOTE_ROW();
    return v;
}

#if defined(BC_EFFECT_SHADING) || defined(BC_EFFECT_ISO_SURFACE)
float lookupFastNear(vec3 p, int face)
{
    ++gLookups;
    float v = volumeValueFastNear(p, face);
    BC_NOTE_ROW();
    return v;
}
#endif

#ifdef BC_DATA_ERROR
/// The value error of slack row @p row (rounded up).
float rowDelta(uint row) { return P.dataDeltas[row >> 2u][row & 3u]; }

/// How much emission (largest over rgb) and absorption can change at value @p v when it is off by
/// up to row @p row's value error (the slack table).
vec2 valueSlack(float v, uint row)
{
    float k = floor((v - P.dataError.x) * P.dataError.y);
    if (!(k >= 0.0 && k < P.dataError.z)) return vec2(0.0);  // beyond the table the function is flat
    int i = int(row) * BC_DATA_SLACK_BINS + int(k);
    vec4 pair = dataSlack[i >> 1];
    return (i & 1) == 0 ? pair.xy : pair.zw;
}

#ifdef BC_DATA_STRICT
/// The gradient's error where each of its lookups is off by up to @p delta: delta / h per
/// component (central differences of spacing h).
float gradientError(float delta) { return delta * length(1.0 / gradientStep()); }

/// The range of c = |n . d| for a gradient of magnitude @p g (0: flat) off by up to @p dg:
/// |a/|a| - b/|b|| <= 2 |a - b| / |a|, and c moves by at most as much as the unit normal.
vec2 cosineRange(float c, float g, float dg)
{
    if (!(dg > 0.0)) return vec2(c);
    if (!(g > dg)) return vec2(0.0, 1.0);  // the exact gradient may point anywhere (or be flat)
    float dn = min(2.0, 2.0 * dg / g);
    return vec2(max(c - dn, 0.0), min(c + dn, 1.0));
}
#endif

#if defined(BC_DATA_STRICT) && defined(BC_EFFECT_SHADING)
/// The shading weight k(|g|) = |g| / (|g| + r): 0 where flat, 1 for an infinite gradient.
float shadingWeight(float g)
{
    if (!(g > 0.0)) return 0.0;
    return isinf(g) || !(P.termination.z > 0.0) ? 1.0 : g / (g + P.termination.z);
}

/// The lit colour E (1 - k + k (a0 + a1 c)) + k a2 c^w A: rising in E, A and c, linear in k.
vec3 shadeLit(vec3 e, float a, float c, float k)
{
    return e * (1.0 - k + k * (P.shading.x + P.shading.y * c)) + k * P.shading.z * pow(c, P.shading.w) * a;
}

/// How far (largest over rgb) lit colour @p lit can lie from the exact values', the sample's
/// emission @p e and absorption @p a before shading off by @p d (valueSlack()), its gradient's
/// magnitude @p g and cosine @p c (@p taken: read at all, only where a > 0) by @p dg. As the CPU
/// reference's litSlack() (src/render/error_bounds.h).
float litSlack(vec3 e, float a, vec2 d, bool taken, float g, float c, float dg, vec3 lit)
{
    vec3 eLo = max(e - d.x, vec3(0.0)), eHi = max(e, min(e + d.x, vec3(P.dataError.w)));
    float aLo = max(a - d.y, 0.0), aHi = a + d.y;
    vec3 lo = eLo, hi = eHi;  // the exact sample absorbs nothing: unlit
    if (aHi > 0.0) {
        vec2 cr = taken ? cosineRange(c, g, dg) : vec2(0.0, 1.0);
        float kLo = aLo > 0.0 && taken ? shadingWeight(max(g - dg, 0.0)) : 0.0;
        float kHi = taken ? shadingWeight(g + dg) : 1.0;
        hi = max(shadeLit(eHi, aHi, cr.y, kLo), shadeLit(eHi, aHi, cr.y, kHi));
        lo = min(shadeLit(eLo, aLo, cr.x, kLo), shadeLit(eLo, aLo, cr.x, kHi));
    }
    vec3 m = max(hi - lit, lit - lo);
    return max(max(m.x, m.y), max(m.z, 0.0));
}
#endif

/// Adds a segment of length @p h at sample @p s to the data error sums: a value off by up to
/// the volume's error changes E by at most dE and A by at most dA there (s.slack); the
/// ray's colour then changes by at most e^S (sum h T dE + sum h dA (C_final - C)) per channel,
/// S = sum h dA (docs/error.md derives it). Also carries the cap: the ray's colour with the
/// segment's emission and absorption moved by the slack towards brighter and towards darker.
/// @p seg: the sample's segment (what composite() adds).
void noteData(Sample s, float h, vec4 seg)
{
    vec2 d = s.slack;
    vec4 ea = s.ea;
    gDataSums += vec2(h * gT * d.x, h * d.y);
    gDataColor += (h * d.y) * gColor;
#if defined(BC_DATA_STRICT) && defined(BC_EFFECT_SHADING)
    vec3 up = ea.rgb + d.x;  // d.x is the lit colour's slack: it may exceed the largest emission
#else
    // No value's emission exceeds the transfer function's largest (shaded emission may already).
    vec3 up = max(ea.rgb, min(ea.rgb + d.x, vec3(P.dataError.w)));
#endif
    vec4 hi = segment(vec4(up, max(ea.a - d.y, 0.0)), h);
    vec4 lo = segment(vec4(max(ea.rgb - d.x, vec3(0.0)), ea.a + d.y), h);
    gDataHi.rgb += gDataHi.a * hi.rgb - gT * seg.rgb;
    gDataHi.a *= hi.a;
    gDataLo.rgb += gT * seg.rgb - gDataLo.a * lo.rgb;
    gDataLo.a *= lo.a;
    // The ray through the exact values may stop here (its transmittance is at least the darker
    // variant's): it keeps at least what the darker one has so far, and nothing more is sure.
    if (gDataLo.a < P.termination.x) gDataLo.a = 0.0;
}
#define BC_NOTE_DATA(s, h, seg) noteData(s, h, seg)
#else
#define BC_NOTE_DATA(s, h, seg)
#endif

/// The cap's share of a surface of colour @p surf and opacity @p alpha composited now (an
/// iso-surface, a mesh, the background): it changes with the transmittance in front of it; in
/// the exact data the surface may be as dark as @p surfLo and as bright as @p surfHi.
void noteDataSurface(vec3 surf, float alpha)
{
#ifdef BC_DATA_ERROR
    gDataHi.rgb += (gDataHi.a - gT) * alpha * surf;
    gDataHi.a *= 1.0 - alpha;
    gDataLo.rgb += (gT - gDataLo.a) * alpha * surf;
    gDataLo.a *= 1.0 - alpha;
#endif
}
#ifdef BC_DATA_STRICT
void noteDataSurface(vec3 surf, float alpha, vec3 surfLo, vec3 surfHi)
{
    gDataHi.rgb += (gDataHi.a * surfHi - gT * surf) * alpha;
    gDataHi.a *= 1.0 - alpha;
    gDataLo.rgb += (gT * surf - gDataLo.a * surfLo) * alpha;
    gDataLo.a *= 1.0 - alpha;
}
#endif

#ifdef BC_EFFECT_ISO_SURFACE
/// Iso-surfaces in lossy data: the exact value of sample @p s may lie on the iso value's other
/// side. Then the exact ray may cross (or not cross) where this one does not (does): from there
/// on its course is unknown. The cap takes the most light it could gather beyond
/// (P.termination.w) times the brighter variant's transmittance there, the first such sample's,
/// and the darker variant keeps what it has (the exact ray may end at a surface here).
void noteIsoNear(Sample s)
{
#ifdef BC_DATA_STRICT
    if (abs(s.value - P.termination.y) <= rowDelta(BC_ROW(s))) {
        gDataIsoT = max(gDataIsoT, gDataHi.a);
        gDataLo.a = 0.0;
    }
#endif
}
#endif

/// The data error bound of the finished ray (rgb norm), its colour @p c over the background.
float dataErrorBound(vec3 c)
{
#ifdef BC_DATA_ERROR
    float linear = exp(gDataSums.y) * length(vec3(gDataSums.x) + gDataSums.y * c - gDataColor);
    float hiT = gDataHi.a;  // in front of the background
    // The exact ray may have stopped early (or met an opaque surface), or met an iso-surface this
    // one passed, or passed the one this one met (noteIsoNear).
    bool stopped = gDataLo.a == 0.0 || gDataIsoT > 0.0;
    noteDataSurface(P.background.rgb, 1.0);
    // A ray that stops early (transmittance below the threshold, a step cap): the same ray through
    // the exact values may go on where the brighter variant's transmittance is still above the
    // threshold, gathering at most that times the most light any medium gives (P.termination.w).
    bool cut = (gFlags & (BC_FLAG_TERMINATED | BC_FLAG_STEP_CAP | BC_FLAG_TRUNCATED)) != 0u;
    vec3 hi = gDataHi.rgb + (cut && hiT >= P.termination.x ? hiT * P.termination.w : 0.0) +
              (gDataIsoT > 0.0 ? gDataIsoT * P.termination.w : 0.0);
    float cap = length(max(max(hi, gDataLo.rgb), vec3(0.0)));
    // The first-order bound sees neither stop; NaN (inf * 0) gives the cap.
    return !cut && !stopped && linear < cap ? linear : cap;
#else
    return 0.0;
#endif
}

void composite(vec4 seg)
{
    gColor += gT * seg.rgb;
    gT *= seg.a;
}

void compositeCompanion(vec4 seg)
{
    gComp.rgb += gComp.a * seg.rgb;
    gComp.a *= seg.a;
}

/// The integrator's error estimate of the finished ray (rgb norm), its colour @p c over the background.
float rayErrorEstimate(vec3 c)
{
#ifndef BC_RAY_ERROR
    return 0.0;
#elif defined(BC_INTEGRATOR_FIXED)
    // Midpoint rules err by c h^2: the 3h rule by 9 times the ray's, so |C - C3| is 8 times the
    // ray's error where the integrand is smooth, about 9 times where its error comes from corners
    // (voxel edges, transfer-function points) at random places between samples. An iso-surface
    // the companion steps over (a crossing shorter than 3h) is a first-order miss: there the
    // difference is about sqrt(2) times the ray's error, in the mean square over such rays.
    float k = (gFlags & BC_FLAG_COMPANION_MISS) != 0u ? 0.7071 : 0.125;
    return k * length(c - (gComp.rgb + gComp.a * P.background.rgb));
#else
    // The jumps between steps, propagated to the ray's end (noteCrossStepJump).
    return gRayError + length(c * gJumpW - gJumpU);
#endif
}

bool terminated()
{
    if (gT < P.termination.x) {
        gFlags |= BC_FLAG_TERMINATED;
        return true;
    }
    return false;
}

#ifdef BC_EFFECT_ISO_SURFACE
bool crossesIso(float a, float b) { return (a < P.termination.y) != (b < P.termination.y); }
#endif

#ifdef BC_INTEGRATOR_FIXED
/// Where segment k of n (spacing h) begins and ends: the last one ends at gTFar.
vec2 segmentEnds(uint k, uint n, float h)
{
    float t0 = gTNear + float(k) * h;
    return vec2(t0, k + 1u == n ? gTFar : min(t0 + h, gTFar));
}

/// The pending group whole: its centre sample over 3h. Its segment of length h has colour
/// E (1 - t) / A and transmittance t; over 3h they are E (1 - t^3) / A = E (1 - t) / A (1 + t + t^2)
/// and t^3, with no exp and no division (as stable as segment() as A -> 0).
void companionFull()
{
    float t = gCompSeg1.a;
    compositeCompanion(vec4(gCompSeg1.rgb * (1.0 + t + t * t), t * t * t));
    gCompSeg0 = gCompSeg1 = vec4(0, 0, 0, 1);
}

/// The pending group's taken samples over their own segments, as the ray composited them.
void companionPartial()
{
    compositeCompanion(gCompSeg0);
    compositeCompanion(gCompSeg1);
    gCompSeg0 = gCompSeg1 = vec4(0, 0, 0, 1);
}

/// The companion rule's part of sample k of n, after the ray composited it as segment @p seg.
/// Samples in skipped space are transparent: a group whose samples were skipped is composited
/// when the next taken sample lies beyond it; the last segment's group is composited as the ray
/// took it.
void companionStepAny(uint k, uint n, vec4 seg)
{
    uint g = k / 3u, r = k - 3u * g;
    if (g != gCompGroup) {
        companionFull();  // it ended in skipped space, before the last segment
        gCompGroup = g;
    }
    if (r == 0u) gCompSeg0 = seg;
    else if (r == 1u) gCompSeg1 = seg;
    if (k + 1u == n) {
        // The group of the last segment (perhaps cut short): as the ray took it.
        companionPartial();
        if (r == 2u) compositeCompanion(seg);
        gCompGroup = g + 1u;
    } else if (r == 2u) {
        companionFull();
        gCompGroup = g + 1u;
    }
    gCompR = r == 2u ? 0u : r + 1u;
}

/// The companion rule's part of sample k of n, after the ray composited it as segment @p seg, in
/// the usual case: the sample after the last one it saw, not the last segment. Without branches
/// (the lanes of a SIMD vector stay together). Fast steps take only this case (integrate() leaves
/// the last segment to a general step, and skips and resumes happen in general steps); general
/// steps call companionStepAny(), which also handles it.
void companionStep(uint k, uint n, vec4 seg)
{
    const vec4 none = vec4(0, 0, 0, 1);
    uint r = gCompR;
    vec4 s0 = r == 0u ? seg : gCompSeg0;
    vec4 s1 = r == 0u ? none : r == 1u ? seg : gCompSeg1;
    float t = s1.a;
    compositeCompanion(r == 2u ? vec4(s1.rgb * (1.0 + t + t * t), t * t * t) : none);
    gCompSeg0 = r == 2u ? none : s0;
    gCompSeg1 = r == 2u ? none : s1;
    gCompGroup += r == 2u ? 1u : 0u;
    gCompR = r == 2u ? 0u : r + 1u;
}

/// Where the ray's integration stopped at sample @p kEnd (its last, a crossing or termination):
/// the pending group is whole if it ends before, else it keeps the ray's own segments.
void companionEnd(uint kEnd)
{
    if (3u * gCompGroup + 2u < kEnd) companionFull();
    else companionPartial();
}

/// The segment count of the ray's interval (as integrate() finds it).
uint segmentCount(float h) { return uint(min(ceil((gTFar - gTNear) / h), float(P.counts.z))); }

/// Where the companion takes its first sample at or after sample k: the ray parameter of
/// sample 3j + 1 >= k, or of the last sample.
float companionNext(uint k, uint n, float h)
{
    // In the group of the last segment the companion takes the ray's own samples.
    if (3u * (k / 3u) + 2u >= n - 1u) {
        vec2 e = segmentEnds(k, n, h);
        return 0.5 * (e.x + e.y);
    }
    uint r = k % 3u;
    uint c = r == 1u ? k : r == 0u ? k + 1u : k + 2u;
    vec2 e = segmentEnds(min(c, n - 1u), n, h);
    return 0.5 * (e.x + e.y);
}
#endif

// What one integrator step found: go on, the ray is finished, or an iso-surface crossing lies
// between gIsoLo and gIsoHi (bisected outside the step, where every lookup may be general).
const uint BC_GO_ON = 0u, BC_DONE = 1u, BC_CROSSING = 2u;
Sample gIsoLo, gIsoHi;

// Each step exists twice: with general lookups, and with fast lookups that read only the current
// brick (valid while fastReady() holds). A step taken inside the brick costs what an in-core step
// costs; the bookkeeping stays outside the inner loops. Where the access defines BC_FAST_FIRST,
// the fixed step after the bookkeeping reads its sample with fast lookups too: a SIMD group runs
// every step in its loop body (llvmpipe both sides of a branch, a warp its slowest lane's), so a
// general step's lookups cost the whole group on every iteration, a fifth of the out-of-core
// kernel's instructions (docs/performance.md, "The first sample fast").
#define BC_LOOKUP lookup
#define BC_LOOKUP_NEAR(p, face) lookup(p)
#define BC_GRADIENT gradient
#define BC_TAKE take
#define BC_FIXED_STEP fixedStep
#define BC_DOUBLING_STEP doublingStep
#include "integrate_step.glsl"
#undef BC_LOOKUP
#undef BC_LOOKUP_NEAR
#undef BC_GRADIENT
#undef BC_TAKE
#undef BC_FIXED_STEP
#undef BC_DOUBLING_STEP
#ifdef BC_NO_FAST_STEPS
// The access never takes fast steps (fastReady() is false): one copy of the steps serves.
#define gradientFast gradient
#define takeFast take
#define fixedStepFast fixedStep
#define doublingStepFast doublingStep
#else
#define BC_LOOKUP lookupFast
#define BC_LOOKUP_NEAR(p, face) lookupFastNear(p, face)
#define BC_GRADIENT gradientFast
#define BC_TAKE takeFast
#define BC_FIXED_STEP fixedStepFast
#define BC_DOUBLING_STEP doublingStepFast
#define BC_FAST_LOOKUPS
#include "integrate_step.glsl"
#endif
#ifdef BC_FAST_FIRST
// The fixed step after the general checks, which found every brick it reads there: fast lookups,
// with the level choice and the companion rule's bookkeeping of a general step. (Step doubling
// keeps general first steps: a step's samples may lie in two bricks, and a SIMD group whose
// lanes took both kinds of first step would run both; docs/performance.md measured +5 %.)
#undef BC_TAKE
#undef BC_FIXED_STEP
#define BC_TAKE takeFirst
#define BC_FIXED_STEP fixedStepFirst
#define BC_FIRST_STEP
#include "integrate_step.glsl"
#else
#define fixedStepFirst fixedStep
#endif

/// A surface of colour @p base shaded at cosine @p c to the ray (headlight, both sides).
vec3 surfaceShade(vec3 base, float c) { return base * (P.shading.x + P.shading.y * c) + vec3(P.shading.z * pow(c, P.shading.w)); }

#ifdef BC_EFFECT_ISO_SURFACE
/// The iso-surface's colour at cosine @p c to the ray.
vec3 isoShade(float c) { return surfaceShade(P.isoColor.rgb, c); }

void hitIso(Sample lo, Sample hi)
{
    float iso = P.termination.y;
#if defined(BC_INTEGRATOR_FIXED) && defined(BC_RAY_ERROR)
    // The companion sees this crossing only if its own samples straddle it: the one before lies
    // on lo's side (no crossing came earlier), so it depends on its next one.
    float h0 = P.integrator.x;
    uint n0 = segmentCount(h0);
    float tc = companionNext(gSegment - 1u, n0, h0);
    bool companionHits = tc == hi.t ? true : crossesIso(lo.value, lookup(at(tc)));
#elif defined(BC_RAY_ERROR)
    // Step doubling: would samples twice as far apart have seen this crossing? The sample one
    // spacing beyond hi decides (the one before lo lies on lo's side).
    bool coarserHits = crossesIso(lo.value, lookup(at(min(hi.t + (hi.t - lo.t), gTFar))));
#endif
#ifdef BC_DATA_STRICT
    vec2 bracket = vec2(lo.t, hi.t);  // the two samples the exact ray crosses between too
    gValueStandIn = false;
#ifdef BC_DATA_LOD
    gRowMax = max(lo.row, hi.row);  // and the rows of every lookup from here on
#endif
#endif
    for (int k = 0; k < P.counts.w; ++k) {
        float tm = 0.5 * (lo.t + hi.t);
        float vm = lookup(at(tm));
        if ((vm < iso) == (lo.value < iso)) { lo.t = tm; lo.value = vm; }
        else { hi.t = tm; hi.value = vm; }
    }
    float dv = hi.value - lo.value;
    float w = dv != 0.0 ? clamp((iso - lo.value) / dv, 0.0, 1.0) : 0.5;
    vec4 g = gradient(at(lo.t + w * (hi.t - lo.t)));
    float c = g.w > 0.0 ? abs(dot(g.xyz, gDir)) : 1.0;
    vec3 surf = isoShade(c);
#if defined(BC_INTEGRATOR_STEP_DOUBLING) && defined(BC_RAY_ERROR)
    // A crossing the coarser samples step over is a first-order miss: over rays whose chord
    // through the surface is shorter than 2h, the mean square of what the coarser samples miss
    // equals the ray's own (docs/error.md), about the surface against what lies behind it.
    if (!coarserHits) gRayError += gT * length(surf - P.background.rgb);
#endif
#ifndef BC_DATA_STRICT
    noteDataSurface(surf, 1.0);
#else
    // Its normal from lossy values: off as a lit sample's is (litSlack()). And the exact values
    // cross where these are within delta of the iso value: about delta / |dv/dt| either side (the
    // bisection's last slope), within the bracket; the normals there, off as this one, estimate
    // how far the shift turns it (docs/error.md).
    float delta = rowDelta(BC_ROW_MAX());  // the bracket's, the bisection's and the gradient's rows
    float tl = lo.t + w * (hi.t - lo.t);
    float slope = hi.t > lo.t ? abs(dv) / (hi.t - lo.t) : 0.0;
    float shift = slope > 0.0 ? delta / slope : bracket.y - bracket.x;
    vec2 sides[2];  // each side's cosine and gradient magnitude
    for (int side = 0; side < 2; ++side) {
        vec4 gs = gradient(at(clamp(side == 0 ? tl - shift : tl + shift, bracket.x, bracket.y)));
        sides[side] = vec2(gs.w > 0.0 ? abs(dot(gs.xyz, gDir)) : 1.0, gs.w);
    }
    float dg = gradientError(rowDelta(BC_ROW_MAX()));  // every lookup's row
    vec2 cr = cosineRange(c, g.w, dg);
    for (int side = 0; side < 2; ++side) {
        vec2 rs = cosineRange(sides[side].x, sides[side].y, dg);
        cr = vec2(min(cr.x, rs.x), max(cr.y, rs.y));
    }
    // A gradient read from a brick's stand-in minimum may point anywhere.
    if (gValueStandIn) cr = vec2(0.0, 1.0);
    noteDataSurface(surf, 1.0, isoShade(cr.x), isoShade(cr.y));
#endif
    gColor += gT * surf;
    gT = 0.0;
    gFlags |= BC_FLAG_HIT_ISO;
#if defined(BC_INTEGRATOR_FIXED) && defined(BC_RAY_ERROR)
    if (companionHits) {
        gComp.rgb += gComp.a * surf;
        gComp.a = 0.0;
    } else {
        gFlags |= BC_FLAG_COMPANION_MISS;  // the companion goes on past it: to the background
    }
#endif
}

/// Bisects and shades the crossing between lo and hi; false when the ray must first wait (the data
/// around the crossing is missing: the ray keeps the bracketing samples in gPrev and gCached and
/// resumes with the bisection).
bool finishIso(Sample lo, Sample hi)
{
    bool ready = isoReady(lo.t, hi.t);
    // hitIso() also reads one sample beyond: the companion's next (fixed steps) or, stepping
    // twice as far, the next (step doubling). Its data is checked apart, as a point: a span up
    // to it could cover more bricks than a suspended ray can wait for.
#if defined(BC_INTEGRATOR_FIXED) && defined(BC_RAY_ERROR)
    float tNext = companionNext(gSegment - 1u, segmentCount(P.integrator.x), P.integrator.x);
    if (ready && tNext != hi.t) ready = isoReady(tNext, tNext);
#elif defined(BC_RAY_ERROR)
    float tNext = min(hi.t + (hi.t - lo.t), gTFar);
    if (ready) ready = isoReady(tNext, tNext);
#endif
    if (!ready) {
        gPrev = lo;
        gCached = hi;
        gFlags |= BC_FLAG_ISO_PENDING;
        return false;
    }
    gFlags &= ~BC_FLAG_ISO_PENDING;
    hitIso(lo, hi);
    return true;
}
#endif

/// Where a step's result leaves the ray: true when finished, false when suspended.
bool settle(uint r)
{
#ifdef BC_EFFECT_ISO_SURFACE
    if (r == BC_CROSSING) return finishIso(gIsoLo, gIsoHi);
#endif
    return true;
}

// Each integrator returns true when the ray is finished and false when it suspended (stepReady()
// found data of the next step missing, and nothing of that step was taken; or finishIso() waits).
// A step begins with emptyUntil() and the general checks; the steps after it that stay inside the
// current brick (fastReady()) follow in an inner loop.
#ifdef BC_INTEGRATOR_FIXED
void startIntegrator()
{
    gSegment = 0u;
    gCompGroup = 0u;
    gCompSeg0 = gCompSeg1 = vec4(0, 0, 0, 1);
    gCompR = 0u;
}

/// The midpoint of segment k of n (spacing h).
float midpoint(uint k, uint n, float h)
{
    vec2 e = segmentEnds(k, n, h);
    return 0.5 * (e.x + e.y);
}

/// Skips the segments from gSegment on whose midpoints lie in the empty space that the sample
/// at tm begins, all but the last of them; true when it skipped any.
bool skipEmpty(uint n, float h, float tm)
{
    float value;
    float te = emptyUntil(tm, value);
    if (!(te > tm)) return false;
#ifdef BC_EFFECT_ISO_SURFACE
    if (gHavePrev && crossesIso(gPrev.value, value)) return false;  // a crossing before this space
#endif
    // The last midpoint before te: an estimate, corrected both ways.
    uint last = uint(clamp(floor((te - gTNear) / h - 0.5), float(gSegment), float(n - 1u)));
    while (last > gSegment && !(midpoint(last, n, h) < te)) --last;
    while (last + 1u < n && midpoint(last + 1u, n, h) < te) ++last;
    if (last == gSegment) return false;
    gSteps += last - gSegment;
    gPrev = BC_SAMPLE(midpoint(last - 1u, n, h), value, vec4(0.0));
    gHavePrev = true;
    gSegment = last;
    return true;
}

// A SIMD group runs each loop until its last ray leaves it: a ray whose run of fast steps ends
// (at empty space to leap over) waits for the others' runs to end, and the rays of a group then
// take their general steps together. Where fast steps are valid anywhere (in core) and a
// transparent sample changes nothing, a ray goes on with fast steps while any ray of its group
// still runs in its own: its samples of empty space cost no more than its waiting would, and the
// group leaves the loop once (docs/performance.md: the in-core kernel's instructions fell by a
// quarter to a third on the MRI and the CT-like solid). Not with data error bounds, whose slack
// may be positive in a sample of space the leap passes over without reading.
//
// Leap, then step: a leap over empty space is followed by the general step after it in the same
// iteration of the integrator's loop, not the next one. Each iteration runs the whole loop body for
// the SIMD group (llvmpipe executes both sides of every branch; a warp waits for its slowest lane),
// so a leap that ended the iteration cost the group a general step's code for nothing: a third of
// the out-of-core kernel's iterations, two fifths of the in-core one's (docs/performance.md). Leaps
// follow each other in an inner loop (the space one leap reaches may begin more), so a ray takes
// the samples it took before; in core a batch's ray that leapt now joins its group's fast runs
// (BC_FAST_GROUP), where it may sample empty space it leapt over before (transparent samples).
#if defined(BC_FAST_ANYWHERE) && defined(GL_ARB_shader_group_vote) && !defined(BC_DATA_ERROR)
#define BC_FAST_GROUP(ready) anyInvocationARB(ready)
#else
#define BC_FAST_GROUP(ready) (ready)
#endif

bool integrate()
{
    float h = P.integrator.x;
    float count = ceil((gTFar - gTNear) / h);
    uint n = uint(min(count, float(P.counts.z)));
    if (count > float(n)) gFlags |= BC_FLAG_STEP_CAP;
    while (gSegment < n) {
        float tm = midpoint(gSegment, n, h);
        // Leap, then step (above): the leaps over empty space and the step after them.
        while (skipEmpty(n, h, tm)) tm = midpoint(gSegment, n, h);
        if (!stepReady(tm, tm, tm, false, h)) return false;
        uint r = fixedStepFirst(n, h);  // (its sample lies in the brick emptyUntil() entered)
#ifdef BC_RAY_ERROR
        uint nFast = n - 1u;  // the last segment in a general step (its companion group ends there)
#else
        uint nFast = n;
#endif
        while (r == BC_GO_ON && gSegment < nFast && BC_FAST_GROUP(fastReady(midpoint(gSegment, n, h)))) r = fixedStepFast(n, h);
        endFastSteps();
        if (r != BC_GO_ON) {
#ifdef BC_RAY_ERROR
            companionEnd(gSegment - 1u);
#endif
            return settle(r);
        }
    }
    // Only a driver that ends loops on its own (llvmpipe's iteration budget) leaves segments.
    if (gSegment < n) gFlags |= BC_FLAG_TRUNCATED;
#ifdef BC_RAY_ERROR
    if (n > 0u) companionEnd(n - 1u);
#endif
    return true;
}
#endif

#ifdef BC_INTEGRATOR_STEP_DOUBLING
void startIntegrator()
{
    gPos = gTNear;
    gStep = clamp(P.integrator.x, P.integrator.z, P.integrator.w);
}

/// The next step's length: gStep, cut at the ray's end.
float stepLength() { return min(gStep, gTFar - gPos); }

/// Accepts, without sampling, the steps from gPos on whose samples, and the next step's first,
/// lie in the empty space that the step's first sample begins (as every transparent step is
/// accepted, doubling the step up to h_max); true when it skipped any.
bool skipEmpty(float hMax)
{
    float t = gPos, h = gStep;
    float value;
    float te = emptyUntil(t + 0.25 * stepLength(), value);
    if (gCacheValid || !(te > t + 0.25 * stepLength())) return false;
#ifdef BC_EFFECT_ISO_SURFACE
    if (gHavePrev && crossesIso(gPrev.value, value)) return false;  // a crossing before this space
#endif
    float lastSample = t;
    while (gSteps < uint(P.counts.z)) {
        float next = min(2.0 * h, hMax);
        if (h >= gTFar - t || !(t + 0.75 * h < te) || !(t + h + 0.25 * next < te)) break;
#ifdef BC_RAY_ERROR
        // The first step leapt over is transparent throughout: a jump from the last step into
        // it counts as if the step were taken (noteCrossStepJump).
        if (t == gPos) noteCrossStepJump(BC_SAMPLE(t + 0.25 * h, value, vec4(0.0)), 0.0, t, h);
#endif
        ++gSteps;
        lastSample = t + 0.75 * h;
        t = t + h;
        h = next;
    }
    if (t == gPos) return false;
    gPos = t;
    gStep = h;
    gPrev = BC_SAMPLE(lastSample, value, vec4(0.0));
    gHavePrev = true;
    gPrevSpread = 0.0;  // transparent: both samples of the last step leapt over
    return true;
}

/// True when the next step's samples can all be read with fast lookups (the midpoint lies
/// between the other two, in the same brick).
bool stepFastReady()
{
    float h = stepLength();
    return fastReady(gPos + 0.25 * h) && fastReady(gPos + 0.75 * h);
}

bool integrate()
{
    float tol = P.integrator.y, hMin = P.integrator.z, hMax = P.integrator.w;
    uint cap = uint(P.counts.z);
    while (gPos < gTFar) {
        if (gSteps >= cap) {
            gFlags |= BC_FLAG_STEP_CAP;
            return true;
        }
        // Leap, then step (above), unless a leap reached the ray's end or its step cap (both held
        // before it, at the top of the loop).
        while (skipEmpty(hMax)) {}
        if (!(gSteps < cap && gPos < gTFar)) continue;
        float h = stepLength();
        if (!stepReady(gPos + 0.25 * h, gPos + 0.75 * h, gPos + 0.5 * h, !gCacheValid, 0.5 * h)) return false;
        uint r = doublingStep(tol, hMin, hMax);
        while (r == BC_GO_ON && gPos < gTFar && gSteps < cap && stepFastReady()) r = doublingStepFast(tol, hMin, hMax);
        endFastSteps();
        if (r != BC_GO_ON) return settle(r);
    }
    if (gPos < gTFar) gFlags |= BC_FLAG_TRUNCATED;  // as for fixed steps
    return true;
}
#endif

#ifdef BC_EFFECT_MESHES
layout(binding = 5) uniform sampler2D uMeshPosition;
layout(binding = 6) uniform sampler2D uMeshNormal;
layout(binding = 7) uniform sampler2D uMeshColor;
float gTMesh = 0.0;
ivec2 gMeshPixel = ivec2(0);

/// The nearest mesh surface in the pixel of image-plane point @p xy (image row j is texture row
/// H - 1 - j); sets gTMesh, its distance along the ray. False where the pixel has none.
bool meshAt(vec2 xy)
{
    ivec2 size = textureSize(uMeshPosition, 0);
    gMeshPixel = clamp(ivec2(int(floor(xy.x)), size.y - 1 - int(floor(xy.y))), ivec2(0), size - 1);
    vec4 p = texelFetch(uMeshPosition, gMeshPixel, 0);
    if (p.w == 0.0) return false;
    gTMesh = dot(p.xyz - gOrigin, gDir);
    return true;
}

/// Composites the surface meshAt() found: shaded as an iso-surface is (headlight, both sides),
/// with its mesh's opacity. True when the ray is finished; else it goes on through the volume
/// behind the surface (false: it suspended there).
bool passMesh()
{
    gFlags &= ~BC_FLAG_MESH_PENDING;
    gFlags |= BC_FLAG_HIT_MESH;
    vec3 n = texelFetch(uMeshNormal, gMeshPixel, 0).xyz;
    vec4 col = texelFetch(uMeshColor, gMeshPixel, 0);
    float c = abs(dot(n, gDir));
    vec3 surf = surfaceShade(col.rgb, c);
    noteDataSurface(surf, col.a);
    gColor += gT * col.a * surf;
    gT *= 1.0 - col.a;
#ifdef BC_RAY_ERROR
    gComp.rgb += gComp.a * col.a * surf;
    gComp.a *= 1.0 - col.a;
#endif
    if (gT < P.termination.x) return true;
    float tNear, tFar;
    if (!clipRayToBox(gOrigin, gDir, tNear, tFar) || !(gTMesh < tFar)) return true;
    gTNear = max(tNear, gTMesh);
    gTFar = tFar;
    gFlags |= BC_FLAG_HIT_BOX;
    gHavePrev = false;
    gCacheValid = false;
    startIntegrator();
    return integrate();
}
#endif

/// Continues a resumed ray: a pending iso-surface bisection, or its integration.
bool resumeRay()
{
#ifdef BC_EFFECT_ISO_SURFACE
    if ((gFlags & BC_FLAG_ISO_PENDING) != 0u) return finishIso(gPrev, gCached);
#endif
    if ((gFlags & BC_FLAG_HIT_BOX) != 0u) return integrate();
    return true;
}

void main()
{
    if (gl_GlobalInvocationID.x >= uPointCount) return;
    uint index = rayIndex(gl_GlobalInvocationID.x);
    gBoxSize = P.boxMax.xyz - P.boxMin.xyz;
    cameraRay(points[index], gOrigin, gDir);
    bool finished = true;
    if (resuming()) {
        loadState(index);
        finished = resumeRay();
    } else if (clipRayToBox(gOrigin, gDir, gTNear, gTFar)) {
#ifdef BC_EFFECT_MESHES
        // A surface before the volume's far side ends the ray's first segment there.
        if (meshAt(points[index])) {
            gFlags |= BC_FLAG_MESH_PENDING;
            gTFar = min(gTFar, gTMesh);
        }
        if (gTNear < gTFar) {
#endif
        gFlags |= BC_FLAG_HIT_BOX;
        startIntegrator();
        finished = integrate();
#ifdef BC_EFFECT_MESHES
        }
#endif
    }
#ifdef BC_EFFECT_MESHES
    else if (meshAt(points[index])) {
        gFlags |= BC_FLAG_MESH_PENDING;
    }
    if (finished && (gFlags & BC_FLAG_MESH_PENDING) != 0u && meshAt(points[index])) finished = passMesh();
#endif
    if (!finished) {
        suspend(index);
        return;
    }
    noteDecodes();
    RayResult r;
    r.color = vec4(gColor + gT * P.background.rgb, 1.0 - gT);
    r.error = vec4(rayErrorEstimate(r.color.rgb), dataErrorBound(r.color.rgb), 0.0, 0.0);
    r.samples = gSamples;
    r.lookups = gLookups;
    r.steps = gSteps;
    r.flags = gFlags;
    results[index] = r;
}
