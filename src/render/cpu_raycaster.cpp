// SPDX-License-Identifier: MIT
#include "render/cpu_raycaster.h"

#include "core/error.h"
#include "render/ray_geometry.h"

#include "shaders/raycast_layout.h"

#include <algorithm>
#include <optional>
#include <cmath>
#include <thread>

namespace brickcast {

namespace {

/// (1 - exp(-a h)) / a, stable as a -> 0 (the limit is h).
double segmentFactor(double a, double h)
{
    double x = a * h;
    if (x < 1e-8) return h * (1 - 0.5 * x);
    return -std::expm1(-x) / a;
}

/// One segment of constant emission E and absorption A: colour E(1 - e^{-Ah})/A, transmittance
/// e^{-Ah}.
struct Segment {
    glm::dvec3 color{0};
    double transmittance = 1;
};

Segment segment(const glm::dvec4& ea, double h)
{
    return {glm::dvec3(ea) * segmentFactor(ea.w, h), std::exp(-ea.w * h)};
}

/// A sample on the accepted path: its ray parameter, scalar value and (shaded) emission/absorption;
/// with a value error, how much its (lit) emission and its absorption can change.
struct Sample {
    double t = 0, value = 0;
    glm::dvec4 ea{0};
    glm::dvec2 slack{0};
};

class Tracer {
public:
    Tracer(const RenderVolume& vol, const TransferFunction& tf, const RenderSettings& s,
           const Ray& ray, const MeshSet* meshes, double meshNear, double meshFar, const DataSlack& slack)
        : mVol(vol),
          mTf(tf),
          mS(s),
          mRay(ray),
          mMeshes(meshes),
          mMeshNear(meshNear),
          mMeshFar(meshFar),
          mSlack(slack),
          mGradientReference(s.shading.resolvedGradientReference(tf)),
          mGradientError(slack.deltas.empty() ? 0.0 : gradientError(slack.deltas.front(), vol.voxelSize()))
    {
    }

    RayOutput run()
    {
        RayInterval iv = clipRayToBox(mRay.origin, mRay.dir, mVol.boxMin(), mVol.boxMax());
        std::optional<MeshHit> mesh;
        if (mS.effects.meshes && mMeshes) mesh = mMeshes->intersect(mRay, mMeshNear, mMeshFar);
        // A surface before the volume's far side ends the first segment there.
        if (mesh && iv.hit()) iv.tFar = std::min(iv.tFar, mesh->t);
        if (iv.hit()) integrate(iv);
        if (mesh) passMesh(*mesh);
        glm::dvec3 bg(mS.background[0], mS.background[1], mS.background[2]);
        mOut.color = glm::dvec4(mC + mT * bg, 1 - mT);
        if (mS.estimates && mS.integrator.kind == IntegratorKind::Fixed) {
            // As rayErrorEstimate() in the kernel: |C - C3| is 8 (smooth) to 9 (corners) times
            // the ray's error, about sqrt(2) times where the companion stepped over an iso-surface.
            const double k = (mOut.flags & BC_FLAG_COMPANION_MISS) ? 0.7071 : 0.125;
            mOut.rayError = k * glm::length(glm::dvec3(mOut.color) - (mComp + mCompT * bg));
        }
        // The jumps between steps, propagated to the ray's end (noteCrossStepJump).
        if (mS.estimates && mS.integrator.kind == IntegratorKind::StepDoubling)
            mOut.rayError += glm::length(glm::dvec3(mOut.color) * mJumpW - mJumpU);
        if (!mSlack.bins.empty()) mOut.dataError = dataErrorBound(bg);
        return mOut;
    }

private:
    glm::dvec3 at(double t) const { return mRay.origin + t * mRay.dir; }

