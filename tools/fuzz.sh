#!/usr/bin/env bash
# libFuzzer targets of tests/fuzz/ (clang, -fsanitize=fuzzer,address,undefined) in build-fuzz/
# (or $NLINKRL_FUZZ_BUILD_DIR): first every kept regression input once, then each target for
# $NLINKRL_FUZZ_SECONDS (60) from its committed corpus. Any crash, sanitizer report or
# exception other than UserError fails; the input is left in build-fuzz/artifacts/ and belongs
# in tests/fuzz/regressions/<target>/ once the bug is fixed. Called by tools/test.sh.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${NLINKRL_FUZZ_BUILD_DIR:-$root/build-fuzz}"
seconds="${NLINKRL_FUZZ_SECONDS:-60}"
source "$root/tools/cmake_generator.sh"
generator_for "$build"
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS=-g1 \
  -DNLINKRL_FUZZ=ON >/dev/null
start=$SECONDS
cmake --build "$build" -j "$(nproc)" --target fuzz_targets
echo "fuzz.sh: build took $((SECONDS - start)) s"
source "$root/tools/sanitizers/env.sh"

# target:max_len (bytes): a little above the largest seed; resume files carry RNG states as text.
targets=(config:4096 sweep_spec:4096 policy_meta:4096 resume_state:32768 force_csv:1024)
failed=()
mkdir -p "$build/artifacts"
for entry in "${targets[@]}"; do
  t="${entry%%:*}" len="${entry##*:}"
  exe="$build/tests/fuzz/fuzz_$t"
  regressions=("$root/tests/fuzz/regressions/$t"/*)
  if [ -e "${regressions[0]}" ]; then
    echo "fuzz: $t: replaying ${#regressions[@]} regression input(s)"
    "$exe" -runs=1 "${regressions[@]}" >"$build/artifacts/$t-regressions.log" 2>&1 || {
      cat "$build/artifacts/$t-regressions.log"; failed+=("$t (regression)"); }
  fi
  # New inputs go to a scratch corpus in the build folder; the committed one is only read.
  mkdir -p "$build/corpus/$t"
  echo "fuzz: $t: ${seconds} s, max_len $len"
  if "$exe" -max_total_time="$seconds" -max_len="$len" -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 \
       -artifact_prefix="$build/artifacts/$t-" "$build/corpus/$t" "$root/tests/fuzz/corpus/$t" \
       >"$build/artifacts/$t.log" 2>&1; then
    grep -E "stat::(number_of_executed_units|average_exec_per_sec)" "$build/artifacts/$t.log" | tr '\n' ' '; echo
  else
    tail -n 60 "$build/artifacts/$t.log"
    failed+=("$t")
  fi
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]} (inputs in $build/artifacts/)" >&2
  exit 1
fi
echo "fuzz: all ${#targets[@]} targets clean"
