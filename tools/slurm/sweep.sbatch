#!/usr/bin/env bash
# A sweep as a Slurm array job: task i of n runs shard i/n of the grid into OUT/shard-i.
#   sbatch --array=1-8 tools/slurm/sweep.sbatch SPEC.toml OUT
#   nlinkrl sweep merge OUT/shard-* --out OUT/merged     (after the array finished)
# A re-submitted array continues each shard where it stopped (finished rows are skipped).
#SBATCH --job-name=nlinkrl-sweep
#SBATCH --cpus-per-task=2
#SBATCH --output=nlinkrl-sweep-%A_%a.out
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --array=1-N $0 SPEC.toml OUT" >&2
  exit 2
fi
: "${SLURM_ARRAY_TASK_ID:?submit as an array job: sbatch --array=1-N}"
: "${SLURM_ARRAY_TASK_COUNT:?submit as an array job: sbatch --array=1-N}"
# The array must be 1..N so that task ids are the 1-based shard numbers.
if [ "${SLURM_ARRAY_TASK_MIN:-1}" -ne 1 ] || [ "${SLURM_ARRAY_TASK_MAX:-$SLURM_ARRAY_TASK_COUNT}" -ne "$SLURM_ARRAY_TASK_COUNT" ]; then
  echo "sweep.sbatch: use --array=1-N (got ${SLURM_ARRAY_TASK_MIN}-${SLURM_ARRAY_TASK_MAX})" >&2
  exit 2
fi
NLINKRL="${NLINKRL:-nlinkrl}"  # export NLINKRL=/path/to/build/nlinkrl if it is not on PATH
exec "$NLINKRL" sweep "$1" --out "$2/shard-$SLURM_ARRAY_TASK_ID" \
  --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" --jobs "${SLURM_CPUS_PER_TASK:-1}"
