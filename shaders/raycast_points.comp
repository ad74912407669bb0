#version 450
// SPDX-License-Identifier: MIT
// Casts one ray per image-plane point: points[] in, results[] out. Full images pass every pixel
// centre; the adaptive sampler passes its new quadtree nodes. Emission-absorption always; the
// variant's defines (src/render/shader_variant.cpp makes them) add code only where a scene asks:
//   BC_INTEGRATOR_FIXED / BC_INTEGRATOR_STEP_DOUBLING   the integrator (exactly one)
//   BC_EFFECT_SHADING       gradient Blinn-Phong with a headlight on every sample with A > 0
//   BC_EFFECT_ISO_SURFACE   first crossing of the iso value, bisected, shaded, opaque
//   BC_VOLUME_TEXTURE / BC_VOLUME_BRICKED   the volume access (exactly one), a file of its own
//   BC_TEXEL_NORMALIZED     in-core integer textures: trilinear from texel fetches (float weights)
//
// A volume access provides these hooks (volume_texture.glsl, volume_bricked.glsl):
//   float volumeValue(vec3 p)    the value at world position p
//   vec3 gradientStep()          central-difference spacing (with shading or iso-surface)
//   void beginSample(float t)    before each sample at ray parameter t (the level to read)
//   bool stepReady(float ta, float tb, float tc, bool withMid, float h)
//                                true when every sample of the next step (ta, tb and, withMid, tc;
//                                spacing h) can be read; false: the ray suspends before taking any
//   bool isoReady(float ta, float tb)   (iso-surface) the data around a crossing can be read
//   uint rayIndex(uint i)        the point invocation i casts
//   bool resuming()              this pass resumes suspended rays
//   void loadState(uint i)       restores ray i's saved state (resuming passes)
//   void suspend(uint i)         saves ray i's state for a later pass
// A ray that suspends resumes exactly where it stopped, so no sample is taken twice.
// The CPU reference (src/render/cpu_raycaster.cpp) follows the same steps in double precision.

layout(local_size_x = 64) in;

#include "raycast_layout.h"

layout(std140, binding = 0) uniform ParamsBlock { RaycastParams P; };
layout(std430, binding = 1) readonly buffer PointsBlock { vec2 points[]; };
layout(std430, binding = 2) writeonly buffer ResultsBlock { RayResult results[]; };
layout(std140, binding = 1) uniform TfBlock { TfPoint tfPoints[BC_MAX_TF_POINTS]; };
layout(location = 0) uniform uint uFirstPoint;
layout(location = 1) uniform uint uPointCount;

#include "common_ray.glsl"
#include "common_tf.glsl"
#include "common_integrate.glsl"

struct Sample {
    float t, value;
    vec4 ea;
};

// Per-ray state. The integrator's position lives here too, so a bricked ray can suspend and resume.
vec3 gOrigin = vec3(0.0), gDir = vec3(0.0, 0.0, 1.0), gBoxSize = vec3(1.0);
vec3 gColor = vec3(0.0);
float gT = 1.0;
uint gSamples = 0u, gLookups = 0u, gSteps = 0u, gFlags = 0u;
float gTNear = 0.0, gTFar = 0.0;
uint gSegment = 0u;             // fixed step: the next segment
float gPos = 0.0, gStep = 0.0;  // step doubling: position and step
Sample gPrev = Sample(0.0, 0.0, vec4(0.0)), gCached = Sample(0.0, 0.0, vec4(0.0));
bool gHavePrev = false, gCacheValid = false;

vec3 at(float t) { return gOrigin + t * gDir; }

#include "common_trilinear.glsl"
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
    return volumeValue(p);
}

#if defined(BC_EFFECT_SHADING) || defined(BC_EFFECT_ISO_SURFACE)
/// Central-difference gradient at @p p: xyz the unit direction, w the magnitude (0 where flat,
/// possibly +inf). Half differences and a max-component scale keep huge values from overflowing.
vec4 gradient(vec3 p)
{
    vec3 h = gradientStep();
    vec3 d = 0.5 * vec3(lookup(p + vec3(h.x, 0, 0)), lookup(p + vec3(0, h.y, 0)), lookup(p + vec3(0, 0, h.z)))
           - 0.5 * vec3(lookup(p - vec3(h.x, 0, 0)), lookup(p - vec3(0, h.y, 0)), lookup(p - vec3(0, 0, h.z)));
    float m = max(abs(d.x), max(abs(d.y), abs(d.z)));
    if (!(m > 0.0)) return vec4(0.0);
    vec3 g = (d / m) / h;
    float len = length(g);
    return vec4(g / len, m * len);
}
#endif

