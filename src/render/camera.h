// SPDX-License-Identifier: MIT
// Cameras and the mapping from image-plane points to rays. A point (x, y) is in pixel units with
// (0,0) at the top-left corner of the image: pixel (i, j) has its centre at (i + 0.5, j + 0.5).
// The GLSL kernel evaluates the same formula (common_ray.glsl) from the frame set up here.
#pragma once

#include <glm/glm.hpp>

namespace brickcast {

enum class Projection { Perspective, Orthographic };

struct Camera {
    Projection projection = Projection::Perspective;
    glm::dvec3 position{0, 0, 2};
    glm::dvec3 lookAt{0, 0, 0};
    glm::dvec3 up{0, 1, 0};
    double fovY = 40;          ///< perspective: vertical field of view, degrees
    double orthoHeight = 1.5;  ///< orthographic: height of the view in world units

    /// @throw ValueError for a zero view direction, an up vector parallel to it, or a bad
    /// fov/height.
    void validate() const;
};

struct Ray {
    glm::dvec3 origin, dir;  ///< dir is unit length
};

/// The camera's orthonormal frame for one image size.
struct CameraFrame {
    Projection projection = Projection::Perspective;
    glm::dvec3 position, forward, right, up;
    double halfWidth = 0, halfHeight = 0;  ///< tan of half-angles (perspective) or world units
    int width = 0, height = 0;

    /// @throw ValueError as Camera::validate, or for an image size < 1.
    static CameraFrame make(const Camera& cam, int width, int height);
    Ray ray(double x, double y) const;
};

}  // namespace brickcast
