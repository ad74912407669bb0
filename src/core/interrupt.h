// SPDX-License-Identifier: MIT
// Ctrl-C: long jobs poll interruptRequested() at safe points (between ray-casting passes and
// sampler iterations, before loads) and throw Interrupted, so loader threads finish, outputs
// stay unwritten (they are written atomically) and the command exits with status 130.
#pragma once

#include "core/error.h"

#include <atomic>

namespace brickcast {

class Interrupted : public Error {
public:
    Interrupted() : Error("interrupted") {}
};

/// Set by the SIGINT/SIGTERM handler (or a test); cleared by clearInterrupt().
std::atomic<bool>& interruptRequested();
void clearInterrupt();
/// Throws Interrupted when an interrupt was requested.
void checkInterrupt();
/// Installs the handler for SIGINT, SIGTERM and SIGHUP: the first signal requests the interrupt;
/// another one more than a second later, or 30 s without the job stopping, ends the process at
/// once (exit 130). SIGXFSZ is ignored, so that writes beyond a file size limit fail as errors.
void installInterruptHandler();

}  // namespace brickcast