Sample take(float t)
{
    ++gSamples;
    beginSample(t);
    Sample s;
    s.t = t;
    s.value = lookup(at(t));
    s.ea = evaluateTf(s.value);
#ifdef BC_EFFECT_SHADING
    if (s.ea.a > 0.0) {
        vec4 g = gradient(at(t));
        if (g.w > 0.0) {
            // Shading strength grows with |g| (see docs/rendering.md): where the field is flat the
            // normal is noise, so the sample stays unshaded.
            float c = abs(dot(g.xyz, gDir));
            float k = 1.0 / (1.0 + P.termination.z / g.w);
            vec3 lit = s.ea.rgb * (P.shading.x + P.shading.y * c) + P.shading.z * pow(c, P.shading.w) * s.ea.a;
            s.ea.rgb = mix(s.ea.rgb, lit, k);
        }
    }
#endif
    return s;
}

void composite(vec4 seg)
{
    gColor += gT * seg.rgb;
    gT *= seg.a;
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

void hitIso(Sample lo, Sample hi)
{
    float iso = P.termination.y;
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
    vec3 surf = P.isoColor.rgb * (P.shading.x + P.shading.y * c) + vec3(P.shading.z * pow(c, P.shading.w));
    gColor += gT * surf;
    gT = 0.0;
    gFlags |= BC_FLAG_HIT_ISO;
}
#endif

// Each integrator returns true when the ray is finished and false when it suspended (stepReady()
// found data of the next step missing; nothing of that step was taken; or an iso-surface crossing
// was found and the data around it is missing: the ray keeps the bracketing samples in gPrev and
// gCached and resumes with the bisection).
#ifdef BC_EFFECT_ISO_SURFACE
/// Bisects and shades the crossing between lo and hi; false when the ray must first wait.
bool finishIso(Sample lo, Sample hi)
{
    if (!isoReady(lo.t, hi.t)) {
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

#ifdef BC_INTEGRATOR_FIXED
void startIntegrator() { gSegment = 0u; }

bool integrate()
{
    float h = P.integrator.x;
    float count = ceil((gTFar - gTNear) / h);
    uint n = uint(min(count, float(P.counts.z)));
    if (count > float(n)) gFlags |= BC_FLAG_STEP_CAP;
    while (gSegment < n) {
        float t0 = gTNear + float(gSegment) * h;
        float t1 = gSegment + 1u == n ? gTFar : min(t0 + h, gTFar);
        float tm = 0.5 * (t0 + t1);
        if (!stepReady(tm, tm, tm, false, h)) return false;
        ++gSteps;
        ++gSegment;
        Sample s = take(tm);
#ifdef BC_EFFECT_ISO_SURFACE
        if (gHavePrev && crossesIso(gPrev.value, s.value)) return finishIso(gPrev, s);
#endif
        composite(segment(s.ea, t1 - t0));
        gPrev = s;
        gHavePrev = true;
        if (terminated()) return true;
    }
    return true;
}
#endif

#ifdef BC_INTEGRATOR_STEP_DOUBLING
void startIntegrator()
{
    gPos = gTNear;
    gStep = clamp(P.integrator.x, P.integrator.z, P.integrator.w);
}

bool integrate()
{
    float tol = P.integrator.y, hMin = P.integrator.z, hMax = P.integrator.w;
    while (gPos < gTFar) {
        if (gSteps >= uint(P.counts.z)) {
            gFlags |= BC_FLAG_STEP_CAP;
            return true;
        }
        float t = gPos;
        float h = gStep;
        bool last = h >= gTFar - t;
        if (last) h = gTFar - t;
        if (!stepReady(t + 0.25 * h, t + 0.75 * h, t + 0.5 * h, !gCacheValid, 0.5 * h)) return false;
        ++gSteps;
        Sample m = gCacheValid ? gCached : take(t + 0.5 * h);
        Sample a = take(t + 0.25 * h);
        Sample b = take(t + 0.75 * h);
        vec4 one = segment(m.ea, h);
        vec4 sa = segment(a.ea, 0.5 * h), sb = segment(b.ea, 0.5 * h);
        vec4 two = vec4(sa.rgb + sa.a * sb.rgb, sa.a * sb.a);
        vec4 d = one - two;
        float err = gT * sqrt(dot(d, d));
        if (err <= tol || h <= hMin) {
#ifdef BC_EFFECT_ISO_SURFACE
            if (gHavePrev && crossesIso(gPrev.value, a.value)) return finishIso(gPrev, a);
            if (crossesIso(a.value, b.value)) {
                composite(sa);
                return finishIso(a, b);
            }
#endif
            composite(sa);
            composite(sb);
            gPrev = b;
            gHavePrev = true;
            gPos = last ? gTFar : t + h;
            gStep = min(2.0 * h, hMax);
            gCacheValid = false;
            if (terminated()) return true;
        } else {
            float halved = max(0.5 * h, hMin);
            gCacheValid = halved == 0.5 * h;
            gCached = a;
            gStep = halved;
        }
    }
    return true;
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
        gFlags |= BC_FLAG_HIT_BOX;
        startIntegrator();
        finished = integrate();
    }
    if (!finished) {
        suspend(index);
        return;
    }
    RayResult r;
    r.color = vec4(gColor + gT * P.background.rgb, 1.0 - gT);
    r.samples = gSamples;
    r.lookups = gLookups;
    r.steps = gSteps;
    r.flags = gFlags;
    results[index] = r;
}
