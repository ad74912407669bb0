// SPDX-License-Identifier: MIT
// A GL context for tests: one per process, made on first use. Where none can be made the test is
// skipped with the reason, except under CI (CI=true), where a context must exist and it fails.
#pragma once

#include "gl/context.h"

#include <gtest/gtest.h>

namespace brickcast::testing {

/// The shared headless context, or nullptr with @p reason set.
gl::Context* sharedContext(std::string& reason);

}  // namespace brickcast::testing

/// Use at the top of a test that needs GL.
#define BC_REQUIRE_GL()                                                                          \
    do {                                                                                         \
        std::string bcReason_;                                                                   \
        if (!::brickcast::testing::sharedContext(bcReason_)) {                                   \
            const char* bcCi_ = std::getenv("CI");                                               \
            if (bcCi_ && std::string(bcCi_) == "true") FAIL() << "no GL context: " << bcReason_; \
            GTEST_SKIP() << "no GL context: " << bcReason_;                                      \
        }                                                                                        \
    } while (0)
