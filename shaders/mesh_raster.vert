#version 450
// SPDX-License-Identifier: MIT
// Meshes with the volume (src/render/mesh_layer.cpp): each vertex projected by the ray caster's
// own camera (common_ray.glsl's cameraRay, inverted), so that the pixel centre (i + 0.5, j + 0.5)
// of the image is rasterised where that pixel's ray meets the surface. Image row j is
// framebuffer row H - 1 - j.
#include "raycast_layout.h"

layout(std140, binding = 0) uniform ParamsBlock { RaycastParams P; };
layout(location = 0) in vec3 aPosition;
layout(location = 1) in vec3 aNormal;
out vec3 vWorld;
out vec3 vNormal;

void main()
{
    vec3 rel = aPosition - P.camPosition.xyz;
    float z = dot(rel, P.camForward.xyz);
    float x = dot(rel, P.camRight.xyz) / P.camExtent.x;
    float y = dot(rel, P.camUp.xyz) / P.camExtent.y;
    vWorld = aPosition;
    vNormal = aNormal;
    float n = BC_MESH_NEAR, f = BC_MESH_FAR;
    if (P.counts.x == 0) {
        // Perspective: x and y over z; depth from z in [n, f].
        gl_Position = vec4(x, y, (z * (f + n) - 2.0 * f * n) / (f - n), z);
    } else {
        // Orthographic: depth from z in [0, f], the image plane at 0.
        gl_Position = vec4(x, y, 2.0 * z / f - 1.0, 1.0);
    }
}