    /// The data error bound of the finished ray over background @p bg (dataErrorBound() in the kernel).
    double dataErrorBound(const glm::dvec3& bg)
    {
        // A value off in a segment of length h changes the colour by at most h T dE through
        // emission, and by h dA times all the light from behind it through absorption; e^S
        // (S = sum h dA) covers the transmittance's change beyond first order (docs/error.md).
        const double linear = std::exp(mDataSums.y) *
                              glm::length(glm::dvec3(mDataSums.x) + mDataSums.y * glm::dvec3(mOut.color) - mDataColor);
        // The cap: the ray's colour can be no brighter than with every sample's emission raised
        // and absorption lowered by its slack, no darker than the other way round.
        const double hiT = mHiT;        // in front of the background
        // The exact ray may have stopped early (or met an opaque surface), or met an iso-surface
        // this one passed, or passed the one this one met.
        const bool stopped = mLoT == 0 || mIsoT > 0;
        noteDataSurface(bg, 1);
        // A ray that stops early: the same ray through the exact values may go on where the
        // brighter variant's transmittance is still above the threshold, gathering at most that
        // times the most light any medium gives.
        const double thr = mS.integrator.termination;
        const bool cut = (mOut.flags & (BC_FLAG_TERMINATED | BC_FLAG_STEP_CAP | BC_FLAG_TRUNCATED)) || mT < thr;
        const double rest = mSlack.lightBeyond(glm::length(mVol.boxMax() - mVol.boxMin()), std::max({bg.x, bg.y, bg.z}), &mS);
        // From where the exact ray's iso-surface may differ, it gathers at most mIsoT times that.
        const glm::dvec3 hi = mHi + (cut && hiT >= thr ? hiT * rest : 0.0) + mIsoT * rest;
        const double cap = glm::length(glm::max(glm::max(hi, mLo), glm::dvec3(0)));
        // The first-order bound sees neither stop; NaN (inf * 0) gives the cap.
        return !cut && !stopped && linear < cap ? linear : cap;
    }

    void integrate(const RayInterval& iv)
    {
        mOut.flags |= BC_FLAG_HIT_BOX;
        mTFar = iv.tFar;
        if (mS.integrator.kind == IntegratorKind::Fixed)
            fixedStep(iv);
        else
            stepDoubling(iv);
    }

    /// Composites a mesh surface as raycast_points.comp's passMesh() does, then integrates the
    /// volume behind it where the surface lets light through.
    void passMesh(const MeshHit& hit)
    {
        mOut.flags |= BC_FLAG_HIT_MESH;
        const MeshSurface& m = mMeshes->surfaces[hit.surface];
        const glm::dvec3 surf = surfaceShade(glm::dvec3(m.color), std::fabs(glm::dot(hit.normal, mRay.dir)));
        const double opacity = m.opacity;
        noteDataSurface(surf, opacity);
        mC += mT * opacity * surf;
        mT *= 1 - opacity;
        mComp += mCompT * opacity * surf;
        mCompT *= 1 - opacity;
        if (mT < mS.integrator.termination) return;
        RayInterval iv = clipRayToBox(mRay.origin, mRay.dir, mVol.boxMin(), mVol.boxMax());
        if (!iv.hit() || !(hit.t < iv.tFar)) return;
        iv.tNear = std::max(iv.tNear, hit.t);
        integrate(iv);
    }

    /// A surface of colour @p base shaded at cosine @p c to the ray (headlight, both sides).
    glm::dvec3 surfaceShade(const glm::dvec3& base, double c) const
    {
        const ShadingSettings& sh = mS.shading;
        return base * (sh.ambient + sh.diffuse * c) + glm::dvec3(sh.specular * std::pow(c, sh.shininess));
    }

    double lookup(const glm::dvec3& p)
    {
        ++mOut.lookups;
        return mVol.sample(p);
    }

    /// Central-difference gradient: unit direction and magnitude (0 where flat, possibly +inf),
    /// computed as the kernel does so that huge values cannot overflow.
    struct Gradient {
        glm::dvec3 dir{0};
        double magnitude = 0;
    };
    Gradient gradient(const glm::dvec3& p)
    {
        glm::dvec3 h = mVol.voxelSize(), d;
        for (int a = 0; a < 3; ++a) {
            glm::dvec3 e(0);
            e[a] = h[a];
            d[a] = 0.5 * lookup(p + e) - 0.5 * lookup(p - e);
        }
        double m = std::max({std::fabs(d.x), std::fabs(d.y), std::fabs(d.z)});
        if (!(m > 0)) return {};
        glm::dvec3 g = (d / m) / h;
        double len = glm::length(g);
        return {g / len, m * len};
    }

