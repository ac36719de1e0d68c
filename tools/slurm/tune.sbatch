#!/usr/bin/env bash
# An Optuna study as a Slurm array: every task runs tools/tune.py on the same journal
# (OUT/journal.log, on a filesystem all nodes see) and adds --trials trials to the one study.
#   export NLINKRL=$PWD/build/nlinkrl          # the binary every task runs (else build/nlinkrl)
#   sbatch --array=1-8 --cpus-per-task=2 tools/slurm/tune.sbatch OUT --links 3 --seeds 0-4 --trials 10
#   tools/tune.py best OUT                     # at any time; the study then holds 8 x 10 trials
# Submit from the repository root (tools/tune.py is found there; or export NLINKRL_TUNE=path).
# Re-submitting adds trials again. At the time limit Slurm's SIGTERM fails each task's running
# trial and queues its parameters for the next run; a task killed outright leaves its trial
# RUNNING until a later task on the same node fails it and queues it (docs/history/robust-rounds.md).
# --cpus-per-task sets --jobs (trainings at once per task); a later --jobs in the arguments wins.
#SBATCH --job-name=nlinkrl-tune
#SBATCH --cpus-per-task=2
#SBATCH --output=nlinkrl-tune-%A_%a.out
set -euo pipefail
if [ $# -lt 1 ]; then
  echo "usage: sbatch --array=1-N $0 OUT --links N --seeds A-B --trials T [tools/tune.py run options]" >&2
  exit 2
fi
# Slurm runs a copy of this script from its spool folder, so the repository is the submit dir.
TUNE="${NLINKRL_TUNE:-${SLURM_SUBMIT_DIR:-$PWD}/tools/tune.py}"
[ -f "$TUNE" ] || { echo "tune.sbatch: $TUNE not found: submit from the repository root or export NLINKRL_TUNE" >&2; exit 2; }
out="$1"
shift
nl=()
[ -n "${NLINKRL:-}" ] && nl=(--nlinkrl "$NLINKRL")
echo "tune.sbatch: task ${SLURM_ARRAY_TASK_ID:-0} of job ${SLURM_ARRAY_JOB_ID:-${SLURM_JOB_ID:-?}} on $(hostname -s)"
exec /usr/bin/python3 "$TUNE" run "$out" --jobs "${SLURM_CPUS_PER_TASK:-1}" "${nl[@]}" "$@"
