#!/usr/bin/env bash
# The README's test command: install what is missing, build, run the Catch2 suite via ctest.
# NLINKRL_SANITIZERS=1 (what .ci/run sets) then runs the same suite under ASan + UBSan
# (tools/sanitize.sh) and the libFuzzer targets (tools/fuzz.sh), each in its own build folder;
# they take about half an hour more on two cores (docs/reliability.md).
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
start=$SECONDS
"$root/tools/sanitize.sh"
"$root/tools/fuzz.sh"
echo "test.sh: sanitized suite and fuzzing took $((SECONDS - start)) s"