    Sample take(double t)
    {
        ++mOut.samples;
        Sample s;
        s.t = t;
        s.value = lookup(at(t));
        TfSample tf = mTf.evaluate(s.value);
        s.ea = glm::dvec4(tf.emission[0], tf.emission[1], tf.emission[2], tf.absorption);
        LitSample unlit{glm::dvec3(s.ea), s.ea.w};
        if (mS.effects.shading && s.ea.w > 0) {
            Gradient g = gradient(at(t));
            unlit.gradientTaken = true;
            unlit.magnitude = g.magnitude;
            if (g.magnitude > 0) {
                const ShadingSettings& sh = mS.shading;
                double c = std::fabs(glm::dot(g.dir, mRay.dir));
                unlit.cosine = c;
                double k = 1 / (1 + mGradientReference / g.magnitude);
                glm::dvec3 e(s.ea);
                glm::dvec3 lit = e * (sh.ambient + sh.diffuse * c) +
                                 sh.specular * std::pow(c, sh.shininess) * s.ea.w;
                s.ea = glm::dvec4(e + k * (lit - e), s.ea.w);
            }
        }
        if (!mSlack.bins.empty()) {
            const int k = mSlack.binOf(s.value);
            s.slack = k < 0 ? glm::dvec2(0) : mSlack.bins[std::size_t(k)];
            if (mS.strictDataBound && mS.effects.shading)
                s.slack.x = litSlack(unlit, s.slack, mGradientError, mS.shading, mGradientReference, mSlack.emissionMax,
                                     glm::dvec3(s.ea));
        }
        return s;
    }

    /// The data error sums of a segment of length @p h at sample @p s, composited as @p seg, and
    /// the cap's brighter and darker rays (as noteData() in the kernel).
    void noteData(const Sample& s, double h, const Segment& seg)
    {
        if (mSlack.bins.empty()) return;
        const glm::dvec2 d = s.slack;
        mDataSums += glm::dvec2(h * mT * d.x, h * d.y);
        mDataColor += (h * d.y) * mC;
        const glm::dvec3 e(s.ea);
        // No value's emission exceeds the transfer function's largest (lit emission may).
        const glm::dvec3 up = mS.strictDataBound && mS.effects.shading ? e + d.x  // the lit colour's slack
                                                                        : glm::max(e, glm::min(e + d.x, glm::dvec3(mSlack.emissionMax)));
        const Segment hi = segment(glm::dvec4(up, std::max(s.ea.w - d.y, 0.0)), h);
        const Segment lo = segment(glm::dvec4(glm::max(e - d.x, glm::dvec3(0)), s.ea.w + d.y), h);
        mHi += mHiT * hi.color - mT * seg.color;
        mHiT *= hi.transmittance;
        mLo += mT * seg.color - mLoT * lo.color;
        mLoT *= lo.transmittance;
        // The ray through the exact values may stop here (its transmittance is at least the
        // darker variant's): it keeps at least what the darker one has so far.
        if (mLoT < mS.integrator.termination) mLoT = 0;
    }

    /// The cap's share of a surface composited now (noteDataSurface() in the kernel), whose
    /// colour @p surf may be as dark as @p surfLo and as bright as @p surfHi in the exact data.
    void noteDataSurface(const glm::dvec3& surf, double alpha, const glm::dvec3& surfLo, const glm::dvec3& surfHi)
    {
        mHi += (mHiT * surfHi - mT * surf) * alpha;
        mHiT *= 1 - alpha;
        mLo += (mT * surf - mLoT * surfLo) * alpha;
        mLoT *= 1 - alpha;
    }
    void noteDataSurface(const glm::dvec3& surf, double alpha)
    {
        mHi += (mHiT - mT) * alpha * surf;
        mHiT *= 1 - alpha;
        mLo += (mT - mLoT) * alpha * surf;
        mLoT *= 1 - alpha;
    }

