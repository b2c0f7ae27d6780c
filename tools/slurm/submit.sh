#!/usr/bin/env bash
# Submits a sharded `dthsim sweep` as a Slurm job array and its merge job after it:
#
#   tools/slurm/submit.sh SPEC N [--array LIST] [--cpus-per-task C] [--time T] [--mem M] [--hold]
#   tools/slurm/submit.sh --plan PLAN N [same options]
#
# With --plan: the array `plan-array.sbatch PLAN N` (task K: `dthsim plan PLAN --shard K/N`) and
# a merge job `dthsim plan-merge PLAN --shards N` after it (afterok), which checks every part
# against the plan and names missing shards.
#
# - the array `sweep-array.sbatch SPEC N` with --array=LIST (default 1-N): task K computes
#   shard K/N; give --array 3 (or 2,5) to recompute only those shards after a failure;
# - `merge.sbatch SPEC N` with --dependency=afterok:<array job>: it runs only if every task of
#   the array succeeded, and then merges all N part files.
#
# Prints "ARRAY_JOB_ID MERGE_JOB_ID" on the last line. First size the array with
#   dthsim sweep SPEC --estimate --shards N
# The binary is $DTHSIM (default dthsim on PATH); logs go to out/slurm/.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage() {
  echo "usage: $0 SPEC N [--array LIST] [--cpus-per-task C] [--time T] [--mem M] [--hold]" >&2
  exit 2
}
kind=sweep
if [ "${1:-}" = --plan ]; then kind=plan; shift; fi
[ $# -ge 2 ] || usage
spec=$1
shards=$2
shift 2
case "$shards" in '' | *[!0-9]* | 0*) echo "$0: N = '$shards': must be an integer >= 1" >&2; exit 2 ;; esac
[ -f "$spec" ] || { echo "$0: SPEC = '$spec': no such file" >&2; exit 2; }
array="1-$shards"
opts=()
while [ $# -gt 0 ]; do
  case "$1" in
    --array) array=${2:?--array needs a value}; shift 2 ;;
    --cpus-per-task | --time | --mem) opts+=("$1=${2:?$1 needs a value}"); shift 2 ;;
    --hold) opts+=(--hold); shift ;;
    *) usage ;;
  esac
done
mkdir -p out/slurm
if [ "$kind" = plan ]; then
  array_id=$(sbatch --parsable --array="$array" "${opts[@]}" "$here/plan-array.sbatch" "$spec" "$shards")
  array_id=${array_id%%;*}
  merge_id=$(sbatch --parsable --dependency=afterok:"$array_id" --job-name=dthsim-plan-merge \
    --output=out/slurm/%x-%j.out --wrap="exec \"${DTHSIM:-dthsim}\" plan-merge \"$spec\" --shards $shards")
else
  array_id=$(sbatch --parsable --array="$array" "${opts[@]}" "$here/sweep-array.sbatch" "$spec" "$shards")
  array_id=${array_id%%;*}
  merge_id=$(sbatch --parsable --dependency=afterok:"$array_id" "$here/merge.sbatch" "$spec" "$shards")
fi
merge_id=${merge_id%%;*}
echo "submitted: array job $array_id (--array=$array of $shards shards of $spec), merge job $merge_id (afterok)"
echo "$array_id $merge_id"
