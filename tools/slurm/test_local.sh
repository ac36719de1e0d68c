#!/usr/bin/env bash
# End-to-end check of tools/slurm/sweep.sbatch on a real, single-node Slurm: munged, slurmctld
# and slurmd on localhost, configured in a temporary directory (nothing in /etc is touched).
# Submits a 2-task array of a tiny sweep, waits, merges, and checks every cell is there once;
# then a 2-task array of tools/slurm/tune.sbatch on one Optuna journal (one trial per task).
#   tools/slurm/test_local.sh [path/to/nlinkrl]      exit 0 pass, 1 fail, 77 skipped (not root)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
NLINKRL="$(realpath "${1:-$root/build/nlinkrl}")"
export NLINKRL
if [ "$(id -u)" -ne 0 ]; then
  echo "slurm test: skipped (the daemons need root; run as root)"
  exit 77
fi
for b in munged mungekey slurmctld slurmd sbatch sinfo squeue; do
  command -v "$b" >/dev/null || { echo "slurm test: '$b' missing: run tools/setup.sh (slurm-wlm, munge)" >&2; exit 1; }
done
/usr/bin/python3 -c "import optuna" 2>/dev/null || { echo "slurm test: python3-optuna missing: run tools/setup.sh" >&2; exit 1; }

tmp="$(mktemp -d /tmp/nlinkrl-slurm.XXXXXX)"
host="$(hostname -s)"
port=$((17000 + RANDOM % 2000))
cleanup() {
  set +e
  for p in "$tmp/slurmd.pid" "$tmp/slurmctld.pid" "$tmp/munged.pid"; do
    [ -f "$p" ] && kill "$(cat "$p")" 2>/dev/null
  done
  sleep 1
  for p in "$tmp/slurmd.pid" "$tmp/slurmctld.pid" "$tmp/munged.pid"; do
    [ -f "$p" ] && kill -9 "$(cat "$p")" 2>/dev/null
  done
  if [ "${keep:-0}" = 1 ]; then echo "slurm test: logs kept in $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fail() {
  echo "slurm test: FAILED: $*" >&2
  for log in slurmctld.log slurmd.log; do echo "--- $log (last lines)"; tail -n 15 "$tmp/$log" 2>/dev/null; done
  keep=1
  exit 1
}
mkdir -p "$tmp/state" "$tmp/spool" "$tmp/out"

# munge: our own key and socket, so a system munged (if any) is left alone.
mungekey --create --keyfile="$tmp/munge.key" --force >/dev/null
chmod 600 "$tmp/munge.key"
munged --force --key-file="$tmp/munge.key" --socket="$tmp/munge.sock" --pid-file="$tmp/munged.pid" \
  --log-file="$tmp/munged.log" --seed-file="$tmp/munged.seed" || fail "munged did not start"

cat > "$tmp/slurm.conf" <<CONF
ClusterName=nlinkrltest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$tmp/munge.sock
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ReturnToService=2
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$tmp/slurm.conf"
slurmctld -i -f "$SLURM_CONF" || fail "slurmctld did not start"
slurmd -f "$SLURM_CONF" -N "$host" || fail "slurmd did not start"
for _ in $(seq 60); do
  state="$(sinfo -h -n "$host" -o %t 2>/dev/null || true)"
  [ "$state" = idle ] && break
  sleep 1
done
[ "$state" = idle ] || fail "node did not become idle (state '$state')"

cat > "$tmp/spec.toml" <<SPEC
[sweep]
cases = 3
[fixed.run]
max_steps = 1280
[fixed.eval]
reeval_sets = 0
[[axis]]
key = "values"
pattern = "1,n"
n = [0.5, 1]
[fixed.curriculum]
decay_steps = 800
SPEC
cd "$tmp"
sbatch --wait --array=1-2 --cpus-per-task=1 --output="$tmp/job-%A_%a.out" \
  "$root/tools/slurm/sweep.sbatch" "$tmp/spec.toml" "$tmp/out" > "$tmp/sbatch.txt" \
  || { cat "$tmp"/job-*.out 2>/dev/null; fail "the array job failed"; }
echo "slurm test: $(cat "$tmp/sbatch.txt"), tasks finished"
"$NLINKRL" sweep merge "$tmp/out/shard-1" "$tmp/out/shard-2" --out "$tmp/out/merged" || fail "merge incomplete"
rows="$(tail -n +2 "$tmp/out/merged/results.csv" | cut -d, -f1 | sort -n | uniq | wc -l)"
total="$(tail -n +2 "$tmp/out/merged/results.csv" | wc -l)"
[ "$rows" = 6 ] && [ "$total" = 6 ] || fail "expected 6 distinct cells once each, got $rows distinct of $total rows"
for i in 1 2; do
  [ "$(tail -n +2 "$tmp/out/shard-$i/results.csv" | wc -l)" = 3 ] || fail "shard $i does not hold 3 rows"
done
echo "slurm test: sweep passed (2-task array, 6 cells, each exactly once after merge)"

# Two array tasks join one study through its journal; each adds one 1-link trial (one rollout).
cat > "$tmp/space.toml" <<SPACE
[space.ppo]
learning_rate = { float = [3e-4, 3e-3], log = true }
[fixed.eval]
reeval_sets = 1
SPACE
NLINKRL_TUNE="$root/tools/tune.py" sbatch --wait --array=1-2 --cpus-per-task=1 --output="$tmp/tune-%A_%a.out" \
  "$root/tools/slurm/tune.sbatch" "$tmp/tune" --links 1 --seeds 0 --trials 1 --max-steps 1280 \
  --space "$tmp/space.toml" > "$tmp/sbatch-tune.txt" \
  || { cat "$tmp"/tune-*.out 2>/dev/null; fail "the tune array job failed"; }
echo "slurm test: $(cat "$tmp/sbatch-tune.txt"), tune tasks finished"
/usr/bin/python3 "$root/tools/tune.py" trials "$tmp/tune" > "$tmp/trials.csv" || fail "tune.py trials failed"
states="$(tail -n +2 "$tmp/trials.csv" | cut -d, -f1,2 | sort | tr '\n' ' ')"
[ "$states" = "0,COMPLETE 1,COMPLETE " ] || { cat "$tmp"/tune-*.out; fail "expected trials 0 and 1 complete, got '$states'"; }
for i in 1 2; do
  grep -q "^trial [01]: score" "$tmp"/tune-*_$i.out || fail "tune task $i did not report its trial"
done
echo "slurm test: passed (sweep: 2 tasks, 6 cells once each; tune: 2 tasks, one study, trials 0 and 1)"
