// SPDX-License-Identifier: MIT
// Small volumes and settings the render tests share, and GPU/CPU comparison helpers.
#pragma once

#include "render/camera.h"
#include "render/cpu_raycaster.h"
#include "render/render_settings.h"
#include "render/render_volume.h"
#include "render/transfer_function.h"

#include <vector>

namespace brickcast::testing {

/// A volume of @p dims whose every voxel holds @p value.
Volume constantVolume(Dims dims, double value, ValueType type = ValueType::F32);

/// A transfer function that maps every value to emission @p e (grey) and absorption @p a.
TransferFunction constantTf(double e, double a);

/// An orthographic camera looking down -z at the unit box, framing [-0.5, 0.5]^2 exactly.
Camera orthoDownZ(double height = 1.0);

/// Pixel centres of a width x height image.
std::vector<glm::dvec2> pixelCentresD(int width, int height);

struct Comparison {
    double maxDiff = 0;     ///< largest |gpu - cpu| over rgba
    std::size_t worst = 0;  ///< index of the worst ray
    bool anyNonFinite = false;
};

/// The largest |a - b| over the rgba of two images' rays.
double maxColorDiff(const std::vector<RayOutput>& a, const std::vector<RayOutput>& b);

/// Renders @p points with both the GLSL kernel and the CPU reference. Needs a current GL context.
Comparison compareGpuCpu(const RenderVolume& vol, const TransferFunction& tf,
                         const RenderSettings& s, const CameraFrame& frame,
                         const std::vector<glm::dvec2>& points,
                         std::vector<RayOutput>* gpuOut = nullptr,
                         std::vector<RayOutput>* cpuOut = nullptr);

}  // namespace brickcast::testing
