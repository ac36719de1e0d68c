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
# -O1, as OSS-Fuzz builds: the targets run parsers, not trainings, and -O3 under the fuzzer's
# coverage instrumentation took 7 of the build's 9 minutes for the physics files alone.
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS=-g1 \
  -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" -DNLINKRL_FUZZ=ON >/dev/null
start=$SECONDS
cmake --build "$build" -j "$(nproc)" --target fuzz_targets
echo "fuzz.sh: build took $((SECONDS - start)) s"
source "$root/tools/sanitizers/env.sh"

# target:max_len (bytes): a little above the largest seed; resume files carry RNG states as text.
targets=(config:4096 sweep_spec:4096 policy_meta:4096 policy_meta_fields:4096 resume_state:32768 force_csv:1024
         results_csv:2048 policy_file:65536)
mkdir -p "$build/artifacts"
# One target: its kept regression inputs once, then fuzzing from the committed corpus (new
# inputs go to a scratch corpus in the build folder; the committed one is only read). Writes
# its report to artifacts/<target>.report, whose last line is "fuzz: <target>: clean" only when
# nothing was found (a report without it, however it ended, is a failure).
fuzz_one() {
  local t="$1" len="$2" exe="$build/tests/fuzz/fuzz_$1" report="$build/artifacts/$1.report" rc=0
  : >"$report"
  local regressions=("$root/tests/fuzz/regressions/$t"/*)
  if [ -e "${regressions[0]}" ]; then
    echo "fuzz: $t: replaying ${#regressions[@]} regression input(s)" >>"$report"
    "$exe" -runs=1 "${regressions[@]}" >"$build/artifacts/$t-regressions.log" 2>&1 || {
      cat "$build/artifacts/$t-regressions.log" >>"$report"; echo "fuzz: $t: a regression input FAILED" >>"$report"; rc=1; }
  fi
  mkdir -p "$build/corpus/$t"
  echo "fuzz: $t: ${seconds} s, max_len $len" >>"$report"
  if "$exe" -max_total_time="$seconds" -max_len="$len" -timeout=10 -rss_limit_mb=4096 -print_final_stats=1 \
       -artifact_prefix="$build/artifacts/$t-" "$build/corpus/$t" "$root/tests/fuzz/corpus/$t" \
       >"$build/artifacts/$t.log" 2>&1; then
    { grep -E "stat::(number_of_executed_units|average_exec_per_sec)" "$build/artifacts/$t.log" | tr '\n' ' ' || true; echo; } >>"$report"
  else
    tail -n 60 "$build/artifacts/$t.log" >>"$report"
    echo "fuzz: $t: FAILED" >>"$report"
    rc=1
  fi
  [ $rc -ne 0 ] || echo "fuzz: $t: clean" >>"$report"
}

# The targets are single-threaded: run as many at once as there are cores.
slots="${NLINKRL_FUZZ_JOBS:-$(nproc)}"
start=$SECONDS
for entry in "${targets[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$slots" ]; do wait -n || true; done
  fuzz_one "${entry%%:*}" "${entry##*:}" &
done
wait
failed=()
for entry in "${targets[@]}"; do
  t="${entry%%:*}"
  cat "$build/artifacts/$t.report"
  [ "$(tail -n 1 "$build/artifacts/$t.report")" = "fuzz: $t: clean" ] || failed+=("$t")
done
echo "fuzz.sh: fuzzing took $((SECONDS - start)) s"
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]} (inputs in $build/artifacts/)" >&2
  exit 1
fi
echo "fuzz: all ${#targets[@]} targets clean"