    /// Iso-surfaces in lossy data: the exact value of sample @p s may lie on the iso value's other
    /// side. Then the exact ray may cross (or not cross) where this one does not (does): from
    /// there on its course is unknown. The cap takes the most light it could gather beyond,
    /// times the brighter variant's transmittance there (dataErrorBound()), the first such
    /// sample's (the largest), and the darker variant keeps what it has (the exact ray may end at
    /// a surface here).
    void noteIsoNear(const Sample& s)
    {
        if (!mS.strictDataBound || mSlack.bins.empty() || !(std::fabs(s.value - mS.iso.value) <= mSlack.deltas.front())) return;
        mIsoT = std::max(mIsoT, mHiT);
        mLoT = 0;
    }

    void composite(const Segment& seg)
    {
        mC += mT * seg.color;
        mT *= seg.transmittance;
    }

    bool crossesIso(double a, double b) const { return (a < mS.iso.value) != (b < mS.iso.value); }

    /// Refines the iso crossing between @p lo and @p hi by bisection, shades it and makes the ray
    /// opaque.
    void hitIso(Sample lo, Sample hi)
    {
        double iso = mS.iso.value;
        // Fixed steps: the companion sees this crossing only if its own samples straddle it (as
        // hitIso() in the kernel).
        bool companionHits = true, coarserHits = true;
        if (mS.estimates && mS.integrator.kind == IntegratorKind::Fixed) {
            const double tc = companionNext(mSeg.k, mSeg.n);
            companionHits = tc == hi.t || crossesIso(lo.value, lookup(at(tc)));
        } else if (mS.estimates) {
            // Step doubling: would samples twice as far apart have seen it (as in the kernel)?
            coarserHits = crossesIso(lo.value, lookup(at(std::min(hi.t + (hi.t - lo.t), mTFar))));
        }
        const double bracket[2] = {lo.t, hi.t};  // the two samples the exact ray crosses between too
        for (int k = 0; k < mS.iso.refineSteps; ++k) {
            double tm = 0.5 * (lo.t + hi.t);
            double vm = lookup(at(tm));
            if ((vm < iso) == (lo.value < iso))
                lo = {tm, vm, {}};
            else
                hi = {tm, vm, {}};
        }
        double dv = hi.value - lo.value;
        double w = dv != 0 ? std::clamp((iso - lo.value) / dv, 0.0, 1.0) : 0.5;
        Gradient g = gradient(at(lo.t + w * (hi.t - lo.t)));
        double c = g.magnitude > 0 ? std::fabs(glm::dot(g.dir, mRay.dir)) : 1.0;
        const glm::dvec3 base(mS.iso.color[0], mS.iso.color[1], mS.iso.color[2]);
        auto shade = [&](double cos) { return surfaceShade(base, cos); };
        glm::dvec3 surf = shade(c);
        const glm::dvec3 bg(mS.background[0], mS.background[1], mS.background[2]);
        if (!coarserHits) mOut.rayError += mT * glm::length(surf - bg);
        if (mS.strictDataBound && !mSlack.bins.empty()) {
            // Its normal from lossy values: off as a lit sample's is (litSlack()). And the exact
            // values cross where these are within delta of the iso value: about delta / |dv/dt|
            // either side (the bisection's last slope), within the bracket; the normals there,
            // off as this one, estimate how far the shift turns it (as hitIso() in the kernel).
            glm::dvec2 cr = cosineRange(c, g.magnitude, mGradientError);
            const double tl = lo.t + w * (hi.t - lo.t);
            const double slope = hi.t > lo.t ? std::fabs(dv) / (hi.t - lo.t) : 0.0;
            const double shift = slope > 0 ? mSlack.deltas.front() / slope : bracket[1] - bracket[0];
            for (double side : {-shift, shift}) {
                const Gradient gs = gradient(at(std::clamp(tl + side, bracket[0], bracket[1])));
                const glm::dvec2 rs = cosineRange(gs.magnitude > 0 ? std::fabs(glm::dot(gs.dir, mRay.dir)) : 1.0,
                                                  gs.magnitude, mGradientError);
                cr = glm::dvec2(std::min(cr.x, rs.x), std::max(cr.y, rs.y));
            }
            noteDataSurface(surf, 1, shade(cr.x), shade(cr.y));
        } else {
            noteDataSurface(surf, 1);
        }
        mC += mT * surf;
        mT = 0;
        mOut.flags |= BC_FLAG_HIT_ISO;
        if (companionHits) {
            mComp += mCompT * surf;
            mCompT = 0;
        } else {
            mOut.flags |= BC_FLAG_COMPANION_MISS;
        }
    }

