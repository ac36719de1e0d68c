#!/usr/bin/env bash
# The README's first command: install, build (Release), and a first demo.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/tools/setup.sh"
"$root/tools/build.sh"
bin="${NLINKRL_BUILD_DIR:-$root/build}/nlinkrl"
out="$root/runs/quickstart"
mkdir -p "$out"

echo "== 1-link pendulum released from phi1 = 0.05 rad, no control, 2 s =="
"$bin" simulate --links 1 --state 0,0.05,0,0 --steps 100 > "$out/simulate.csv"
tail -n 1 "$out/simulate.csv"

echo
echo "quickstart: done"
echo "  trajectory:  $out/simulate.csv   (t,x,phi1,xdot,phi1dot per 0.02 s)"
echo "  executable:  $bin   (try: $bin --help)"
