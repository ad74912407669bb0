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

extern "C" void onInterrupt(int)
{
    // The first signal asks the job to stop. Another one a second or more later ends the process
    // at once; one right after the first is the same request delivered twice (timeout(1) and
    // terminals signal both the process and its group).
    if (!gInterrupt.load()) {
        gFirstNs.store(nowNs());
        gInterrupt.store(true);
    } else if (nowNs() - gFirstNs.load() > 1000000000LL) {
        _exit(130);
    }
}
}  // namespace

std::atomic<bool>& interruptRequested() { return gInterrupt; }

void clearInterrupt() { gInterrupt.store(false); }

void checkInterrupt()
{
    if (gInterrupt.load()) throw Interrupted();
}

void installInterruptHandler()
{
    std::signal(SIGINT, onInterrupt);
    std::signal(SIGTERM, onInterrupt);
}

}  // namespace brickcast