    /// Fixed steps: the ray's segments (as segmentEnds() in the kernel) and the one being taken.
    struct Segments {
        double tNear = 0, tFar = 0, h = 0;
        std::uint32_t n = 0, k = 0;
        double begin(std::uint32_t i) const { return tNear + i * h; }
        double end(std::uint32_t i) const { return i + 1 == n ? tFar : std::min(begin(i) + h, tFar); }
        double mid(std::uint32_t i) const { return 0.5 * (begin(i) + end(i)); }
    } mSeg;

    /// The companion rule (midpoints of 3h segments, sample 3j + 1 for segments 3j..3j+2; a
    /// group cut short keeps the ray's own segments), as companionStep() and its helpers in the
    /// kernel.
    void compositeCompanion(const Segment& seg)
    {
        mComp += mCompT * seg.color;
        mCompT *= seg.transmittance;
    }
    void companionFull()
    {
        // The centre sample's segment of length h, over 3h: (1 - t^3) = (1 - t)(1 + t + t^2).
        const double t = mCompSeg[1].transmittance;
        compositeCompanion({mCompSeg[1].color * (1 + t + t * t), t * t * t});
        mCompSeg[0] = mCompSeg[1] = Segment{};
    }
    void companionPartial()
    {
        compositeCompanion(mCompSeg[0]);
        compositeCompanion(mCompSeg[1]);
        mCompSeg[0] = mCompSeg[1] = Segment{};
    }
    void companionStep(std::uint32_t k, const Segment& seg)
    {
        const std::uint32_t g = k / 3, r = k % 3;
        if (g != mCompGroup) {
            companionFull();
            mCompGroup = g;
        }
        if (r < 2) mCompSeg[r] = seg;
        if (k + 1 == mSeg.n) {
            companionPartial();
            if (r == 2) compositeCompanion(seg);
            mCompGroup = g + 1;
        } else if (r == 2) {
            companionFull();
            mCompGroup = g + 1;
        }
    }
    void companionEnd(std::uint32_t kEnd)
    {
        if (3 * mCompGroup + 2 < kEnd) companionFull();
        else companionPartial();
    }

    /// The ray parameter of the companion's first sample at or after sample k of n.
    double companionNext(std::uint32_t k, std::uint32_t n) const
    {
        if (3 * (k / 3) + 2 >= n - 1) return mSeg.mid(k);  // the last group: the ray's own samples
        const std::uint32_t r = k % 3;
        const std::uint32_t c = r == 1 ? k : r == 0 ? k + 1 : k + 2;
        return mSeg.mid(std::min(c, n - 1));
    }

    bool terminated()
    {
        if (mT < mS.integrator.termination) {
            mOut.flags |= BC_FLAG_TERMINATED;
            return true;
        }
        return false;
    }

    void fixedStep(const RayInterval& iv)
    {
        const double h = mS.integrator.step;
        const double len = iv.tFar - iv.tNear;
        double count = std::ceil(len / h);
        std::uint32_t n = std::uint32_t(std::min(count, double(mS.integrator.maxSteps)));
        if (count > n) mOut.flags |= BC_FLAG_STEP_CAP;
        mSeg = {iv.tNear, iv.tFar, h, n, 0};
        mCompGroup = 0;
        mCompSeg[0] = mCompSeg[1] = Segment{};
        Sample prev;
        bool havePrev = false;
        for (std::uint32_t i = 0; i < n; ++i) {
            ++mOut.steps;
            mSeg.k = i;
            const double t0 = mSeg.begin(i), t1 = mSeg.end(i);
            Sample s = take(mSeg.mid(i));
            if (mS.effects.isoSurface && havePrev && crossesIso(prev.value, s.value)) {
                if (mS.estimates) companionEnd(i);
                noteIsoNear(prev);
                noteIsoNear(s);
                hitIso(prev, s);
                return;
            }
            if (mS.effects.isoSurface) noteIsoNear(s);
            const Segment seg = segment(s.ea, t1 - t0);
            noteData(s, t1 - t0, seg);
            composite(seg);
            if (mS.estimates) companionStep(i, seg);
            prev = s;
            havePrev = true;
            if (terminated()) {
                if (mS.estimates) companionEnd(i);
                return;
            }
        }
        if (mS.estimates && n > 0) companionEnd(n - 1);
    }

