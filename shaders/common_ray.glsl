// SPDX-License-Identifier: MIT
// Camera rays and box clipping; the same rules as src/render/camera.cpp and ray_geometry.h.
// Needs the uniform block P (RaycastParams).

/// The ray through image-plane point @p xy (pixel units, origin at the top-left corner).
void cameraRay(vec2 xy, out vec3 origin, out vec3 dir)
{
    float nx = 2.0 * xy.x / P.camExtent.z - 1.0;
    float ny = 1.0 - 2.0 * xy.y / P.camExtent.w;
    vec3 offset = nx * P.camExtent.x * P.camRight.xyz + ny * P.camExtent.y * P.camUp.xyz;
    if (P.counts.x == 0) {
        origin = P.camPosition.xyz;
        dir = normalize(P.camForward.xyz + offset);
    } else {
        origin = P.camPosition.xyz + offset;
        dir = P.camForward.xyz;
    }
}

/// Clips the ray to the volume box; returns false on a miss or a zero-length overlap.
bool clipRayToBox(vec3 o, vec3 d, out float tNear, out float tFar)
{
    tNear = 0.0;
    tFar = uintBitsToFloat(0x7F800000u);  // +inf
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (o[a] < P.boxMin[a] || o[a] > P.boxMax[a]) return false;
            continue;
        }
        float t0 = (P.boxMin[a] - o[a]) / d[a];
        float t1 = (P.boxMax[a] - o[a]) / d[a];
        tNear = max(tNear, min(t0, t1));
        tFar = min(tFar, max(t0, t1));
    }
    return tNear < tFar;
}
