#!/bin/sh
# Regenerates the zone figures of docs/zones.md, one command at a time (the machine is
# shared), and prints each command with its wall time. NLINKRL=path/to/nlinkrl overrides.
# usage: tools/zone_figures.sh [fig5|fig6|full2|robust|all]
set -eu
cd "$(dirname "$0")/.."
NL=${NLINKRL:-build/nlinkrl}
F=docs/figures
R2="--range phi1=-0.3:0.3,phi2=-0.3:0.3"
run() {
  echo "\$ nlinkrl $*"
  t0=$(date +%s.%N)
  "$NL" "$@" | grep -E "area|forward" || true
  echo "  wall $(echo "$(date +%s.%N) - $t0" | bc) s"
}
what=${1:-all}
if [ "$what" = full2 ] || [ "$what" = all ]; then
  run zone models/ppo_2link.pt $R2 --grid 41x41 --tests-per-cell 100 --out $F/zone_ppo_2link
fi
if [ "$what" = fig5 ] || [ "$what" = all ]; then
  G="--grid 41x41 --tests-per-cell 10"
  run zone models/lqr_1link.pt $G --out $F/zone_lqr_1link_41x41x10
  run zone models/ppo_1link.pt $G --out $F/zone_ppo_1link_41x41x10 --overlay $F/zone_lqr_1link_41x41x10
  run zone models/lqr_2link.pt $R2 $G --out $F/zone_lqr_2link_41x41x10 --overlay $F/zone_ppo_2link
  G3="--grid 21x21 --tests-per-cell 10"
  run zone models/lqr_3link.pt $G3 --out $F/zone_lqr_3link_21x21x10
  run zone models/ppo_3link.pt $G3 --out $F/zone_ppo_3link_21x21x10 --overlay $F/zone_lqr_3link_21x21x10
fi
if [ "$what" = fig6 ] || [ "$what" = all ]; then
  for m in "--length-scale 1.1 len1.1" "--length-scale 1.2 len1.2" "--mass-scale 1.1 mass1.1" \
           "--mass-scale 1.2 mass1.2" "--friction 0.01 fric0.01" "--friction 0.02 fric0.02"; do
    set -- $m
    run zone models/ppo_2link.pt "$1" "$2" $R2 --grid 41x41 --tests-per-cell 10 \
      --out $F/zone_ppo_2link_$3_41x41x10 --overlay $F/zone_ppo_2link
  done
fi
if [ "$what" = robust ] || [ "$what" = all ]; then
  G3="--grid 21x21 --tests-per-cell 10"
  run zone models/robust_3link.pt $G3 --out $F/zone_robust_3link_21x21x10 --overlay $F/zone_lqr_3link_21x21x10
  # 4 links: tests start from +-0.01, and both zones lie well inside the 3-link ranges.
  R4="--range phi1=-0.15:0.15,phi2=-0.15:0.15,phi3=-0.08:0.08"
  run zone models/lqr_4link.pt $R4 $G3 --out $F/zone_lqr_4link_21x21x10
  run zone models/robust_4link.pt $R4 $G3 --out $F/zone_robust_4link_21x21x10 --overlay $F/zone_lqr_4link_21x21x10
fi
