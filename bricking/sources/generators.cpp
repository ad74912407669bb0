// SPDX-License-Identifier: MIT
#include "sources/generators.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <thread>

namespace brickcast {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Voxel centre in [0,1] along one axis.
double unit(std::size_t i, std::size_t n)
{
    return (double(i) + 0.5) / double(n);
}

/// Marschner & Lobb 1994 on [-1,1]^3, f_M = 6, alpha = 0.25; values in [0,1].
class MarschnerLobb final : public Generator {
public:
    const char* name() const override { return "marschner-lobb"; }
    Dims defaultDims() const override { return {64, 64, 64}; }
    double value(const Dims& d, std::size_t i, std::size_t j, std::size_t k) const override
    {
        const double fM = 6.0, alpha = 0.25;
        double x = 2 * unit(i, d.x) - 1, y = 2 * unit(j, d.y) - 1, z = 2 * unit(k, d.z) - 1;
        double r = std::sqrt(x * x + y * y);
        double rhoR = std::cos(2 * kPi * fM * std::cos(kPi * r / 2));
        return (1 - std::sin(kPi * z / 2) + alpha * (1 + rhoR)) / (2 * (1 + alpha));
    }
};

/// A CT-like cast part: an aluminium block (0.55) with four cylinder bores, steel liners (1.0)
/// around them, a cross gallery and spherical porosity voids; air is 0. Each voxel is the mean of
/// 2x2x2 point samples, a partial-volume edge like a real scanner's.
class CtSolid final : public Generator {
public:
    const char* name() const override { return "ct-solid"; }
    Dims defaultDims() const override { return {128, 128, 128}; }
    double value(const Dims& d, std::size_t i, std::size_t j, std::size_t k) const override
    {
        double sum = 0;
        for (int s = 0; s < 8; ++s) {
            double x = (double(i) + 0.25 + 0.5 * (s & 1)) / double(d.x);
            double y = (double(j) + 0.25 + 0.5 * ((s >> 1) & 1)) / double(d.y);
            double z = (double(k) + 0.25 + 0.5 * ((s >> 2) & 1)) / double(d.z);
            sum += material(x, y, z);
        }
        return sum / 8;
    }

private:
    static double material(double x, double y, double z)
    {
        // Block with rounded vertical edges.
        double bx = std::fabs(x - 0.5) - 0.36, by = std::fabs(y - 0.5) - 0.22,
               bz = std::fabs(z - 0.5) - 0.3;
        double qx = std::max(bx + 0.05, 0.0), qy = std::max(by + 0.05, 0.0);
        bool inBlock = std::sqrt(qx * qx + qy * qy) - 0.05 < 0 && bz < 0;
        if (!inBlock) return 0.0;
        // Four vertical bores with steel liners.
        for (int b = 0; b < 4; ++b) {
            double cx = 0.23 + 0.18 * b, cy = 0.5;
            double r = std::hypot(x - cx, y - cy);
            if (r < 0.065 && z > 0.32) return 0.0;
            if (r < 0.08 && z > 0.32) return 1.0;
        }
        // Horizontal oil gallery along x.
        if (std::hypot(y - 0.34, z - 0.3) < 0.025) return 0.0;
        // Porosity: a fixed pattern of small voids.
        for (int v = 0; v < 12; ++v) {
            double vx = 0.2 + 0.6 * std::fmod(0.618034 * (v + 1), 1.0);
            double vy = 0.3 + 0.4 * std::fmod(0.414214 * (v + 3), 1.0);
            double vz = 0.22 + 0.12 * std::fmod(0.732051 * (v + 5), 1.0);
            double rr = 0.012 + 0.01 * (v % 3);
            double dx = x - vx, dy = y - vy, dz = z - vz;
            if (dx * dx + dy * dy + dz * dz < rr * rr) return 0.0;
        }
        return 0.55;
    }
};

/// Signed distance (world units of the unit box, negative inside) to a detailed shape: a torus
/// wrapped by a helix of small spheres around a central sphere with a bumpy cap.
class SignedDistance final : public Generator {
public:
    const char* name() const override { return "sdf"; }
    Dims defaultDims() const override { return {96, 96, 96}; }
    double value(const Dims& d, std::size_t i, std::size_t j, std::size_t k) const override
    {
        double x = unit(i, d.x) - 0.5, y = unit(j, d.y) - 0.5, z = unit(k, d.z) - 0.5;
        double q = std::hypot(x, y) - 0.28;
        double dist = std::hypot(q, z) - 0.06;                           // torus
        dist = std::min(dist, std::sqrt(x * x + y * y + z * z) - 0.16);  // core sphere
        for (int s = 0; s < 36; ++s) {                                   // helix of beads
            double phi = 2 * kPi * s / 36.0, psi = 5 * phi;
            double cx = (0.28 + 0.09 * std::cos(psi)) * std::cos(phi);
            double cy = (0.28 + 0.09 * std::cos(psi)) * std::sin(phi);
            double cz = 0.09 * std::sin(psi);
            dist = std::min(
                dist,
                std::sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz)) - 0.035);
        }
        return dist;
    }
};

