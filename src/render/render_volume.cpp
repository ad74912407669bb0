// SPDX-License-Identifier: MIT
#include "render/render_volume.h"

#include "store/brick_store.h"

#include <algorithm>
#include <cmath>

namespace brickcast {

RenderVolume::RenderVolume(Volume volume)
    : mVolume(std::move(volume)), mSourceStats(mVolume.stats())
{
    if (!mSourceStats.allFinite()) {
        for (std::size_t i = 0, n = mVolume.voxelCount(); i < n; ++i) {
            double v = mVolume.value(i);
            if (std::isnan(v))
                mVolume.set(i, mSourceStats.min);
            else if (std::isinf(v))
                mVolume.set(i, v > 0 ? mSourceStats.max : mSourceStats.min);
        }
    }
    mExtent = volumeExtent(mVolume.dims(), mVolume.spacing());
}

glm::dvec3 volumeExtent(const Dims& d, const std::array<double, 3>& s)
{
    glm::dvec3 size(double(d.x) * s[0], double(d.y) * s[1], double(d.z) * s[2]);
    return size / std::max({size.x, size.y, size.z});
}

glm::dvec3 voxelExtent(const Dims& d, const std::array<double, 3>& s)
{
    return volumeExtent(d, s) / glm::dvec3(double(d.x), double(d.y), double(d.z));
}

glm::dvec3 RenderVolume::voxelSize() const
{
    return voxelExtent(mVolume.dims(), mVolume.spacing());
}

double RenderVolume::sample(const glm::dvec3& p) const
{
    const Dims& d = mVolume.dims();
    glm::dvec3 tc = (p - boxMin()) / mExtent;
    const double n[3] = {double(d.x), double(d.y), double(d.z)};
    if (mDecoded) {
        const double u[3] = {tc.x * n[0] - 0.5, tc.y * n[1] - 0.5, tc.z * n[2] - 0.5};
        return mDecoded->sample(u);
    }
    const long long last[3] = {(long long)d.x - 1, (long long)d.y - 1, (long long)d.z - 1};
    long long i0[3], i1[3];
    double w[3];
    for (int a = 0; a < 3; ++a) {
        double u = tc[a] * n[a] - 0.5;
        double f = std::floor(u);
        w[a] = u - f;
        long long i = (long long)f;
        i0[a] = std::clamp(i, 0LL, last[a]);
        i1[a] = std::clamp(i + 1, 0LL, last[a]);
    }
    auto at = [&](long long x, long long y, long long z) {
        return mVolume.value(std::size_t(x), std::size_t(y), std::size_t(z));
    };
    double c00 = at(i0[0], i0[1], i0[2]) * (1 - w[0]) + at(i1[0], i0[1], i0[2]) * w[0];
    double c10 = at(i0[0], i1[1], i0[2]) * (1 - w[0]) + at(i1[0], i1[1], i0[2]) * w[0];
    double c01 = at(i0[0], i0[1], i1[2]) * (1 - w[0]) + at(i1[0], i0[1], i1[2]) * w[0];
    double c11 = at(i0[0], i1[1], i1[2]) * (1 - w[0]) + at(i1[0], i1[1], i1[2]) * w[0];
    double c0 = c00 * (1 - w[1]) + c10 * w[1];
    double c1 = c01 * (1 - w[1]) + c11 * w[1];
    return c0 * (1 - w[2]) + c1 * w[2];
}

}  // namespace brickcast
