#!/bin/bash
# The merge job of a sharded sweep: joins the N default part files <output>.part-K-of-N.csv
# into the spec's CSV and plots. `dthsim merge` checks every row against the spec and refuses
# (exit 2, naming the part) if a part is missing, truncated or altered.
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID tools/slurm/merge.sbatch SPEC N
#SBATCH --job-name=dthsim-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=out/slurm/%x-%j.out
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: sbatch --dependency=afterok:JOBID merge.sbatch SPEC N" >&2
  exit 2
fi
exec "${DTHSIM:-dthsim}" merge "$1" --shards "$2"
