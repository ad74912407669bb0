// SPDX-License-Identifier: MIT
// The renderers as the sampler's PointEvaluator: the GLSL kernel in core, out of core (exact or
// streaming) and the CPU reference. The sampler stays free of GL; these adapters join the two.
#pragma once

#include "render/bricked_raycaster.h"
#include "render/camera.h"
#include "render/cpu_raycaster.h"
#include "render/gpu_raycaster.h"
#include "sampler/point_evaluator.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace brickcast::app {

/// The GLSL kernel (needs a current GL context for its lifetime).
class GpuPointEvaluator final : public PointEvaluator {
public:
    GpuPointEvaluator(GpuRaycaster& raycaster, const CameraFrame& frame)
        : mRaycaster(raycaster), mFrame(frame)
    {
    }
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                  std::vector<PointInfo>& info, EvaluationCost& cost) override;
    bool evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale, std::vector<PointInfo>& info,
                             EvaluationCost& cost) override;

private:
    GpuRaycaster& mRaycaster;
    CameraFrame mFrame;
};

/// The GLSL kernel on a brick store, out of core (exact: rays wait for the bricks they need).
class BrickedPointEvaluator final : public PointEvaluator {
public:
    BrickedPointEvaluator(BrickedRaycaster& raycaster, const CameraFrame& frame)
        : mRaycaster(raycaster), mFrame(frame)
    {
    }
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                  std::vector<PointInfo>& info, EvaluationCost& cost) override;
    bool evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale, std::vector<PointInfo>& info,
                             EvaluationCost& cost) override;

private:
    BrickedRaycaster& mRaycaster;
    CameraFrame mFrame;
};

/// The GLSL kernel on a brick store for interactive use: evaluate() is exact like
/// BrickedPointEvaluator's; evaluateSome() never blocks on a whole batch's bricks. It casts a
/// preview pass (coarser resident levels stand in for missing bricks), returns those values as
/// stand-ins and loads the missing bricks in groups until the deadline; once a chunk's preview
/// needs no stand-in it is exact (the same values castPoints gives) and is returned as evaluated.
/// A chunk whose bricks do not fit the pool is halved; a single ray that does not fit is cast
/// exactly (rays suspend and resume while their bricks load), and so is a chunk whose stand-ins
/// loading cannot remove (nothing requested, or a queue that loaded nothing), so every call
/// sequence makes progress.
class StreamingPointEvaluator final : public PointEvaluator {
public:
    StreamingPointEvaluator(BrickedRaycaster& raycaster, const CameraFrame& frame)
        : mRaycaster(raycaster), mFrame(frame)
    {
    }
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                  std::vector<PointInfo>& info, EvaluationCost& cost) override;
    /// Exact, as evaluate(): after the initial grid its bricks are resident, so the cast at 3 h
    /// rarely waits.
    bool evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale, std::vector<PointInfo>& info,
                             EvaluationCost& cost) override;
    std::size_t evaluateSome(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                             std::vector<PointInfo>& info, EvaluationCost& cost,
                             Clock::time_point deadline) override;
    /// Bricks the last preview asked for that are not loaded yet.
    std::size_t queuedBricks() const { return mQueue.size() - mQueued; }
    /// Preview passes cast so far (each a chunk's rays, with stand-ins).
    std::uint64_t previewPasses() const { return mPreviews; }

private:
    BrickedRaycaster& mRaycaster;
    CameraFrame mFrame;
    std::size_t mChunk = 1 << 14;     ///< the most points one preview pass casts
    std::vector<std::size_t> mQueue;  ///< bricks to load before the next preview
    std::size_t mQueued = 0;          ///< of mQueue, how many were handed to the loader
    std::size_t mLoaded = 0;          ///< of those, how many it loaded
    bool mStalled = false;  ///< the last queue loaded nothing: cast the next chunk exactly
    std::vector<glm::dvec4> mStandIns;  ///< the last preview's values (when it covered all points)
    glm::dvec2 mStandInFirst{-1};       ///< the first of those points
    std::uint64_t mPreviews = 0;
};

/// The double-precision CPU reference.
class CpuPointEvaluator final : public PointEvaluator {
public:
    CpuPointEvaluator(CpuRaycaster& raycaster, const CameraFrame& frame)
        : mRaycaster(raycaster), mFrame(frame)
    {
    }
    void evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                  std::vector<PointInfo>& info, EvaluationCost& cost) override;
    bool evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale, std::vector<PointInfo>& info,
                             EvaluationCost& cost) override;

private:
    CpuRaycaster& mRaycaster;
    CameraFrame mFrame;
};

}  // namespace brickcast::app
