#!/bin/bash
# One array task of a sharded `dthsim plan`: task K computes shard K/N of the plan's lengths
# into plan.part-K-of-N.csv in the plan's output folder (README, "Planning a hole").
#
#   sbatch --array=1-N tools/slurm/plan-array.sbatch PLAN N
#
# (tools/slurm/submit.sh --plan does this and submits `dthsim plan-merge PLAN --shards N` after
# it.) The dthsim binary is $DTHSIM (default: dthsim on PATH); threads follow --cpus-per-task.
#SBATCH --job-name=dthsim-plan
#SBATCH --cpus-per-task=1
#SBATCH --output=out/slurm/%x-%A_%a.out
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --array=1-N plan-array.sbatch PLAN N" >&2
  exit 2
fi
plan=$1
shards=$2
: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=1-$shards}"
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
exec "${DTHSIM:-dthsim}" plan "$plan" --shard "${SLURM_ARRAY_TASK_ID}/${shards}"
