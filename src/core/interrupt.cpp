// SPDX-License-Identifier: MIT
#include "core/interrupt.h"

#include <csignal>

namespace brickcast {

namespace {
std::atomic<bool> gInterrupt{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void onInterrupt(int sig)
{
    gInterrupt.store(true);
    std::signal(sig, SIG_DFL);  // a second Ctrl-C ends the process at once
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
