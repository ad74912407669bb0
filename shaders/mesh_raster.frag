#version 450
// SPDX-License-Identifier: MIT
// Meshes with the volume: the nearest surface per pixel, as the ray caster reads it
// (BC_EFFECT_MESHES in raycast_points.comp): where (world position, 1), its face's normal and its
// mesh's colour and opacity. The ray caster shades it along its own ray. The normal is the vertex
// normals interpolated (as the CPU reference interpolates them at its hit), or where they cancel
// the face's.
layout(std430, binding = 0) readonly buffer FaceNormalBlock { vec4 faceNormals[]; };
layout(location = 0) uniform uint uFirstFace;
layout(location = 1) uniform vec4 uColor;  // rgb, a: opacity

in vec3 vWorld;
in vec3 vNormal;
layout(location = 0) out vec4 oPosition;
layout(location = 1) out vec4 oNormal;
layout(location = 2) out vec4 oColor;

void main()
{
    oPosition = vec4(vWorld, 1.0);
    float len = length(vNormal);
    oNormal = vec4(len > 0.0 ? vNormal / len : faceNormals[uFirstFace + uint(gl_PrimitiveID)].xyz, 0.0);
    oColor = uColor;
}
