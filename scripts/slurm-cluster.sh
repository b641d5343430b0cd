#!/usr/bin/env bash
# A real single-node SLURM cluster in a scratch directory, for testing the grid's SLURM executor.
#
#   scripts/slurm-cluster.sh start DIR [CPUS]   install SLURM if missing (Debian, root), write
#                                             DIR/slurm.conf, start slurmctld and slurmd, wait
#                                             until the node is idle; prints `export SLURM_CONF=...`
#   scripts/slurm-cluster.sh stop DIR           stop exactly the daemons `start` recorded in DIR
#
# The node advertises CPUS CPUs (default 4, more than the machine may have, so a small array runs
# in one wave). No munge (auth/none), no accounting database, no cgroups: what works in a
# container without systemd. SLURM's ports are fixed (6817/6818), so one cluster at a time per
# machine: `start` refuses when a slurmctld is already listening.
set -euo pipefail

cmd=${1:?usage: slurm-cluster.sh start|stop DIR [CPUS]}
dir=${2:?usage: slurm-cluster.sh start|stop DIR [CPUS]}
cpus=${3:-4}

alive() { # a PID that is running and not a zombie
  [[ -r /proc/$1/stat ]] && [[ $(awk '{print $3}' "/proc/$1/stat" 2>/dev/null) != Z ]]
}

stop() {
  local pid
  for f in "$dir"/slurmd.pid "$dir"/slurmctld.pid; do
    [[ -f $f ]] || continue
    pid=$(cat "$f")
    if alive "$pid"; then
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 100); do alive "$pid" || break; sleep 0.1; done
      alive "$pid" && kill -9 "$pid" 2>/dev/null || true
    fi
    rm -f "$f"
  done
}

case $cmd in
stop)
  stop
  exit 0
  ;;
start) ;;
*)
  echo "unknown command $cmd: start or stop" >&2
  exit 2
  ;;
esac

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null; then
  if [[ $(id -u) -ne 0 ]] || ! command -v apt-get >/dev/null; then
    echo "SLURM is not installed and this is not a root Debian machine: install slurmctld, slurmd and slurm-client" >&2
    exit 1
  fi
  # The packages' postinst cannot start services without an init system; that is harmless.
  if ! apt-get install -y --no-install-recommends slurmctld slurmd slurm-client >"$dir.apt.log" 2>&1; then
    apt-get update >>"$dir.apt.log" 2>&1
    apt-get install -y --no-install-recommends slurmctld slurmd slurm-client >>"$dir.apt.log" 2>&1
  fi
fi
if (exec 3<>/dev/tcp/127.0.0.1/6817) 2>/dev/null; then
  echo "a slurmctld already listens on port 6817: stop that cluster first (this script never reuses one)" >&2
  exit 1
fi

mkdir -p "$dir"/state "$dir"/spool "$dir"/log
dir=$(cd "$dir" && pwd)
host=$(hostname -s)
cat >"$dir/slurm.conf" <<EOF
ClusterName=tptf-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
AuthType=auth/none
CredType=cred/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/filetxt
JobCompLoc=$dir/log/jobcomp.txt
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MailProg=/bin/true
MpiDefault=none
ReturnToService=2
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
SlurmdParameters=config_overrides
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$dir/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 300); do
  if [[ -f $dir/slurmctld.pid && -f $dir/slurmd.pid ]] && sinfo -h -o %t 2>/dev/null | grep -qx idle; then
    echo "export SLURM_CONF=$SLURM_CONF"
    exit 0
  fi
  sleep 0.1
done
echo "the cluster in $dir did not come up: see $dir/log/" >&2
stop
exit 1
