#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the project with AddressSanitizer + UndefinedBehaviorSanitizer in BUILD (default
# build-asan) and runs its tests there: the unit tests and the jobs' tests (ctest without the
# command-line scripts and the fuzzers, which have their own sanitizer builds). Any report fails
# the run; third-party reports are suppressed in tools/ubsan.supp, each with its reason.
# Leak checking is off: Mesa's llvmpipe keeps its JIT and driver state until exit.
# Usage: bash tools/sanitize.sh [BUILD]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD="${1:-build-asan}"
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DBRICKCAST_SANITIZE=address > /dev/null
cmake --build "$BUILD" -j2
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=0:halt_on_error=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$PWD/tools/ubsan.supp"
ctest --test-dir "$BUILD" --output-on-failure -j2 -E '^(cli|fuzz)\.'
