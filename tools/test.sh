#!/usr/bin/env bash
# The README's test command: install what is missing, build, run the Catch2 suite via ctest.
# NLINKRL_SANITIZERS=1 then runs the same suite under ASan + UBSan (tools/sanitize.sh) and the
# fuzz targets (tools/fuzz.sh). They are not yet on by default: on this 2-core machine they add
# about 50 min (sanitized build 15 min + suite 21 min, fuzz build 9 min + 5 min of fuzzing),
# too close to CI's 90-minute limit on a loaded machine (docs/reliability.md).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/tools/setup.sh"
start=$SECONDS
"$root/tools/build.sh"
echo "test.sh: build took $((SECONDS - start)) s"
start=$SECONDS
(cd "${NLINKRL_BUILD_DIR:-$root/build}" && ctest --output-on-failure -j "$(nproc)" --timeout 900)
echo "test.sh: tests took $((SECONDS - start)) s"
[ "${NLINKRL_SANITIZERS:-0}" = 1 ] || exit 0
"$root/tools/sanitize.sh"
"$root/tools/fuzz.sh"
