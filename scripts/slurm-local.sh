#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for the tests of `dynid sweep run --backend slurm`
# (and for trying a spec before taking it to a real cluster): Debian's munge and slurm-wlm
# packages, a fresh munge key, slurm.conf and all state in one folder, the daemons on loopback.
#
#   scripts/slurm-local.sh start DIR   # start munged, slurmctld and slurmd; wait until the node is idle
#   scripts/slurm-local.sh stop DIR    # stop them (the folder is kept)
#   scripts/slurm-local.sh status DIR  # sinfo, or exit 1 when the cluster does not answer
#
# After start, `source DIR/env.sh` (or export SLURM_CONF=DIR/slurm.conf) and use sbatch, squeue
# and dynid sweep as on any cluster. Ports: the first free pair from 16817 up (override with
# DYNID_SLURM_PORT). Needs no root, no systemd, no cgroups (proctrack/linuxproc, task/none).
set -euo pipefail

usage() { echo "usage: scripts/slurm-local.sh start|stop|status DIR" >&2; exit 2; }
(( $# == 2 )) || usage
cmd=$1
mkdir -p "$2"
dir=$(cd "$2" && pwd)
conf=$dir/slurm.conf

port_in_use() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }

stop_cluster() {
  local slurm=() munge=() pid
  for pidfile in "$dir/slurmd.pid" "$dir/slurmctld.pid"; do
    [[ -f $pidfile ]] && pid=$(cat "$pidfile" 2>/dev/null) && [[ -n $pid ]] && slurm+=("$pid")
  done
  [[ -f $dir/munge/munged.pid ]] && pid=$(cat "$dir/munge/munged.pid" 2>/dev/null) &&
    [[ -n $pid ]] && munge+=("$pid")
  if [[ -f $conf ]]; then
    SLURM_CONF=$conf scontrol shutdown >/dev/null 2>&1 || true
  fi
  alive() { for p in "$@"; do kill -0 "$p" 2>/dev/null && return 0; done; return 1; }
  for _ in $(seq 50); do alive "${slurm[@]}" || break; sleep 0.1; done
  # Daemons that did not take the shutdown, and munged, get TERM, then KILL.
  for p in "${slurm[@]}" "${munge[@]}"; do kill "$p" 2>/dev/null || true; done
  for _ in $(seq 30); do alive "${slurm[@]}" "${munge[@]}" || break; sleep 0.1; done
  for p in "${slurm[@]}" "${munge[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  rm -f "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"
}

case $cmd in
  stop)
    stop_cluster
    echo "slurm-local: stopped ($dir)"
    exit 0
    ;;
  status)
    SLURM_CONF=$conf sinfo
    exit $?
    ;;
  start) ;;
  *) usage ;;
esac

for tool in munged mungekey slurmctld slurmd sinfo sbatch squeue scontrol; do
  command -v "$tool" >/dev/null 2>&1 || {
    echo "slurm-local: '$tool' not found: run scripts/install-deps.sh (packages munge, slurm-wlm)" >&2
    exit 1
  }
done
stop_cluster  # a cluster left over from an earlier run of this folder
rm -rf "$dir/state" "$dir/spool" "$dir/log" "$dir/munge"
mkdir -p "$dir/state" "$dir/spool" "$dir/log" "$dir/munge"
chmod 700 "$dir/munge"

# munge: a key of our own and a socket in the folder (no /etc/munge, no /run/munge).
mungekey --create --keyfile="$dir/munge/munge.key" --bits=1024 >/dev/null 2>&1 ||
  { dd if=/dev/urandom of="$dir/munge/munge.key" bs=128 count=1 status=none; }
chmod 600 "$dir/munge/munge.key"
socket=$dir/munge/munge.socket
munged --force --socket="$socket" --key-file="$dir/munge/munge.key" \
  --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" \
  --seed-file="$dir/munge/munged.seed"
for _ in $(seq 50); do [[ -S $socket ]] && break; sleep 0.1; done
[[ -S $socket ]] || { echo "slurm-local: munged did not start (see $dir/munge/munged.log)" >&2; exit 1; }

port=${DYNID_SLURM_PORT:-16817}
while port_in_use "$port" || port_in_use $((port + 1)); do port=$((port + 2)); done
user=$(id -un)
cpus=$(nproc)
mem_mb=$(awk '/MemTotal/ {printf "%d", $2 / 1024 * 0.9}' /proc/meminfo)
cat > "$conf" <<EOF
# Written by scripts/slurm-local.sh: a one-node cluster on this machine.
ClusterName=dynid-local
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=$user
SlurmdUser=$user
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
MinJobAge=3600
NodeName=dynid-local NodeHostname=$(hostname) NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -f "$conf"
slurmd -f "$conf" -N dynid-local
echo "export SLURM_CONF=$conf" > "$dir/env.sh"
for _ in $(seq 100); do
  state=$(SLURM_CONF=$conf sinfo -h -n dynid-local -o %t 2>/dev/null || true)
  [[ $state == idle* ]] && { echo "slurm-local: cluster up ($dir, port $port, $cpus CPUs): source $dir/env.sh"; exit 0; }
  sleep 0.2
done
echo "slurm-local: the node did not become idle (state '${state:-none}'); logs in $dir/log" >&2
stop_cluster
exit 1
