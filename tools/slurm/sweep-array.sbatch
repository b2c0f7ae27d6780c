#!/bin/bash
# One array task of a sharded `dthsim sweep`: task K of the array computes shard K/N into the
# default part file <output>.part-K-of-N.csv (README, "Resonance map and sweeps").
#
#   sbatch --array=1-N tools/slurm/sweep-array.sbatch SPEC N
#
# (tools/slurm/submit.sh does this and submits the merge job after it.) The dthsim binary is
# $DTHSIM (default: dthsim on PATH); its threads follow --cpus-per-task.
#SBATCH --job-name=dthsim-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=out/slurm/%x-%A_%a.out
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --array=1-N sweep-array.sbatch SPEC N" >&2
  exit 2
fi
spec=$1
shards=$2
: "${SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch --array=1-$shards}"
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
exec "${DTHSIM:-dthsim}" sweep "$spec" --shard "${SLURM_ARRAY_TASK_ID}/${shards}"
