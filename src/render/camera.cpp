// SPDX-License-Identifier: MIT
#include "render/camera.h"

#include "core/error.h"

#include <cmath>
#include <string>

namespace brickcast {

void Camera::validate() const
{
    glm::dvec3 d = lookAt - position;
    double len = glm::length(d);
    if (!(len > 1e-12) || !std::isfinite(len))
        throw ValueError("camera: position and look_at coincide, so the camera looks nowhere");
    double upLen = glm::length(up);
    if (!(upLen > 1e-12) || !std::isfinite(upLen))
        throw ValueError("camera: up must be a non-zero vector");
    double s = glm::length(glm::cross(d / len, up / upLen));
    if (s < 1e-6) throw ValueError("camera: up is parallel to the view direction");
    if (projection == Projection::Perspective && !(fovY > 0 && fovY < 180))
        throw ValueError("camera: fov_y must be in (0, 180) degrees, got " + std::to_string(fovY));
    if (projection == Projection::Orthographic && !(orthoHeight > 0 && std::isfinite(orthoHeight)))
        throw ValueError("camera: height must be positive, got " + std::to_string(orthoHeight));
}

CameraFrame CameraFrame::make(const Camera& cam, int width, int height)
{
    cam.validate();
    if (width < 1 || height < 1) throw ValueError("camera: image size must be at least 1x1");
    CameraFrame f;
    f.projection = cam.projection;
    f.position = cam.position;
    f.forward = glm::normalize(cam.lookAt - cam.position);
    f.right = glm::normalize(glm::cross(f.forward, cam.up));
    f.up = glm::cross(f.right, f.forward);
    double aspect = double(width) / double(height);
    f.halfHeight = cam.projection == Projection::Perspective ? std::tan(glm::radians(cam.fovY) / 2)
                                                             : cam.orthoHeight / 2;
    f.halfWidth = f.halfHeight * aspect;
    f.width = width;
    f.height = height;
    return f;
}

Ray CameraFrame::ray(double x, double y) const
{
    double nx = 2 * x / width - 1;
    double ny = 1 - 2 * y / height;
    if (projection == Projection::Perspective)
        return {position, glm::normalize(forward + nx * halfWidth * right + ny * halfHeight * up)};
    return {position + nx * halfWidth * right + ny * halfHeight * up, forward};
}

}  // namespace brickcast
