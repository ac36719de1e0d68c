#!/bin/bash
# usage: tools/bit_identity.sh OLD_BINARY NEW_BINARY OUT_DIR   (exit 0: every case identical)
# Bit-identity of trainings between two binaries: progress.csv without the wall columns,
# summary.json without wall_s/time_s, policy.pt bytes.
A=$1; B=$2; OUT=$3
set -u
rm -rf "$OUT/A" "$OUT/B"  # run folders of an earlier call would be in the way
mkdir -p $OUT
printf '[run]\ncheckpoint_every = 1\n' > $OUT/every.toml
# Round 1 of the robust preset, written out so that binaries older than a preset's keys run it.
printf '[ppo]\nnormalize_obs = true\nent_coef = 1e-08\n[eval]\ntrigger = "every"\nconfirm_sets = 5\n' > $OUT/robust1.toml
cases=(
 "l1s0|--links 1 --seed 0"
 "l1s1|--links 1 --seed 1"
 "l1s2|--links 1 --seed 2"
 "l2s0|--links 2 --seed 0"
 "d1s0|--links 1 --seed 0 --action discrete"
 "cl1|--links 1 --seed 3 --cl-values 1,4 --cl-decay-steps 20000"
 "ad1|--links 1 --seed 4 --cl-values 1,4 --cl-adaptive"
 "k4|--links 1 --seed 5 --copies 4"
 "l3|--links 3 --seed 0 --max-steps 25600"
 "rb2|--links 2 --seed 0 --config $OUT/robust1.toml"
 "rbk|--links 1 --seed 6 --config $OUT/robust1.toml --copies 3 --normalize-reward on"
)
fail=0
for c in "${cases[@]}"; do
  name=${c%%|*}; args=${c#*|}
  for side in A B; do bin=${!side}; $bin train $args --quiet --out $OUT/$side/$name > /dev/null 2>&1 || echo "$side $name rc=$?"; done
  a=$OUT/A/$name; b=$OUT/B/$name
  pa=$(cut -d, -f1-15 $a/progress.csv | md5sum); pb=$(cut -d, -f1-15 $b/progress.csv | md5sum)
  sa=$(python3 -c "import json;d=json.load(open('$a/summary.json'));[d.pop(k) for k in ('wall_s','time_s')];print(json.dumps(d,sort_keys=True))")
  sb=$(python3 -c "import json;d=json.load(open('$b/summary.json'));[d.pop(k) for k in ('wall_s','time_s')];print(json.dumps(d,sort_keys=True))")
  cmp -s $a/policy.pt $b/policy.pt && pol=same || pol=DIFF
  [ "$pa" = "$pb" ] && prog=same || prog=DIFF
  [ "$sa" = "$sb" ] && summ=same || summ=DIFF
  echo "$name: progress $prog, summary $summ, policy $pol ($(python3 -c "import json;d=json.load(open('$a/summary.json'));print(d['success'],d['timesteps'])"))"
  [ $prog$summ$pol = samesamesame ] || fail=1
done
# resume: stop at 2560, resume to 5120, against straight 5120
for side in A B; do bin=${!side}; $bin train --config $OUT/every.toml --links 1 --seed 6 --max-steps 2560 --quiet --out $OUT/$side/res >/dev/null; $bin train --resume $OUT/$side/res --max-steps 5120 --quiet > /dev/null; done
cut -d, -f1-15 $OUT/A/res/progress.csv | md5sum; cut -d, -f1-15 $OUT/B/res/progress.csv | md5sum; cmp $OUT/A/res/policy.pt $OUT/B/res/policy.pt && echo "resume: same policy"
exit $fail
