#!/usr/bin/env bash
# Starts a single-node Slurm cluster from scratch on Debian (run as root): installs slurm-wlm
# and munge if missing, creates the munge key, writes a minimal /etc/slurm/slurm.conf for this
# machine, starts munged (as the munge user), slurmctld and slurmd, and waits until the node is
# idle. The daemons' process ids are written to $DTHSIM_SLURM_STATE (default
# /run/dthsim-slurm); tools/slurm/stop-cluster.sh stops exactly those processes.
#
#   tools/slurm/start-cluster.sh            # then: sinfo; tools/slurm/submit.sh ...; stop-cluster.sh
#
# Idempotent: daemons already started by this script are left running. An existing
# /etc/slurm/slurm.conf not written by this script is refused (not overwritten).
set -euo pipefail

STATE=${DTHSIM_SLURM_STATE:-/run/dthsim-slurm}
CONF=/etc/slurm/slurm.conf
MARK="# written by dthsim tools/slurm/start-cluster.sh"
WAIT_S=${DTHSIM_SLURM_WAIT_S:-60}

log() { echo "start-cluster: $*"; }
die() { echo "start-cluster: error: $*" >&2; exit 1; }
alive() { [ -n "${1:-}" ] && kill -0 "$1" 2>/dev/null; }
pid_of() { [ -f "$STATE/$1.pid" ] && cat "$STATE/$1.pid" || true; }

[ "$(id -u)" = 0 ] || die "must run as root (it installs packages and starts daemons)"
mkdir -p "$STATE"

# 1. Packages (apt-get update once, only when something is missing).
if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null \
  || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
  log "installing slurm-wlm and munge"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
fi

# 2. Munge key: owner munge, mode 400.
install -d -o munge -g munge -m 0700 /etc/munge /var/lib/munge /var/log/munge
install -d -o munge -g munge -m 0755 /run/munge
if [ ! -s /etc/munge/munge.key ]; then
  log "creating /etc/munge/munge.key"
  dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key

# 3. munged as the munge user.
if alive "$(pid_of munged)"; then
  log "munged already running (pid $(pid_of munged))"
else
  rm -f /run/munge/munged.pid
  runuser -u munge -- /usr/sbin/munged
  for _ in $(seq 50); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
  [ -s /run/munge/munged.pid ] || die "munged did not start (see /var/log/munge/munged.log)"
  cp /run/munge/munged.pid "$STATE/munged.pid"
  log "munged started (pid $(pid_of munged))"
fi
munge -n | unmunge >/dev/null || die "munge credential round trip failed"

# 4. slurm.conf for this machine: its CPUs, and its memory less 10 % for the system; a job
#    without --mem gets its CPUs' share of it (DefMemPerCPU), so one-CPU tasks run side by side.
host=$(hostname -s)
cpus=$(nproc --all)
mem_mib=$(( $(awk '/^MemTotal:/ {print $2}' /proc/meminfo) / 1024 ))
real_mem=$(( mem_mib * 9 / 10 ))
if [ -f "$CONF" ] && ! head -n 1 "$CONF" | grep -qF "$MARK"; then
  die "$CONF exists and was not written by this script; not overwriting it"
fi
install -d /etc/slurm /var/spool/slurmctld /var/spool/slurmd /var/log/slurm
cat >"$CONF" <<CONF
$MARK
ClusterName=dthsim
SlurmctldHost=$host
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
DefMemPerCPU=$(( real_mem / cpus ))
SlurmUser=root
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SlurmctldPidFile=$STATE/slurmctld.pid
SlurmdPidFile=$STATE/slurmd.pid
SlurmctldLogFile=/var/log/slurm/slurmctld.log
SlurmdLogFile=/var/log/slurm/slurmd.log
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1
MinJobAge=600
NodeName=$host CPUs=$cpus RealMemory=$real_mem State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
log "wrote $CONF (node $host, CPUs=$cpus, RealMemory=$real_mem MiB of $mem_mib)"

# 5. slurmctld and slurmd (each daemonises and writes its pid file into $STATE).
if alive "$(pid_of slurmctld)"; then
  log "slurmctld already running (pid $(pid_of slurmctld))"
else
  slurmctld -c   # -c: a clean start, no state from an earlier cluster
  for _ in $(seq 100); do alive "$(pid_of slurmctld)" && break; sleep 0.1; done
  alive "$(pid_of slurmctld)" || die "slurmctld did not start (see /var/log/slurm/slurmctld.log)"
  log "slurmctld started (pid $(pid_of slurmctld))"
fi
if alive "$(pid_of slurmd)"; then
  log "slurmd already running (pid $(pid_of slurmd))"
else
  slurmd
  for _ in $(seq 100); do alive "$(pid_of slurmd)" && break; sleep 0.1; done
  alive "$(pid_of slurmd)" || die "slurmd did not start (see /var/log/slurm/slurmd.log)"
  log "slurmd started (pid $(pid_of slurmd))"
fi

# 6. Wait (bounded) for the node to be idle.
deadline=$(( $(date +%s) + WAIT_S ))
while :; do
  st=$(sinfo -h -n "$host" -o %T 2>/dev/null | head -n 1 || true)
  case "$st" in idle*|mixed*|allocated*) break ;; esac
  [ "$(date +%s)" -lt "$deadline" ] || die "node $host not idle after ${WAIT_S} s (state: ${st:-unknown})"
  sleep 0.5
done
log "node $host is $st"
sinfo