    /// As the kernel's noteCrossStepJump: the difference of the last step's last sample @p prev
    /// and this step's first @p a beyond the two steps' spreads, taken as a jump placed at the
    /// step boundary @p t, misplaced by its rms distance from t; the sums that propagate it to
    /// the ray's end (run()).
    void noteCrossStepJump(const Sample& prev, double prevSpread, const Sample& a, double spread, double t, double h)
    {
        const double cross = glm::length(a.ea - prev.ea);
        const double jump = cross - prevSpread - spread;
        if (!(jump > 0)) return;
        const double lo = std::max(t - prev.t, 0.0), hi = 0.25 * h;
        const double d = std::sqrt((lo * lo * lo + hi * hi * hi) / (3 * (lo + hi)));
        const Segment sp = segment(prev.ea, d), sa = segment(a.ea, d);
        const double share = jump / cross;
        const double w = share * (sp.transmittance - sa.transmittance);
        mJumpU += w * mC - share * mT * (sp.color - sa.color);
        mJumpW += w;
    }

    void stepDoubling(const RayInterval& iv)
    {
        const IntegratorSettings& in = mS.integrator;
        double t = iv.tNear;
        double h = std::clamp(in.step, in.hMin, in.hMax);
        Sample cached, prev;
        bool cacheValid = false, havePrev = false;
        double prevSpread = 0;  // |ea(b) - ea(a)| of the last accepted step
        while (t < iv.tFar) {
            if (mOut.steps >= std::uint32_t(in.maxSteps)) {
                mOut.flags |= BC_FLAG_STEP_CAP;
                return;
            }
            ++mOut.steps;
            bool last = h >= iv.tFar - t;
            if (last) h = iv.tFar - t;
            Sample m = cacheValid ? cached : take(t + 0.5 * h);
            Sample a = take(t + 0.25 * h);
            Sample b = take(t + 0.75 * h);
            Segment one = segment(m.ea, h);
            Segment sa = segment(a.ea, 0.5 * h), sb = segment(b.ea, 0.5 * h);
            glm::dvec3 twoColor = sa.color + sa.transmittance * sb.color;
            double twoTr = sa.transmittance * sb.transmittance;
            glm::dvec3 dc = one.color - twoColor;
            double dt = one.transmittance - twoTr;
            double err = mT * std::sqrt(glm::dot(dc, dc) + dt * dt);
            if (err <= in.tolerance || h <= in.hMin) {
                // The two half steps are kept: their local error is about a third of the
                // difference (second order: c h^3 against 2 c (h/2)^3).
                // And a jump at the boundary with the last step, which the difference cannot see
                // (noteCrossStepJump in the kernel).
                const double spread = glm::length(b.ea - a.ea);
                if (mS.estimates) {
                    mOut.rayError += err / 3;
                    if (havePrev) noteCrossStepJump(prev, prevSpread, a, spread, t, h);
                }
                prevSpread = spread;
                if (mS.effects.isoSurface) {
                    if (havePrev && crossesIso(prev.value, a.value)) {
                        noteIsoNear(prev);
                        noteIsoNear(a);
                        return hitIso(prev, a);
                    }
                    noteIsoNear(a);
                    if (crossesIso(a.value, b.value)) {
                        noteData(a, 0.5 * h, sa);
                        composite(sa);
                        noteIsoNear(b);
                        return hitIso(a, b);
                    }
                    noteIsoNear(b);
                }
                noteData(a, 0.5 * h, sa);
                composite(sa);
                noteData(b, 0.5 * h, sb);
                composite(sb);
                prev = b;
                havePrev = true;
                t = last ? iv.tFar : t + h;
                h = std::min(2 * h, in.hMax);
                cacheValid = false;
                if (terminated()) return;
            } else {
                double halved = std::max(0.5 * h, in.hMin);
                cacheValid = halved == 0.5 * h;
                cached = a;
                h = halved;
            }
        }
    }

