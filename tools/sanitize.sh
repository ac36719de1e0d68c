#!/usr/bin/env bash
# The Catch2 suite (and the ctest scripts) again, built with AddressSanitizer + UBSan in
# build-asan/ (or $NLINKRL_ASAN_BUILD_DIR). Called by tools/test.sh after the normal run.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${NLINKRL_ASAN_BUILD_DIR:-$root/build-asan}"
# Release optimisation keeps the trainings in the suite affordable under ASan; -g1 gives
# reports file:line stacks.
source "$root/tools/cmake_generator.sh"
generator_for "$build"
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS=-g1 -DNLINKRL_SANITIZE=ON >/dev/null
# Before the build: catch_discover_tests runs the instrumented test binary to list its tests.
source "$root/tools/sanitizers/env.sh"
start=$SECONDS
cmake --build "$build" -j "$(nproc)"
echo "sanitize.sh: build took $((SECONDS - start)) s"
start=$SECONDS
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 1800 ${NLINKRL_ASAN_CTEST_ARGS:-}
echo "sanitize.sh: tests took $((SECONDS - start)) s"
