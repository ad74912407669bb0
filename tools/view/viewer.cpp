// SPDX-License-Identifier: MIT
// The viewer's window and frame loop.
#include "gl/gl.h"

#include "tools/view/viewer.h"

#include "tools/view/script.h"
#include "core/interrupt.h"

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <utility>

namespace brickcast::tools {

Viewer::Viewer(ViewState state, const std::string& title, bool debugGl)
    : mState(std::move(state)),
      mWindow(openWindow(mState, title, debugGl)),
      mRenderer(mState),
      mDisplay(mState.scene.width, mState.scene.height),
      mInput(mWindow->window(), mState),
      mHud(mWindow->window(), mWindow->renderer())
{
}

Viewer::RendererInContext::RendererInContext(ViewState& state) : mState(state)
{
    mState.render = std::make_unique<app::ProgressiveRender>(mState.sampler, false, mState.budgets);
}

std::unique_ptr<gl::WindowContext> Viewer::openWindow(const ViewState& state,
                                                      const std::string& title, bool debugGl)
{
    auto window =
        std::make_unique<gl::WindowContext>(state.scene.width, state.scene.height, title, debugGl);
    std::printf("brickcast view: %s, GL %s\n%s", window->renderer().c_str(),
                window->version().c_str(), kKeyHelp);
    return window;
}

void Viewer::run()
{
    while (!mState.quit && !glfwWindowShouldClose(mWindow->window()) &&
           !interruptRequested().load()) {
        if (mState.dirty || !mState.render->done())
            glfwPollEvents();
        else
            glfwWaitEventsTimeout(0.1);
        mInput.drag();
        frame();
    }
}

void Viewer::play(const std::string& path)
{
    playScript(mState, path, *mWindow, [this]() { return frame(); });
}

bool Viewer::frame()
{
    const auto t0 = Clock::now();
    followWindowSize();
    const double slice =
        std::max(std::min(0.005, mState.frameTarget), mState.frameTarget - mDrawSeconds);
    const bool completed = mState.work(
        t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(slice)));
    const double workSeconds = secondsSince(t0);
    const auto t1 = Clock::now();
    mDisplay.update(mState);
    int fw = 0, fh = 0;
    glfwGetFramebufferSize(mWindow->window(), &fw, &fh);
    mDisplay.blit(mState.scene.width, mState.scene.height, fw, fh);
    mHud.draw(mState, mFrameSeconds, mDrawSeconds);
    glfwSwapBuffers(mWindow->window());
    gl::checkErrors("viewer frame");
    const double d = secondsSince(t1), f = secondsSince(t0);
    mDrawSeconds = mFrames ? 0.8 * mDrawSeconds + 0.2 * d : d;
    mFrameSeconds = mFrames ? 0.8 * mFrameSeconds + 0.2 * f : f;
    if (mState.verbose && mState.render->started()) {
        const AdaptiveSampler& s = mState.render->sampler();
        const auto [cast, total] = s.progress();
        std::printf(
            "frame %d: %.1f ms (refinement %.1f ms, display %.1f ms); iteration %d, %zu of %zu "
            "rays cast%s\n",
            mFrames, 1e3 * f, 1e3 * workSeconds, 1e3 * d, s.iteration(), cast, total,
            s.provisional() ? "; coarser levels stand in" : "");
    }
    ++mFrames;
    // The shot is what the window shows (written outside the frame's time); after a change
    // in this frame's HUD it waits a frame.
    if (!mState.screenshotPending.empty() && !mState.dirty) {
        mState.screenshot(mState.screenshotPending);
        mState.screenshotPending.clear();
    }
    return completed;
}

void Viewer::followWindowSize()
{
    const int w = mInput.width(), h = mInput.height();
    if (w <= 0 || h <= 0 || (w == mState.scene.width && h == mState.scene.height)) return;
    mState.scene.width = std::min(w, 16384);
    mState.scene.height = std::min(h, 16384);
    mDisplay.resize(mState.scene.width, mState.scene.height);
    mState.dirty = true;
    if (mState.verbose) std::printf("resize: %dx%d\n", mState.scene.width, mState.scene.height);
}

}  // namespace brickcast::tools
