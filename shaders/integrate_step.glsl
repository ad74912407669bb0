// SPDX-License-Identifier: MIT
// One sample and one step of each integrator, included by raycast_points.comp with general
// lookups (BC_LOOKUP lookup) and with fast ones that read only the current brick and, for the
// gradient, its face neighbours (lookupFast, BC_LOOKUP_NEAR(p, face) lookupFastNear); and where the
// access defines BC_FAST_FIRST (fixed steps out of core), a third time for the step after the
// general checks (BC_FIRST_STEP: fast lookups, the bookkeeping of a general step). The includer
// names the functions: BC_GRADIENT, BC_TAKE, BC_FIXED_STEP, BC_DOUBLING_STEP.

#if defined(BC_EFFECT_SHADING) || defined(BC_EFFECT_ISO_SURFACE)
#ifndef BC_FAST_LOOKUPS
/// The gradient from half central differences d (spacing h): xyz the unit direction, w the
/// magnitude (0 where flat, possibly +inf). A max-component scale keeps huge values from
/// overflowing.
vec4 gradientOf(vec3 d, vec3 h)
{
    float m = max(abs(d.x), max(abs(d.y), abs(d.z)));
    if (!(m > 0.0)) return vec4(0.0);
    vec3 g = (d / m) / h;
    float len = length(g);
    return vec4(g / len, m * len);
}

/// Where gradient lookup f (-x, +x, -y, +y, -z, +z) of a sample at p lies.
vec3 gradientPoint(vec3 p, vec3 h, int f)
{
    vec3 o = vec3(0.0);
    o[f >> 1] = (f & 1) != 0 ? h[f >> 1] : -h[f >> 1];
    return p + o;
}
#endif

#ifndef BC_FIRST_STEP  // (the fast steps' gradient serves)
/// Central-difference gradient at @p p (gradientOf).
vec4 BC_GRADIENT(vec3 p)
{
    vec3 h = gradientStep();
#ifdef BC_LOOKUP_IN_LOOPS
    // One lookup in a loop: an access whose lookups are large code (zfp decoding) compiles one copy.
    float v[6];
    for (int f = 0; f < 6; ++f) v[f] = BC_LOOKUP_NEAR(gradientPoint(p, h, f), f);
    vec3 d = 0.5 * vec3(v[1], v[3], v[5]) - 0.5 * vec3(v[0], v[2], v[4]);
#else
    vec3 d = 0.5 * vec3(BC_LOOKUP_NEAR(p + vec3(h.x, 0, 0), 1), BC_LOOKUP_NEAR(p + vec3(0, h.y, 0), 3),
                        BC_LOOKUP_NEAR(p + vec3(0, 0, h.z), 5))
           - 0.5 * vec3(BC_LOOKUP_NEAR(p - vec3(h.x, 0, 0), 0), BC_LOOKUP_NEAR(p - vec3(0, h.y, 0), 2),
                        BC_LOOKUP_NEAR(p - vec3(0, 0, h.z), 4));
#endif
    return gradientOf(d, h);
}
#endif
#endif

