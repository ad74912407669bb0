// SPDX-License-Identifier: MIT
#include "core/interrupt.h"

#include <csignal>
#include <ctime>

#include <unistd.h>

namespace brickcast {

namespace {
std::atomic<bool> gInterrupt{false};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<long long>::is_always_lock_free,
              "the signal handler needs lock-free atomics");

std::atomic<long long> gFirstNs{0};

long long nowNs()
{
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);  // async-signal-safe
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/// How long a job may take to stop after the first signal before the process ends anyway: a
/// library call that never returns to a safe point (a hostile header) must not outlive a
/// timeout(1) that sends a single SIGTERM.
constexpr unsigned kStopGraceSeconds = 30;

extern "C" void onStopOverdue(int)
{
    _exit(130);
}

extern "C" void onInterrupt(int)
{
    // The first signal asks the job to stop. Another one a second or more later ends the process
    // at once; one right after the first is the same request delivered twice (timeout(1) and
    // terminals signal both the process and its group).
    if (!gInterrupt.load()) {
        gFirstNs.store(nowNs());
        gInterrupt.store(true);
        alarm(kStopGraceSeconds);  // async-signal-safe
    } else if (nowNs() - gFirstNs.load() > 1000000000LL) {
        _exit(130);
    }
}
}  // namespace

std::atomic<bool>& interruptRequested() { return gInterrupt; }

void clearInterrupt()
{
    alarm(0);
    gInterrupt.store(false);
}

void checkInterrupt()
{
    if (gInterrupt.load()) throw Interrupted();
}

void installInterruptHandler()
{
    std::signal(SIGINT, onInterrupt);
    std::signal(SIGTERM, onInterrupt);
    std::signal(SIGHUP, onInterrupt);  // the terminal closed: stop as for Ctrl-C, and clean up
    std::signal(SIGALRM, onStopOverdue);
    // Beyond a file size limit, writes fail with EFBIG and are reported, naming the file, rather
    // than the process being killed with its temporary outputs left behind.
    std::signal(SIGXFSZ, SIG_IGN);
}

}  // namespace brickcast
