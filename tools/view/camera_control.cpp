// SPDX-License-Identifier: MIT
// The viewer's camera moves: orbit, pan, zoom and fit.
#include "tools/view/camera_control.h"

#include <algorithm>
#include <cmath>

namespace brickcast::tools {

void orbitCamera(Camera& c, double yawDeg, double pitchDeg)
{
    glm::dvec3 off = c.position - c.lookAt;
    const glm::dvec3 up = glm::normalize(c.up);
    const double r = glm::length(off);
    glm::dvec3 d = off / r;
    const double yaw = glm::radians(yawDeg);
    // Rotate about the up axis (Rodrigues), then tilt towards it, never past it.
    d = d * std::cos(yaw) + glm::cross(up, d) * std::sin(yaw) +
        up * glm::dot(up, d) * (1 - std::cos(yaw));
    const double elevation = std::asin(std::clamp(glm::dot(d, up), -1.0, 1.0));
    const double target =
        std::clamp(elevation + glm::radians(pitchDeg), glm::radians(-85.0), glm::radians(85.0));
    glm::dvec3 flat = d - up * glm::dot(d, up);
    if (glm::length(flat) < 1e-9) flat = glm::dvec3(1, 0, 0);
    flat = glm::normalize(flat);
    d = flat * std::cos(target) + up * std::sin(target);
    c.position = c.lookAt + r * d;
}

void panCamera(Camera& c, int width, int height, double fx, double fy)
{
    CameraFrame f = CameraFrame::make(c, width, height);
    const double dist = glm::length(c.position - c.lookAt);
    const double h =
        c.projection == Projection::Orthographic ? c.orthoHeight : 2 * dist * f.halfHeight;
    const glm::dvec3 shift = (-fx * h * double(width) / height) * f.right + (fy * h) * f.up;
    c.position += shift;
    c.lookAt += shift;
}

void zoomCamera(Camera& c, double factor)
{
    if (c.projection == Projection::Orthographic)
        c.orthoHeight = std::clamp(c.orthoHeight * factor, 1e-3, 100.0);
    else
        c.position = c.lookAt + (c.position - c.lookAt) * std::clamp(factor, 1e-3, 1e3);
}

Camera fitCamera(const Camera& camera)
{
    Camera c = camera;
    c.lookAt = {0, 0, 0};
    glm::dvec3 dir = glm::normalize(camera.position - camera.lookAt);
    const double radius = 0.5 * std::sqrt(3.0);  // the box's longest side is 1
    const double half = glm::radians(std::min(c.fovY, 170.0) / 2);
    c.position = dir * (radius / std::sin(half));
    if (c.projection == Projection::Orthographic) c.orthoHeight = 2 * radius;
    return c;
}

}  // namespace brickcast::tools