Sample BC_TAKE(float t)
{
    ++gSamples;
#if !defined(BC_FAST_LOOKUPS) || defined(BC_FIRST_STEP)
    beginSample(t);  // fast steps stay on the level of the step that found the brick
#endif
    Sample s;
    s.t = t;
#if defined(BC_LOOKUP_IN_LOOPS) && defined(BC_EFFECT_SHADING)
    // The value and, where it is not transparent, its six gradient lookups from one call site.
    vec3 p = at(t), h = gradientStep();
    float v[6];
    int n = 1;
    for (int k = 0; k < n; ++k) {
        float x = BC_LOOKUP(k == 0 ? p : gradientPoint(p, h, k - 1));
        if (k == 0) {
            s.value = x;
            BC_KEEP_ROW(s);
            s.ea = evaluateTf(x);
            n = s.ea.a > 0.0 ? 7 : 1;
        } else {
            v[k - 1] = x;
        }
    }
#else
    s.value = BC_LOOKUP(at(t));
    BC_KEEP_ROW(s);
    s.ea = evaluateTf(s.value);
#endif
#if defined(BC_DATA_STRICT) && defined(BC_EFFECT_SHADING)
    vec3 unlit = s.ea.rgb;
    bool taken = false;  // its gradient was read: magnitude gm, cosine gc
    float gm = 0.0, gc = 0.0;
#endif
#ifdef BC_EFFECT_SHADING
    if (s.ea.a > 0.0) {
#ifdef BC_LOOKUP_IN_LOOPS
        vec4 g = gradientOf(0.5 * vec3(v[1], v[3], v[5]) - 0.5 * vec3(v[0], v[2], v[4]), h);
#else
        vec4 g = BC_GRADIENT(at(t));
#endif
#ifdef BC_DATA_STRICT
        taken = true;
        gm = g.w;
#endif
        if (g.w > 0.0) {
            // Shading strength grows with |g| (see docs/rendering.md): where the field is flat the
            // normal is noise, so the sample stays unshaded.
            float c = abs(dot(g.xyz, gDir));
            float k = 1.0 / (1.0 + P.termination.z / g.w);
            vec3 lit = s.ea.rgb * (P.shading.x + P.shading.y * c) + P.shading.z * pow(c, P.shading.w) * s.ea.a;
            s.ea.rgb = mix(s.ea.rgb, lit, k);
#ifdef BC_DATA_STRICT
            gc = c;
#endif
        }
    }
#endif
#ifdef BC_DATA_ERROR
    s.slack = valueSlack(s.value, BC_ROW(s));
#if defined(BC_DATA_STRICT) && defined(BC_EFFECT_SHADING)
    // Its gradient's lookups may lie in bricks of another row (footprint level of detail).
    float dg = gradientError(rowDelta(BC_ROW_MAX()));
    s.slack.x = litSlack(unlit, s.ea.a, s.slack, taken, gm, gc, dg, s.ea.rgb);
#endif
#endif
    return s;
}

#ifdef BC_INTEGRATOR_FIXED
/// Takes segment gSegment of n (spacing h), whose data is there.
uint BC_FIXED_STEP(uint n, float h)
{
    vec2 e = segmentEnds(gSegment, n, h);
    ++gSteps;
    ++gSegment;
    Sample s = BC_TAKE(0.5 * (e.x + e.y));
#ifdef BC_EFFECT_ISO_SURFACE
    if (gHavePrev && crossesIso(gPrev.value, s.value)) {
        noteIsoNear(gPrev);
        noteIsoNear(s);
        gIsoLo = gPrev;
        gIsoHi = s;
        return BC_CROSSING;
    }
    noteIsoNear(s);
#endif
    vec4 seg = segment(s.ea, e.y - e.x);
    BC_NOTE_DATA(s, e.y - e.x, seg);
    composite(seg);
#if defined(BC_RAY_ERROR) && defined(BC_FAST_LOOKUPS) && !defined(BC_FIRST_STEP)
    companionStep(gSegment - 1u, n, seg);
#elif defined(BC_RAY_ERROR)
    companionStepAny(gSegment - 1u, n, seg);
#endif
    gPrev = s;
    gHavePrev = true;
    return terminated() ? BC_DONE : BC_GO_ON;
}
#endif

