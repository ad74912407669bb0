// SPDX-License-Identifier: MIT
// Progress display for long work: a bar with rate and ETA when stderr is a terminal, plain lines
// (at most one every few seconds) otherwise. Nothing is shown for work that ends within the delay,
// so short renders stay quiet.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace brickcast {

class Progress {
public:
    /// @param unit what is counted ("rays"); @param total how many there are.
    Progress(std::string label, std::string unit, std::uint64_t total, bool enabled = true,
             double delaySeconds = 1.0);
    ~Progress();
    Progress(const Progress&) = delete;
    Progress& operator=(const Progress&) = delete;

    void update(std::uint64_t done);
    void finish();

private:
    void draw(bool final);

    std::string mLabel, mUnit;
    std::uint64_t mTotal, mDone = 0;
    bool mEnabled, mTerminal, mShown = false, mFinished = false;
    double mDelay;
    std::chrono::steady_clock::time_point mStart, mLastDraw;
};

}  // namespace brickcast
