#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the project under a sanitizer in a build folder of its own (CMakePresets.json: asan,
# tsan) and runs the tests there; any report fails the run. ctest runs both as sanitize.address
# and sanitize.thread, so the README's test command (and .ci/run) includes them.
#   address: ASan + UBSan over every unit test and the command-line tests, but the fuzzers (their
#            own ASan build, fuzz.header_parsers) and the install test (it links outside programs
#            against the libraries, which would need the sanitizer runtimes too).
#   thread:  TSan over what runs threads: the out-of-core renderer and its loaders, the stores'
#            readers and writers, conversion, meshing, the sources that read in parallel, and
#            the store soak test (4 renders and a verifier at once).
# Under TSan, TBB runs without worker threads and parallelFor on plain threads (src/core/parallel.cpp
# says why). Third-party reports are suppressed in tools/ubsan.supp and tools/tsan.supp, each with its reason.
# Leak checking is off: Mesa's llvmpipe keeps its JIT and driver state until exit.
# Usage: bash tools/sanitize.sh address|thread [BUILD]
set -euo pipefail
cd "$(dirname "$0")/.."
MODE="${1:-}"
case "$MODE" in
    address) preset=asan ;;
    thread) preset=tsan ;;
    *) echo "tools/sanitize.sh: sanitizer '$MODE': expected address or thread" >&2; exit 2 ;;
esac
BUILD="${2:-build-$preset}"
start=$SECONDS
cmake --preset "$preset" -B "$BUILD" > /dev/null
if [ "$MODE" = address ]; then
    cmake --build "$BUILD" -j2
else
    cmake --build "$BUILD" -j2 --target brickcast render_tests app_tests app_job_tests bricking_tests
fi
built=$SECONDS
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=0:halt_on_error=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$PWD/tools/ubsan.supp"
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/tools/tsan.supp"
status=0
if [ "$MODE" = address ]; then
    ctest --test-dir "$BUILD" --output-on-failure -j2 -E '^(fuzz\.|cli\.(install_and_package|deb_on_clean_debian)$)' || status=$?
else
    threaded='OutOfCore|GpuCodecs|HostBrickCacheTest|StoreTest|MeshStoreTest|MeshTest|MeshRender|ConvertJob'
    threaded+='|DescribeStore|StoreBench|ProgressiveRender|RenderJob|VdbSource|Sources|Generators|Pyramid'
    # Not: VdbSource's crash test (it needs OpenVDB to crash on its file; under TSan OpenVDB throws
    # instead), and direct decoding's image test (hundreds of passes, 8 min under TSan; the
    # other GpuCodecs tests load through the same threads).
    ctest --test-dir "$BUILD" --output-on-failure -j2 \
        -R "^(($threaded)\\.|cli\\.soak_stores_under_load$)" \
        -E '^(VdbSource\.AFileThatCrashesOpenVdbsReaderIsAnError|GpuCodecs\.DecodingInTheRayCasterGivesTheImageOfCachedDecoding)$' || status=$?
fi
echo "tools/sanitize.sh $MODE: build $((built - start)) s, tests $((SECONDS - built)) s, exit $status"
exit $status
