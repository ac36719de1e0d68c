#!/usr/bin/env bash
# The README's first command: install, build (Release), and a first demo.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/tools/setup.sh"
"$root/tools/build.sh"
bin="${NLINKRL_BUILD_DIR:-$root/build}/nlinkrl"
out="$root/runs/quickstart"
rm -rf "$out/train"
mkdir -p "$out"

echo "== 1-link pendulum released from phi1 = 0.05 rad, no control, 2 s =="
"$bin" simulate --links 1 --state 0,0.05,0,0 --steps 100 > "$out/simulate.csv"
tail -n 1 "$out/simulate.csv"

echo
echo "== train the 1-link default (continuous PPO, seed 0) until the paper's evaluation passes =="
"$bin" train --links 1 --seed 0 --out "$out/train"

echo
echo "== evaluate the exported policy on 50 fresh tests =="
"$bin" eval "$out/train/policy.pt" --seed 2024 | tail -n 1

echo
echo "== its stability zone over phi1 x phi1dot (15x15 cells, 8 tests each; docs/zones.md for full grids) =="
"$bin" zone "$out/train/policy.pt" --grid 15x15 --tests-per-cell 8 --out "$out/zone" | tail -n 3

echo
echo "== an animation of it from eval's first test state (8 s at 20 fps: rail, cart, links, force, strip chart) =="
"$bin" animate "$out/train/policy.pt" --seconds 8 --fps 20 --out "$out/policy.gif"

echo
echo "quickstart: done"
echo "  trajectory:  $out/simulate.csv   (t,x,phi1,xdot,phi1dot per 0.02 s)"
echo "  run:         $out/train/   (policy.pt, summary.json, progress.csv, config.toml, checkpoints/)"
echo "  zone:        $out/zone/zone.png  (zone.csv, zone.json)"
echo "  animation:   $out/policy.gif"
echo "  executable:  $bin   (try: $bin --help)"
