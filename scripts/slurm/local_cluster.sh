#!/usr/bin/env bash
# A single-node Slurm cluster on this machine, for tests and for trying the array scripts:
# munged, slurmctld and slurmd in the foreground (no systemd needed), everything (config, keys,
# sockets, state, logs, PIDs) in one folder.
#
#   scripts/slurm/local_cluster.sh start DIR   # prints "export SLURM_CONF=DIR/slurm.conf"
#   scripts/slurm/local_cluster.sh stop DIR    # stops the three daemons by their PIDs
#
# Needs Debian's slurmctld, slurmd, slurm-client and munge. Runs as the current user (root in CI).
set -euo pipefail
cmd=${1:?usage: local_cluster.sh start|stop DIR}
dir=$(mkdir -p "${2:?usage: local_cluster.sh start|stop DIR}" && cd "$2" && pwd)

stop() {
  for d in slurmd slurmctld munged; do
    if [[ -f $dir/$d.pid ]]; then
      pid=$(cat "$dir/$d.pid")
      kill "$pid" 2>/dev/null || true
      for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      kill -9 "$pid" 2>/dev/null || true
      rm -f "$dir/$d.pid"
    fi
  done
}

if [[ $cmd == stop ]]; then
  stop
  exit 0
fi
[[ $cmd == start ]] || { echo "usage: local_cluster.sh start|stop DIR" >&2; exit 2; }
for tool in munged mungekey slurmctld slurmd sbatch sinfo; do
  command -v "$tool" >/dev/null || { echo "local_cluster: $tool not found (apt-get install slurmctld slurmd slurm-client munge)" >&2; exit 3; }
done

user=$(id -un)
host=$(hostname -s)
# Ports of our own, so a second cluster (or a real one) does not clash.
base=$((20000 + ($$ % 4000) * 2))
mkdir -p "$dir/munge" "$dir/state" "$dir/spool" "$dir/log"
chmod 0755 "$dir/munge"  # munged refuses a socket folder others can write, clients need to read it
rm -f "$dir/munge/key"
mungekey --create --keyfile="$dir/munge/key" >/dev/null
chmod 0600 "$dir/munge/key"

cat > "$dir/slurm.conf" <<EOF
ClusterName=stablegrasp-test
SlurmctldHost=$host(127.0.0.1)
SlurmUser=$user
SlurmdUser=$user
SlurmctldPort=$base
SlurmdPort=$((base + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/socket
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pidfile
SlurmdPidFile=$dir/slurmd.pidfile
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
MinJobAge=0
SchedulerParameters=batch_sched_delay=0
MpiDefault=none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=batch Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF

munged --foreground --force --key-file="$dir/munge/key" --socket="$dir/munge/socket" \
  --pid-file="$dir/munge/munged.pidfile" --log-file="$dir/log/munged.log" \
  --seed-file="$dir/munge/seed" >/dev/null 2>&1 &
echo $! > "$dir/munged.pid"
for _ in $(seq 50); do [[ -S $dir/munge/socket ]] && break; sleep 0.1; done
[[ -S $dir/munge/socket ]] || { echo "local_cluster: munged did not start (see $dir/log/munged.log)" >&2; stop; exit 1; }

export SLURM_CONF=$dir/slurm.conf
slurmctld -D -f "$dir/slurm.conf" >"$dir/log/slurmctld.out" 2>&1 &
echo $! > "$dir/slurmctld.pid"
slurmd -D -f "$dir/slurm.conf" -N "$host" >"$dir/log/slurmd.out" 2>&1 &
echo $! > "$dir/slurmd.pid"
# Up when the node is idle.
for _ in $(seq 100); do
  state=$(sinfo -h -N -o %t 2>/dev/null | head -1 || true)
  [[ $state == idle* ]] && break
  sleep 0.1
done
if [[ ${state:-} != idle* ]]; then
  echo "local_cluster: the node did not come up (state '${state:-none}'; logs in $dir/log)" >&2
  stop
  exit 1
fi
echo "export SLURM_CONF=$dir/slurm.conf"
