#!/usr/bin/env bash
# Re-makes tests/golden/: the first rollouts of the 1-link and 2-link trainings that
# tests/test_determinism.cpp pins. Run it only when a change of results is intended, and say so
# in the commit.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bin="${1:-$root/build/nlinkrl}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
for links in 1 2; do
  "$bin" train --quiet --links "$links" --seed 0 --max-steps 4096 --out "$tmp/$links" >/dev/null
  # progress.csv without its two wall-clock columns (wall_s, steps_per_s)
  sed -E 's/,[^,]*,[^,]*$//' "$tmp/$links/progress.csv" > "$root/tests/golden/progress_${links}link_seed0.csv"
done
echo "golden: wrote tests/golden/progress_{1,2}link_seed0.csv"
