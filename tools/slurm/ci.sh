#!/usr/bin/env bash
# CI for issue 20: the README's Slurm job array run for real on a single-node cluster.
#
#   tools/slurm/ci.sh [DTHSIM_BINARY]     (as root; default target/release/dthsim)
#
# 1. starts the cluster (tools/slurm/start-cluster.sh; stopped again on exit by the trap);
# 2. computes the unsharded references: the README's length map (length-map.toml, 19,001
#    cases) and the time-domain sweep (time-domain.toml, 4 cases of 0.2 s);
# 3. submits both as job arrays (8 and 2 shards) with their dependent merge jobs
#    (tools/slurm/submit.sh), waits (bounded) and checks both merged CSVs are byte-identical
#    to the references;
# 4. failure handling: submits the time-domain sweep in 4 shards held, releases tasks 1, 2, 4,
#    cancels task 3 (scancel JOBID_3), shows the afterok merge job can never run, runs the merge
#    job anyway (afterany) and checks it fails naming the missing part 3, resubmits index 3
#    alone (submit.sh --array 3) and checks its merge job gives the identical CSV;
# 5. a sharded plan (6 rod counts): `submit.sh --plan` (plan-array.sbatch, 3 tasks) and its
#    plan-merge job; the merged plan.csv is byte-identical to the unsharded plan.
#
# The time-domain reference runs with one thread, like the array tasks (--cpus-per-task=1):
# time-domain cases are bit-identical at equal thread counts only (issue 15 item 10); the
# analytic map is bit-identical for any thread count, so its reference uses them all.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=tools/slurm
export DTHSIM=$(realpath "${1:-target/release/dthsim}")
[ -x "$DTHSIM" ] || { echo "ci.sh: $DTHSIM is not an executable dthsim" >&2; exit 2; }
TIMEOUT_S=${DTHSIM_CI_TIMEOUT_S:-150}
t_start=$(date +%s)
work=out/ci-slurm
rm -rf "$work" out/slurm
mkdir -p "$work"

trap '"$here/stop-cluster.sh"' EXIT
"$here/start-cluster.sh"

