// SPDX-License-Identifier: MIT
#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace brickcast {

namespace {
double secondsSince(std::chrono::steady_clock::time_point t)
{
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

Progress::Progress(std::string label, std::string unit, std::uint64_t total, bool enabled,
                   double delaySeconds)
    : mLabel(std::move(label)),
      mUnit(std::move(unit)),
      mTotal(total),
      mEnabled(enabled),
      mTerminal(isatty(fileno(stderr)) != 0),
      mDelay(delaySeconds),
      mStart(std::chrono::steady_clock::now()),
      mLastDraw(mStart)
{
}

Progress::~Progress()
{
    finish();
}

void Progress::update(std::uint64_t done)
{
    mDone = done;
    if (!mEnabled || secondsSince(mStart) < mDelay) return;
    double sinceDraw = secondsSince(mLastDraw);
    if (mShown && sinceDraw < (mTerminal ? 0.1 : 5.0)) return;
    draw(false);
}

void Progress::finish()
{
    if (mFinished) return;
    mFinished = true;
    if (mShown) draw(true);
}

void Progress::draw(bool final)
{
    mShown = true;
    mLastDraw = std::chrono::steady_clock::now();
    double elapsed = secondsSince(mStart);
    double frac = mTotal ? double(mDone) / double(mTotal) : 1.0;
    double rate = elapsed > 0 ? double(mDone) / elapsed : 0.0;
    double eta = rate > 0 ? double(mTotal - mDone) / rate : 0.0;
    if (mTerminal) {
        const int width = 30;
        int filled = int(frac * width + 0.5);
        std::string bar(filled, '#');
        bar.resize(width, '.');
        std::fprintf(stderr, "\r%s [%s] %5.1f%%  %.3g %s/s  ETA %.0fs ", mLabel.c_str(),
                     bar.c_str(), 100.0 * frac, rate, mUnit.c_str(), eta);
        if (final) std::fputc('\n', stderr);
    } else {
        std::fprintf(stderr, "%s: %.1f%% (%llu/%llu %s, %.3g %s/s, ETA %.0fs)\n", mLabel.c_str(),
                     100.0 * frac, static_cast<unsigned long long>(mDone),
                     static_cast<unsigned long long>(mTotal), mUnit.c_str(), rate, mUnit.c_str(),
                     eta);
    }
    std::fflush(stderr);
}

}  // namespace brickcast
