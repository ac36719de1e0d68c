#!/usr/bin/env bash
# Time per call and object size of a policy's C header (`nlinkrl export --format c`).
#
#   tools/bench_c_export.sh POLICY.pt [NLINKRL_BINARY]
#   CC=clang CFLAGS="-O3 -march=native" tools/bench_c_export.sh models/ppo_2link.pt
#
# Exports the header, compiles a driver that calls nlinkrl_policy() and nlinkrl_policy_f() on
# 1024 fixed states (uniform in +-0.3) 20 000 times per run, 21 runs, and prints the median
# (and the fastest run) in ns per call; then the size of an object file holding both functions
# (`size`: text = code + the weights, which are read-only data in .rodata/.text).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
policy="${1:?usage: tools/bench_c_export.sh POLICY.pt [NLINKRL_BINARY]}"
nlinkrl="${2:-${NLINKRL_BUILD_DIR:-$root/build}/nlinkrl}"
cc="${CC:-gcc}"
cflags="${CFLAGS:--O2}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$nlinkrl" export "$policy" --format c --out "$work/policy.h" >/dev/null
cat >"$work/bench.c" <<'EOF'
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "policy.h"
#define D NLINKRL_POLICY_STATE_DIM
#define NS 1024
#define CALLS 20000
#define RUNS 21
static double s[NS][D];
static float sf[NS][D];
static volatile double sink;
static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec * 1e9 + t.tv_nsec;
}
static int by_value(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}
int main(void) {
  double ns[2][RUNS], acc = 0;
  unsigned long long r = 88172645463325252ull;
  int i, j, v;
  for (i = 0; i < NS; ++i)
    for (j = 0; j < D; ++j) {
      r ^= r << 13; r ^= r >> 7; r ^= r << 17;  /* xorshift64 */
      s[i][j] = ((double)(r >> 11) / 9007199254740992.0 * 2.0 - 1.0) * 0.3;
      sf[i][j] = (float)s[i][j];
    }
  for (v = 0; v < 2; ++v)
    for (j = 0; j < RUNS; ++j) {
      const double t0 = now();
      if (v == 0) {
        double f;
        for (i = 0; i < CALLS; ++i) { nlinkrl_policy(s[i % NS], &f); acc += f; }
      } else {
        float f;
        for (i = 0; i < CALLS; ++i) { nlinkrl_policy_f(sf[i % NS], &f); acc += f; }
      }
      ns[v][j] = (now() - t0) / CALLS;
    }
  sink = acc;
  for (v = 0; v < 2; ++v) {
    qsort(ns[v], RUNS, sizeof ns[v][0], by_value);
    printf("%-22s median %7.1f ns/call (fastest run %7.1f; %d runs of %d calls)\n",
           v == 0 ? "nlinkrl_policy" : "nlinkrl_policy_f", ns[v][RUNS / 2], ns[v][0], RUNS, CALLS);
  }
  return 0;
}
EOF
cat >"$work/use.c" <<'EOF'
#include "policy.h"
void use_double(const double *s, double *f);
void use_float(const float *s, float *f);
void use_double(const double *s, double *f) { nlinkrl_policy(s, f); }
void use_float(const float *s, float *f) { nlinkrl_policy_f(s, f); }
EOF
cd "$work"
# shellcheck disable=SC2086
"$cc" -std=c99 -Wall -Wextra -Werror $cflags -o bench bench.c -lm
echo "$policy: $cc -std=c99 $cflags ($(grep -m1 'Controller:' policy.h | sed 's/^ \* //'))"
./bench
# shellcheck disable=SC2086
"$cc" -std=c99 -Wall -Wextra -Werror $cflags -c use.c -o use.o
size use.o | awk 'NR == 2 { printf "object with both functions: text %d B, data %d B, bss %d B (header %d B)\n", $1, $2, $3, '"$(stat -c %s policy.h)"' }'
