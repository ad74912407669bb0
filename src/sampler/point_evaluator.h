// SPDX-License-Identifier: MIT
// What the sampler asks of a renderer: RGBA at a batch of image-plane points. The sampler knows
// nothing else about rendering; the GLSL kernel, the CPU reference and analytic test images all
// answer through this interface.
#pragma once

#include "render/bricked_raycaster.h"
#include "render/camera.h"
#include "render/cpu_raycaster.h"
#include "render/gpu_raycaster.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace brickcast {

struct EvaluationCost {
    std::uint64_t rays = 0, samples = 0, lookups = 0;
};

class PointEvaluator {
public:
    virtual ~PointEvaluator() = default;
    /// Fills @p out with one RGBA per point (pixel coordinates) and adds what it cost to @p cost.
    virtual void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                          EvaluationCost& cost) = 0;
};

/// The GLSL kernel (needs a current GL context for its lifetime).
class GpuPointEvaluator final : public PointEvaluator {
public:
    GpuPointEvaluator(GpuRaycaster& raycaster, const CameraFrame& frame) : mRaycaster(raycaster), mFrame(frame) {}
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out, EvaluationCost& cost) override;

private:
    GpuRaycaster& mRaycaster;
    CameraFrame mFrame;
};

/// The GLSL kernel on a brick store, out of core (exact: rays wait for the bricks they need).
class BrickedPointEvaluator final : public PointEvaluator {
public:
    BrickedPointEvaluator(BrickedRaycaster& raycaster, const CameraFrame& frame) : mRaycaster(raycaster), mFrame(frame) {}
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out, EvaluationCost& cost) override;

private:
    BrickedRaycaster& mRaycaster;
    CameraFrame mFrame;
};

/// The double-precision CPU reference.
class CpuPointEvaluator final : public PointEvaluator {
public:
    CpuPointEvaluator(const CpuRaycaster& raycaster, const CameraFrame& frame) : mRaycaster(raycaster), mFrame(frame) {}
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out, EvaluationCost& cost) override;

private:
    const CpuRaycaster& mRaycaster;
    CameraFrame mFrame;
};

/// An image given as a function of the point (tests: linear and biquadratic images).
class FunctionEvaluator final : public PointEvaluator {
public:
    explicit FunctionEvaluator(std::function<glm::dvec4(glm::dvec2)> f) : mF(std::move(f)) {}
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out, EvaluationCost& cost) override;

private:
    std::function<glm::dvec4(glm::dvec2)> mF;
};

}  // namespace brickcast
