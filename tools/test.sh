#!/usr/bin/env bash
# The README's test command: install what is missing, build, run the Catch2 suite via ctest.
# Then the same suite under ASan + UBSan (tools/sanitize.sh) and the libFuzzer targets
# (tools/fuzz.sh), each in its own build folder. NLINKRL_SANITIZERS=0 skips those two for a
# quicker local run; CI runs everything (times in docs/reliability.md).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/tools/setup.sh"
start=$SECONDS
"$root/tools/build.sh"
echo "test.sh: build took $((SECONDS - start)) s"
start=$SECONDS
(cd "${NLINKRL_BUILD_DIR:-$root/build}" && ctest --output-on-failure -j "$(nproc)" --timeout 900)
echo "test.sh: tests took $((SECONDS - start)) s"
[ "${NLINKRL_SANITIZERS:-1}" = 0 ] && exit 0
start=$SECONDS
"$root/tools/sanitize.sh"
"$root/tools/fuzz.sh"
echo "test.sh: sanitized suite and fuzzing took $((SECONDS - start)) s"
