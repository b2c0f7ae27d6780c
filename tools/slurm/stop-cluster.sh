#!/usr/bin/env bash
# Stops the daemons tools/slurm/start-cluster.sh started, by the process ids it recorded in
# $DTHSIM_SLURM_STATE (default /run/dthsim-slurm): slurmd, slurmctld, then munged. Each gets
# SIGTERM and up to 10 s to exit, then SIGKILL. Processes it did not start are not touched.
set -uo pipefail

STATE=${DTHSIM_SLURM_STATE:-/run/dthsim-slurm}

stop() {
  local name=$1 f="$STATE/$1.pid" pid
  [ -f "$f" ] || { echo "stop-cluster: $name: no pid file ($f), nothing to stop"; return 0; }
  pid=$(cat "$f")
  if ! kill -0 "$pid" 2>/dev/null; then
    echo "stop-cluster: $name (pid $pid) not running"
    rm -f "$f"
    return 0
  fi
  kill -TERM "$pid"
  for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$pid" 2>/dev/null; then
    echo "stop-cluster: $name (pid $pid) ignored SIGTERM for 10 s, sending SIGKILL"
    kill -KILL "$pid" 2>/dev/null || true
  fi
  echo "stop-cluster: $name (pid $pid) stopped"
  rm -f "$f"
}

stop slurmd
stop slurmctld
stop munged
