#!/usr/bin/env bash
# Configures and builds (Release by default) into build/ (or $NLINKRL_BUILD_DIR).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${NLINKRL_BUILD_DIR:-$root/build}"
source "$root/tools/cmake_generator.sh"
generator_for "$build"
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE="${CMAKE_BUILD_TYPE:-Release}" >/dev/null
cmake --build "$build" -j "$(nproc)"
