// SPDX-License-Identifier: MIT
#include "render/cpu_raycaster.h"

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

/// A sample on the accepted path: its ray parameter, scalar value and (shaded) emission/absorption.
struct Sample {
    double t = 0, value = 0;
    glm::dvec4 ea{0};
};

class Tracer {
public:
    Tracer(const RenderVolume& vol, const TransferFunction& tf, const RenderSettings& s,
           const Ray& ray, const MeshSet* meshes, double meshNear, double meshFar)
        : mVol(vol),
          mTf(tf),
          mS(s),
          mRay(ray),
          mMeshes(meshes),
          mMeshNear(meshNear),
          mMeshFar(meshFar),
          mGradientReference(s.shading.resolvedGradientReference(tf))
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
        return mOut;
    }

private:
    glm::dvec3 at(double t) const { return mRay.origin + t * mRay.dir; }

    void integrate(const RayInterval& iv)
    {
        mOut.flags |= BC_FLAG_HIT_BOX;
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
        const double c = std::fabs(glm::dot(hit.normal, mRay.dir));
        const ShadingSettings& sh = mS.shading;
        const glm::dvec3 surf = glm::dvec3(m.color) * (sh.ambient + sh.diffuse * c) +
                                glm::dvec3(sh.specular * std::pow(c, sh.shininess));
        const double opacity = m.opacity;
        mC += mT * opacity * surf;
        mT *= 1 - opacity;
        if (mT < mS.integrator.termination) return;
        RayInterval iv = clipRayToBox(mRay.origin, mRay.dir, mVol.boxMin(), mVol.boxMax());
        if (!iv.hit() || !(hit.t < iv.tFar)) return;
        iv.tNear = std::max(iv.tNear, hit.t);
        integrate(iv);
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
        if (mS.effects.shading && s.ea.w > 0) {
            Gradient g = gradient(at(t));
            if (g.magnitude > 0) {
                const ShadingSettings& sh = mS.shading;
                double c = std::fabs(glm::dot(g.dir, mRay.dir));
                double k = 1 / (1 + mGradientReference / g.magnitude);
                glm::dvec3 e(s.ea);
                glm::dvec3 lit = e * (sh.ambient + sh.diffuse * c) +
                                 sh.specular * std::pow(c, sh.shininess) * s.ea.w;
                s.ea = glm::dvec4(e + k * (lit - e), s.ea.w);
            }
        }
        return s;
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
        const ShadingSettings& sh = mS.shading;
        glm::dvec3 base(mS.iso.color[0], mS.iso.color[1], mS.iso.color[2]);
        glm::dvec3 surf = base * (sh.ambient + sh.diffuse * c) +
                          glm::dvec3(sh.specular * std::pow(c, sh.shininess));
        mC += mT * surf;
        mT = 0;
        mOut.flags |= BC_FLAG_HIT_ISO;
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
        Sample prev;
        bool havePrev = false;
        for (std::uint32_t i = 0; i < n; ++i) {
            ++mOut.steps;
            double t0 = iv.tNear + i * h;
            double t1 = i + 1 == n ? iv.tFar : std::min(t0 + h, iv.tFar);
            Sample s = take(0.5 * (t0 + t1));
            if (mS.effects.isoSurface && havePrev && crossesIso(prev.value, s.value)) {
                hitIso(prev, s);
                return;
            }
            composite(segment(s.ea, t1 - t0));
            prev = s;
            havePrev = true;
            if (terminated()) return;
        }
    }

    void stepDoubling(const RayInterval& iv)
    {
        const IntegratorSettings& in = mS.integrator;
        double t = iv.tNear;
        double h = std::clamp(in.step, in.hMin, in.hMax);
        Sample cached, prev;
        bool cacheValid = false, havePrev = false;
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
                if (mS.effects.isoSurface) {
                    if (havePrev && crossesIso(prev.value, a.value)) return hitIso(prev, a);
                    if (crossesIso(a.value, b.value)) {
                        composite(sa);
                        return hitIso(a, b);
                    }
                }
                composite(sa);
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
    double mGradientReference;
    glm::dvec3 mC{0};
    double mT = 1;
    RayOutput mOut;
};

}  // namespace

CpuRaycaster::CpuRaycaster(const RenderVolume& volume, const TransferFunction& tf,
                           const RenderSettings& settings)
    : mVolume(volume), mTf(tf), mSettings(settings)
{
    mSettings.validate();
}

RayOutput CpuRaycaster::cast(const Ray& ray, double meshNear, double meshFar) const
{
    return Tracer(mVolume, mTf, mSettings, ray, mMeshes, meshNear, meshFar).run();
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