    const RenderVolume& mVol;
    const TransferFunction& mTf;
    const RenderSettings& mS;
    Ray mRay;
    const MeshSet* mMeshes;
    double mMeshNear, mMeshFar;
    const DataSlack& mSlack;
    double mGradientReference;
    double mGradientError;     ///< with a value error: how far a gradient can be off (gradientError())
    double mIsoT = 0;          ///< the cap's transmittance where the exact ray's iso-surface may differ (noteIsoNear())
    glm::dvec3 mJumpU{0};      ///< step doubling: jumps between steps, sum of w C_t - s T dc
    double mJumpW = 0;         ///< and the sum of w
    glm::dvec2 mDataSums{0};   ///< x: sum h T dE, y: sum h dA
    glm::dvec3 mDataColor{0};  ///< sum h dA C (the colour before the segment)
    glm::dvec3 mHi{0}, mLo{0};  ///< the cap: how much brighter, darker the ray can be
    double mHiT = 1, mLoT = 1;  ///< and its largest, smallest transmittance
    glm::dvec3 mC{0};
    double mT = 1;
    glm::dvec3 mComp{0};  ///< fixed steps: the companion rule's colour and transmittance
    double mCompT = 1;
    double mTFar = 0;  ///< the end of the interval being integrated
    Segment mCompSeg[2]{};         ///< its pending group's segments 3g, 3g + 1 (empty: not taken)
    std::uint32_t mCompGroup = 0;  ///< the pending group g
    RayOutput mOut;
};

}  // namespace

CpuRaycaster::CpuRaycaster(const RenderVolume& volume, const TransferFunction& tf,
                           const RenderSettings& settings)
    : mVolume(volume), mTf(tf), mSettings(settings), mCast(settings)
{
    mSettings.validate();
}

RayOutput CpuRaycaster::cast(const Ray& ray, double meshNear, double meshFar) const
{
    return Tracer(mVolume, mTf, mCast, ray, mMeshes, meshNear, meshFar, mSlack).run();
}

void CpuRaycaster::setStepScale(double scale)
{
    BC_CHECK(scale > 0);
    mCast = mSettings;
    mCast.integrator.step = mSettings.integrator.step * scale;
}

void CpuRaycaster::setValueError(double delta)
{
    mSlack = delta > 0 && mSettings.estimates ? dataSlack(mTf, delta, BC_DATA_SLACK_BINS) : DataSlack{};
}

void CpuRaycaster::setMeshes(MeshSet* meshes)
{
    mMeshes = meshes;
    if (mMeshes) mMeshes->prepare();
}

double CpuRaycaster::meshNear(const CameraFrame& frame, const Ray& ray)
{
    // The rasteriser's near plane, along the ray: z = t * cos(angle to the view direction) for
    // a perspective camera; orthographic rays start on the image plane, which is the near plane.
    if (frame.projection == Projection::Orthographic) return 0;
    return kMeshNearPlane / glm::dot(ray.dir, frame.forward);
}

double CpuRaycaster::meshFar(const CameraFrame& frame, const Ray& ray)
{
    return frame.projection == Projection::Orthographic ? kMeshFarPlane
                                                        : kMeshFarPlane / glm::dot(ray.dir, frame.forward);
}

std::vector<RayOutput> CpuRaycaster::castPoints(const CameraFrame& frame,
                                                const std::vector<glm::dvec2>& points,
                                                unsigned threads) const
{
    std::vector<RayOutput> out(points.size());
    if (mMeshes) {
        mMeshes->select(frame);
        mMeshes->prepare();  // before the threads share it
    }
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    threads = std::min<unsigned>(threads, unsigned(std::max<std::size_t>(1, points.size())));
    std::vector<std::thread> pool;
    for (unsigned w = 0; w < threads; ++w)
        pool.emplace_back([&, w] {
            for (std::size_t i = w; i < points.size(); i += threads)
            {
                const Ray ray = frame.ray(points[i].x, points[i].y);
                out[i] = cast(ray, meshNear(frame, ray), meshFar(frame, ray));
            }
        });
    for (auto& t : pool) t.join();
    return out;
}

}  // namespace brickcast