# state of every task of a job: one JobState per line
states() { scontrol -o show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2; }
# waits (bounded) until no task of the job is pending or running; prints the final states
wait_job() {
  local id=$1 deadline=$(( $(date +%s) + TIMEOUT_S )) s
  while :; do
    s=$(states "$id")
    if [ -n "$s" ] && ! grep -qE 'PENDING|RUNNING|CONFIGURING|COMPLETING' <<<"$s"; then
      echo "job $id: $(sort <<<"$s" | uniq -c | tr -s ' \n' ' ')"
      return 0
    fi
    if [ "$(date +%s)" -ge "$deadline" ]; then
      echo "ci.sh: job $id not finished after $TIMEOUT_S s:" >&2
      scontrol -o show job "$id" >&2 || true
      return 1
    fi
    sleep 1
  done
}
expect_completed() {
  local s
  s=$(states "$1")
  if grep -qv '^COMPLETED$' <<<"$s"; then
    echo "ci.sh: job $1 did not complete:" >&2
    scontrol -o show job "$1" >&2
    cat out/slurm/*"$1"* >&2 2>/dev/null || true
    exit 1
  fi
}
# submit.sh's summary line to stderr, "ARRAY MERGE" to stdout
submit() {
  "$here/submit.sh" "$@" >"$work/submit.log"
  head -n 1 "$work/submit.log" >&2
  tail -n 1 "$work/submit.log"
}

map=scenarios/sweeps/length-map.toml
td=scenarios/sweeps/time-domain.toml
map_csv=out/sweeps/length-map.csv
td_csv=out/sweeps/time-domain.csv

echo "== unsharded references (the analytic map on every thread: bit-identical for any count; time domain on one)"
"$DTHSIM" sweep "$map" | head -n 1
mv "$map_csv" "$work/length-map.ref.csv"
RAYON_NUM_THREADS=1 "$DTHSIM" sweep "$td" | head -n 1
mv "$td_csv" "$work/time-domain.ref.csv"
rm -f out/sweeps/*.part-*-of-*.csv

echo "== estimate (one thread per task), then the README's job array (8 shards) and a sharded time-domain sweep (2), merged after afterok"
RAYON_NUM_THREADS=1 "$DTHSIM" sweep "$map" --estimate --shards 8
RAYON_NUM_THREADS=1 "$DTHSIM" sweep "$td" --estimate --shards 2
read -r map_array map_merge < <(submit "$map" 8 --cpus-per-task 1)
read -r td_array td_merge < <(submit "$td" 2 --cpus-per-task 1)
for j in "$map_array" "$map_merge" "$td_array" "$td_merge"; do wait_job "$j"; expect_completed "$j"; done
echo "measured by the array tasks:"
grep -h '^sweep ' out/slurm/dthsim-sweep-"$map_array"_*.out out/slurm/dthsim-sweep-"$td_array"_*.out
cat out/slurm/dthsim-merge-"$map_merge".out out/slurm/dthsim-merge-"$td_merge".out
cmp "$map_csv" "$work/length-map.ref.csv"
cmp "$td_csv" "$work/time-domain.ref.csv"
echo "merged CSVs byte-identical to the unsharded runs: $map_csv ($(wc -l <"$map_csv") lines), $td_csv"

echo "== one array task cancelled: merge refuses naming the part; that index resubmitted alone"
rm -f "$td_csv" out/sweeps/time-domain.csv.part-*
read -r held_array held_merge < <(submit "$td" 4 --cpus-per-task 1 --hold)
scontrol release "${held_array}_1,${held_array}_2,${held_array}_4"
scancel "${held_array}_3"
wait_job "$held_array"
[ "$(scontrol -o show job "${held_array}_3" | grep -o 'JobState=[A-Z]*')" = JobState=CANCELLED ]
# the afterok merge job can never start now
for _ in $(seq 20); do
  reason=$(squeue -h -j "$held_merge" -o %r 2>/dev/null || true)
  [ "$reason" = DependencyNeverSatisfied ] && break
  sleep 0.5
done
echo "merge job $held_merge after the cancelled task: ${reason:-?} (expected DependencyNeverSatisfied)"
[ "$reason" = DependencyNeverSatisfied ]
scancel "$held_merge"
# the merge job run anyway (afterany) fails, naming the missing part
forced=$(sbatch --parsable --dependency=afterany:"$held_array" "$here/merge.sbatch" "$td" 4)
wait_job "$forced"
[ "$(states "$forced")" = FAILED ]
cat out/slurm/dthsim-merge-"$forced".out
grep -q 'time-domain.csv.part-3-of-4.csv' out/slurm/dthsim-merge-"$forced".out
grep -q 'shard 3/4' out/slurm/dthsim-merge-"$forced".out
[ ! -e "$td_csv" ] || { echo "ci.sh: a refused merge wrote $td_csv" >&2; exit 1; }
# resubmit only index 3; its merge job (afterok) completes the sweep
read -r re_array re_merge < <(submit "$td" 4 --cpus-per-task 1 --array 3)
for j in "$re_array" "$re_merge"; do wait_job "$j"; expect_completed "$j"; done
cat out/slurm/dthsim-merge-"$re_merge".out
cmp "$td_csv" "$work/time-domain.ref.csv"
echo "after resubmitting index 3 alone: merged CSV byte-identical to the unsharded run"
echo "== a sharded plan (dthsim plan --shard K/3 as a job array, then plan-merge after afterok)"
plan_dir=$(realpath "$work")/plan
mkdir -p "$plan_dir"
sed -e 's/^counts = \[1, 33\]/counts = [1, 6]/' -e 's/^f0_step_hz = 0.25/f0_step_hz = 6.0/' \
  -e "s|^scenario = \"../string-with-hammer.toml\"|scenario = \"$(realpath scenarios/string-with-hammer.toml)\"|" \
  -e "s|^output_dir = .*|output_dir = \"$plan_dir/parts\"|" \
  scenarios/plans/paper-pipe-6m-rods.toml >"$plan_dir/plan.toml"
RAYON_NUM_THREADS=1 "$DTHSIM" plan "$plan_dir/plan.toml" --out "$plan_dir/ref" >/dev/null
read -r p_array p_merge < <(submit --plan "$plan_dir/plan.toml" 3 --cpus-per-task 1)
for j in "$p_array" "$p_merge"; do wait_job "$j"; expect_completed "$j"; done
cat out/slurm/dthsim-plan-merge-"$p_merge".out
cmp "$plan_dir/parts/plan.csv" "$plan_dir/ref/plan.csv"
echo "plan: merged CSV of 3 array tasks byte-identical to the unsharded plan"
echo "== Slurm CI passed in $(( $(date +%s) - t_start )) s"
