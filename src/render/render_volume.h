// SPDX-License-Identifier: MIT
// The renderer's view of an in-core volume: where it sits in world space and how it is
// reconstructed. The volume occupies a box centred on the origin whose longest side is 1 world
// unit; voxel spacing sets the aspect. Voxel centres sit at texture coordinates (i + 0.5)/n and
// values are reconstructed trilinearly with clamp-to-edge, as GL samples a 3D texture.
//
// Non-finite voxels (f32 only) are replaced before rendering, identically for the GLSL kernel and
// the CPU reference: NaN by the volume's lowest finite value (usually empty space), +Inf by the
// highest finite value and -Inf by the lowest. So no sample, colour or pixel is ever NaN or Inf.
#pragma once

#include "sources/volume.h"

#include <glm/glm.hpp>

#include <array>
#include <cmath>
#include <memory>

namespace brickcast {

class DecodedLevel;

/// The world-space size of a volume of @p dims and @p spacing: longest side 1.
glm::dvec3 volumeExtent(const Dims& dims, const std::array<double, 3>& spacing);
/// One voxel of that volume in world units.
glm::dvec3 voxelExtent(const Dims& dims, const std::array<double, 3>& spacing);

/// Non-finite values replaced as described above, given the volume's finite range.
inline float sanitizeValue(float v, double finiteMin, double finiteMax)
{
    if (std::isnan(v)) return float(finiteMin);
    if (std::isinf(v)) return float(v > 0 ? finiteMax : finiteMin);
    return v;
}

class RenderVolume {
public:
    /// Takes @p volume (move it in to avoid a copy), replacing non-finite voxels as described
    /// above.
    explicit RenderVolume(Volume volume);

    const Volume& volume() const { return mVolume; }
    const ValueStats& sourceStats() const { return mSourceStats; }
    glm::dvec3 boxMin() const { return -0.5 * mExtent; }
    glm::dvec3 boxMax() const { return 0.5 * mExtent; }
    glm::dvec3 extent() const { return mExtent; }
    /// One voxel's size in world units per axis.
    glm::dvec3 voxelSize() const;

    /// Trilinear reconstruction at world position @p p (double precision): in the volume, or with
    /// decoded bricks set, in the brick that owns p (a lossy GPU codec's values as the bricked
    /// kernel reads them).
    double sample(const glm::dvec3& p) const;

    /// Samples @p level (the volume's own level 0 through a GPU codec, same dims) instead of the
    /// volume. Its non-finite values are already replaced.
    void setDecodedBricks(std::shared_ptr<const DecodedLevel> level) { mDecoded = std::move(level); }

private:
    std::shared_ptr<const DecodedLevel> mDecoded;
    Volume mVolume;
    ValueStats mSourceStats;
    glm::dvec3 mExtent{1, 1, 1};
};

}  // namespace brickcast
