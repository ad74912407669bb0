// SPDX-License-Identifier: MIT
#include "app/point_evaluators.h"

#include "shaders/raycast_layout.h"

#include <algorithm>

namespace brickcast::app {

namespace {
void collect(const std::vector<RayOutput>& rays, std::vector<glm::dvec4>& out, std::vector<PointInfo>& info,
             EvaluationCost& cost)
{
    out.resize(rays.size());
    info.resize(rays.size());
    for (std::size_t i = 0; i < rays.size(); ++i) {
        out[i] = rays[i].color;
        info[i] = {rays[i].rayError, rays[i].dataError, rays[i].flags};
        cost.samples += rays[i].samples;
        cost.lookups += rays[i].lookups;
    }
    cost.rays += rays.size();
}

/// The GLSL drivers (in core and bricked) take single-precision points.
template <class Raycaster>
void castFloat(Raycaster& raycaster, const CameraFrame& frame, const std::vector<glm::dvec2>& points,
               std::vector<glm::dvec4>& out, std::vector<PointInfo>& info, EvaluationCost& cost)
{
    std::vector<glm::vec2> p(points.begin(), points.end());
    collect(raycaster.castPoints(frame, p), out, info, cost);
}

/// Runs @p cast with @p raycaster's step times @p scale, back to its own step afterwards.
template <class Raycaster, class Cast>
bool atStepScale(Raycaster& raycaster, double scale, const Cast& cast)
{
    if (!raycaster.settings().stepOrderMeasurable()) return false;
    struct Restore {
        Raycaster& r;
        ~Restore() { r.setStepScale(1.0); }
    } restore{raycaster};
    raycaster.setStepScale(scale);
    cast();
    return true;
}

/// castFloat() at @p scale times the step, for what the rays report beside their colour.
template <class Raycaster>
bool castFloatAtStepScale(Raycaster& raycaster, const CameraFrame& frame, const std::vector<glm::dvec2>& points,
                          double scale, std::vector<PointInfo>& info, EvaluationCost& cost)
{
    std::vector<glm::dvec4> out;
    return atStepScale(raycaster, scale, [&] { castFloat(raycaster, frame, points, out, info, cost); });
}

}  // namespace

void GpuPointEvaluator::evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                                 std::vector<PointInfo>& info, EvaluationCost& cost)
{
    castFloat(mRaycaster, mFrame, points, out, info, cost);
}


bool GpuPointEvaluator::evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale,
                                            std::vector<PointInfo>& info, EvaluationCost& cost)
{
    return castFloatAtStepScale(mRaycaster, mFrame, points, stepScale, info, cost);
}

void BrickedPointEvaluator::evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                                     std::vector<PointInfo>& info, EvaluationCost& cost)
{
    castFloat(mRaycaster, mFrame, points, out, info, cost);
}


bool BrickedPointEvaluator::evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale,
                                                std::vector<PointInfo>& info, EvaluationCost& cost)
{
    return castFloatAtStepScale(mRaycaster, mFrame, points, stepScale, info, cost);
}

void StreamingPointEvaluator::evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                                       std::vector<PointInfo>& info, EvaluationCost& cost)
{
    castFloat(mRaycaster, mFrame, points, out, info, cost);
}


bool StreamingPointEvaluator::evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale,
                                                  std::vector<PointInfo>& info, EvaluationCost& cost)
{
    return castFloatAtStepScale(mRaycaster, mFrame, points, stepScale, info, cost);
}

std::size_t StreamingPointEvaluator::evaluateSome(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                                                  std::vector<PointInfo>& info, EvaluationCost& cost,
                                                  Clock::time_point deadline)
{
    out.clear();
    info.clear();
    if (points.empty()) return 0;
    // The last preview's values stand in for the same points (the sampler retries from the
    // same first point, perhaps with fewer).
    auto standIns = [&]() {
        if (mStandIns.size() >= points.size() && mStandInFirst == points.front())
            out.assign(mStandIns.begin(), mStandIns.begin() + std::ptrdiff_t(points.size()));
        return std::size_t(0);
    };
    // First the bricks the last preview missed, a group at a time (at least one per call); the
    // next call casts again, so a call never adds a whole chunk's pass after its loads.
    constexpr std::size_t kGroup = 16;
    if (mQueued < mQueue.size()) {
        do {
            const std::size_t n = std::min(kGroup, mQueue.size() - mQueued);
            mLoaded += mRaycaster.loadBricks({mQueue.begin() + std::ptrdiff_t(mQueued), mQueue.begin() + std::ptrdiff_t(mQueued + n)});
            mQueued += n;
        } while (mQueued < mQueue.size() && Clock::now() < deadline);
        if (mQueued == mQueue.size()) mStalled = mLoaded == 0;
        return standIns();
    }
    const std::size_t n = std::min(points.size(), mChunk);
    std::vector<glm::vec2> p(points.begin(), points.begin() + std::ptrdiff_t(n));
    std::vector<std::size_t> requested;
    std::vector<RayOutput> rays = mRaycaster.castPointsPreview(mFrame, p, requested);
    ++mPreviews;
    const bool standIn = std::any_of(rays.begin(), rays.end(), [](const RayOutput& r) { return (r.flags & BC_FLAG_STAND_IN) != 0; });
    if (!standIn) {
        // Every brick was resident: the preview is the exact pass.
        collect(rays, out, info, cost);
        mChunk = std::min<std::size_t>(mChunk + mChunk / 4 + 1, 1 << 14);  // slowly: it was halved for a reason
        mStandIns.clear();
        mStalled = false;
        return n;
    }
    if (requested.empty() || mStalled) {
        // Stand-ins that loading cannot remove (nothing asked for, or the last queue loaded
        // nothing): the exact path, whose rays wait for their bricks, always finishes.
        mStalled = false;
        mStandIns.clear();
        evaluate({points.begin(), points.begin() + std::ptrdiff_t(n)}, out, info, cost);
        return n;
    }
    mStandIns.clear();
    if (n == points.size()) {
        EvaluationCost ignored;
        std::vector<PointInfo> standInInfo;
        collect(rays, mStandIns, standInInfo, ignored);
        mStandInFirst = points.front();
    }
    // The chunk's bricks must fit the pool together: those it read (kept recent by the preview),
    // those it missed and the coarsest level, which stays; constant bricks take no slot.
    // Otherwise fewer points; a single ray that does not fit is cast exactly.
    const std::size_t used = mRaycaster.stats().slotBricksUsed();
    if (requested.size() + used + mRaycaster.coarsestBricks() > std::size_t(mRaycaster.pool().slots())) {
        if (n == 1) {
            evaluate({points.front()}, out, info, cost);
            return 1;
        }
        mChunk = std::max<std::size_t>(1, n / 2);
        return standIns();
    }
    mQueue = std::move(requested);
    mQueued = 0;
    mLoaded = 0;
    return standIns();
}

void CpuPointEvaluator::evaluate(const std::vector<glm::dvec2>& points, std::vector<glm::dvec4>& out,
                                 std::vector<PointInfo>& info, EvaluationCost& cost)
{
    collect(mRaycaster.castPoints(mFrame, points), out, info, cost);
}

bool CpuPointEvaluator::evaluateAtStepScale(const std::vector<glm::dvec2>& points, double stepScale,
                                            std::vector<PointInfo>& info, EvaluationCost& cost)
{
    std::vector<glm::dvec4> out;
    return atStepScale(mRaycaster, stepScale, [&] { collect(mRaycaster.castPoints(mFrame, points), out, info, cost); });
}


}  // namespace brickcast::app
