// SPDX-License-Identifier: MIT
// The viewer's camera moves (orbit, pan, zoom, fit) as functions of a Camera.
#pragma once

#include "render/camera.h"

namespace brickcast::tools {

/// Turns @p camera about its look-at point: @p yawDeg about its up axis, then @p pitchDeg towards
/// it, never past 85 degrees of elevation.
void orbitCamera(Camera& camera, double yawDeg, double pitchDeg);

/// Shifts @p camera and its look-at point by @p fx of the view's height to the left and @p fy of
/// it up, for an image of @p width x @p height.
void panCamera(Camera& camera, int width, int height, double fx, double fy);

/// The distance to the look-at point (orthographic: the view's height) times @p factor, within
/// limits.
void zoomCamera(Camera& camera, double factor);

/// @p camera's direction, looking at the origin from the distance that frames the whole volume
/// box.
Camera fitCamera(const Camera& camera);

}  // namespace brickcast::tools