#if defined(BC_INTEGRATOR_STEP_DOUBLING) && defined(BC_RAY_ERROR) && !defined(BC_CROSS_STEP_ERROR_DEFINED)
#define BC_CROSS_STEP_ERROR_DEFINED
/// The local estimate compares two rules on one step, so it cannot see a jump between the last
/// sample of one step and the first of the next (each step's three samples on one side): its
/// rules agree, yet the jump is placed at the step boundary @p t, up to a quarter step from where
/// it lies. The difference of those two samples beyond what the two steps' own spreads explain
/// (@p spread: this step's, gPrevSpread: the last's; a smooth integrand's difference is about
/// their mean) is taken as such a jump, at a place uniform between the samples, misplaced by its
/// rms distance d from t: a piece d long of the last step's medium where @p a's should be. Its
/// effect on the finished ray, to first order, is T (c_p - c_a) in front plus (t_p - t_a) times
/// all that is composited behind it (C - C_t, the ray's colour over the background less the
/// colour before t), which is only known at the ray's end: gJumpU and gJumpW carry the sums
/// that make it there (rayErrorEstimate). Behind a jump into a deep uniform medium the two parts
/// cancel; at its far side they do not.
void noteCrossStepJump(Sample a, float spread, float t, float h)
{
    if (!gHavePrev) return;
    float cross = length(a.ea - gPrev.ea);
    float jump = cross - gPrevSpread - spread;
    if (!(jump > 0.0)) return;
    float lo = max(t - gPrev.t, 0.0), hi = 0.25 * h;
    float d = sqrt((lo * lo * lo + hi * hi * hi) / (3.0 * (lo + hi)));
    vec4 dp = segment(gPrev.ea, d) - segment(a.ea, d);
    float share = jump / cross;
    float w = share * dp.a;
    gJumpU += w * gColor - share * gT * dp.rgb;
    gJumpW += w;
}
#endif

#ifdef BC_INTEGRATOR_STEP_DOUBLING
/// Tries the step at gPos (its data is there): accepts it and doubles the next, or halves it.
uint BC_DOUBLING_STEP(float tol, float hMin, float hMax)
{
    float t = gPos;
    float h = gStep;
    bool last = h >= gTFar - t;
    if (last) h = gTFar - t;
    ++gSteps;
#ifdef BC_LOOKUP_IN_LOOPS
    // The three samples from one call site (see BC_GRADIENT).
    Sample three[3];
    three[0] = gCached;
    for (int k = gCacheValid ? 1 : 0; k < 3; ++k) three[k] = BC_TAKE(t + (k == 0 ? 0.5 : k == 1 ? 0.25 : 0.75) * h);
    Sample m = three[0], a = three[1], b = three[2];
#else
    Sample m = gCacheValid ? gCached : BC_TAKE(t + 0.5 * h);
    Sample a = BC_TAKE(t + 0.25 * h);
    Sample b = BC_TAKE(t + 0.75 * h);
#endif
    vec4 one = segment(m.ea, h);
    vec4 sa = segment(a.ea, 0.5 * h), sb = segment(b.ea, 0.5 * h);
    vec4 two = vec4(sa.rgb + sa.a * sb.rgb, sa.a * sb.a);
    vec4 d = one - two;
    float err = gT * sqrt(dot(d, d));
    if (err <= tol || h <= hMin) {
#ifdef BC_RAY_ERROR
        // The two half steps are kept: their local error is about a third of the difference
        // (second order: one step errs by c h^3, two halves by c h^3 / 4); and a jump at the
        // boundary with the last step, which the difference cannot see.
        float spread = length(b.ea - a.ea);
        gRayError += err * (1.0 / 3.0);
        noteCrossStepJump(a, spread, t, h);
        gPrevSpread = spread;
#endif
#ifdef BC_EFFECT_ISO_SURFACE
        if (gHavePrev && crossesIso(gPrev.value, a.value)) {
            noteIsoNear(gPrev);
            noteIsoNear(a);
            gIsoLo = gPrev;
            gIsoHi = a;
            return BC_CROSSING;
        }
        noteIsoNear(a);
        if (crossesIso(a.value, b.value)) {
            BC_NOTE_DATA(a, 0.5 * h, sa);
            composite(sa);
            noteIsoNear(b);
            gIsoLo = a;
            gIsoHi = b;
            return BC_CROSSING;
        }
        noteIsoNear(b);
#endif
        BC_NOTE_DATA(a, 0.5 * h, sa);
        composite(sa);
        BC_NOTE_DATA(b, 0.5 * h, sb);
        composite(sb);
        gPrev = b;
        gHavePrev = true;
        gPos = last ? gTFar : t + h;
        gStep = min(2.0 * h, hMax);
        gCacheValid = false;
        return terminated() ? BC_DONE : BC_GO_ON;
    }
    float halved = max(0.5 * h, hMin);
    gCacheValid = halved == 0.5 * h;
    gCached = a;
    gStep = halved;
    return BC_GO_ON;
}
#endif