/// A temporally developing mixing layer: a passive scalar 0.5(1 + tanh(zeta/delta(x))) across z,
/// whose thickness grows along x, displaced by Kelvin-Helmholtz roll-ups and smaller 3D modes.
/// Default grid 682x61x132 (x streamwise, y spanwise, z cross-stream), isotropic voxels.
class MixingLayer final : public Generator {
public:
    const char* name() const override { return "mixing-layer"; }
    Dims defaultDims() const override { return {682, 61, 132}; }
    double value(const Dims& d, std::size_t i, std::size_t j, std::size_t k) const override
    {
        // Physical coordinates in units of the x length.
        double lx = 1.0, ly = double(d.y) / double(d.x), lz = double(d.z) / double(d.x);
        double x = unit(i, d.x) * lx, y = unit(j, d.y) * ly, z = unit(k, d.z) * lz;
        double growth = 0.15 + 0.85 * x;
        double delta = 0.004 + 0.012 * x;
        double disp =
            0.03 * growth * std::sin(2 * kPi * 7 * x) +
            0.012 * growth * std::sin(2 * kPi * 15 * x + 1.3) * std::cos(2 * kPi * 2 * y / ly) +
            0.006 * growth * std::sin(2 * kPi * 31 * x + 0.7) *
                std::sin(2 * kPi * 5 * y / ly + 0.4) +
            0.003 * x * std::sin(2 * kPi * 57 * x + 2.1 + 3 * std::sin(2 * kPi * 9 * y / ly));
        double zeta = z - 0.5 * lz + disp;
        double s = 0.5 * (1 + std::tanh(zeta / delta));
        // Small-scale fluctuations concentrated in the layer.
        double layer = std::exp(-(zeta * zeta) / (4 * delta * delta + 1e-12));
        s += 0.08 * layer * std::sin(2 * kPi * 41 * x + 5 * z) * std::cos(2 * kPi * 7 * y / ly);
        return std::clamp(s, 0.0, 1.0);
    }
};

/// A linear ramp along x: the value at a voxel centre is its x coordinate in [0,1].
class Ramp final : public Generator {
public:
    const char* name() const override { return "ramp"; }
    Dims defaultDims() const override { return {64, 64, 64}; }
    double value(const Dims& d, std::size_t i, std::size_t, std::size_t) const override
    {
        return unit(i, d.x);
    }
};

}  // namespace

std::vector<std::string> generatorNames()
{
    return {"marschner-lobb", "ct-solid", "sdf", "mixing-layer", "ramp"};
}

std::unique_ptr<Generator> makeGenerator(const std::string& name)
{
    if (name == "marschner-lobb") return std::make_unique<MarschnerLobb>();
    if (name == "ct-solid") return std::make_unique<CtSolid>();
    if (name == "sdf") return std::make_unique<SignedDistance>();
    if (name == "mixing-layer") return std::make_unique<MixingLayer>();
    if (name == "ramp") return std::make_unique<Ramp>();
    std::string list;
    for (const auto& n : generatorNames()) list += (list.empty() ? "" : ", ") + n;
    throw ValueError("unknown generator '" + name + "' (expected one of: " + list + ")");
}

Volume generateVolume(const std::string& name, Dims dims, ValueType type,
                      std::array<double, 3> spacing)
{
    auto gen = makeGenerator(name);
    Volume vol(dims, type, spacing);
    const double scale = type == ValueType::U8 ? 255.0 : type == ValueType::U16 ? 65535.0 : 1.0;
    unsigned threads = std::max(1u, std::min(std::thread::hardware_concurrency(), 8u));
    std::vector<std::thread> pool;
    for (unsigned t = 0; t < threads; ++t) {
        pool.emplace_back([&, t] {
            for (std::size_t k = t; k < dims.z; k += threads)
                for (std::size_t j = 0; j < dims.y; ++j)
                    for (std::size_t i = 0; i < dims.x; ++i)
                        vol.set(i, j, k, scale * gen->value(dims, i, j, k));
        });
    }
    for (auto& th : pool) th.join();
    vol.setDescription("generator " + name + " " + dimsText(dims) + " " + valueTypeName(type));
    return vol;
}

}  // namespace brickcast
