#!/bin/bash
# Brings up (or down) a single-node Slurm cluster for tests, from Debian's packages.
#
#   bash .ci/slurm-up.sh DIR          # install if needed, start munged, slurmctld, slurmd in DIR
#   source DIR/env.sh                 # exports SLURM_CONF for sbatch/squeue/scontrol
#   bash .ci/slurm-up.sh --down DIR   # stop the daemons started in DIR
#
# Needs root (it runs the daemons as root) and, the first time, apt access:
#   apt-get install -y --no-install-recommends slurmctld slurmd slurm-client munge
# Everything else (munge key and socket, slurm.conf, state, spool, logs, pid files) lives under
# DIR, which must be fresh for each run (a reused state folder brings old jobs back).
# SLURM_PORT_BASE (default 6817) sets the controller port; the node daemon uses the next one,
# so parallel runs need different bases.
set -euo pipefail

if [ "${1:-}" = "--down" ]; then
    DIR=$(cd "$2" && pwd)
    if [ -f "$DIR/env.sh" ]; then
        # shellcheck disable=SC1091
        source "$DIR/env.sh"
        scontrol shutdown >/dev/null 2>&1 || true
    fi
    for f in slurmd.pid slurmctld.pid munged.pid; do
        if [ -f "$DIR/$f" ]; then
            pid=$(cat "$DIR/$f")
            for _ in $(seq 1 50); do
                kill -0 "$pid" 2>/dev/null || break
                kill "$pid" 2>/dev/null || true
                sleep 0.1
            done
        fi
    done
    exit 0
fi

DIR=${1:?usage: slurm-up.sh DIR | --down DIR}
mkdir -p "$DIR"
DIR=$(cd "$DIR" && pwd)

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null 2>&1 || true
    apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null
fi

PORT=${SLURM_PORT_BASE:-6817}
CPUS=$(nproc)
MEM_MB=$(awk '/MemAvailable/ {printf "%d", $2 / 1024 * 0.8}' /proc/meminfo)
mkdir -p "$DIR/munge-key" "$DIR/munge-run" "$DIR/state" "$DIR/spool" "$DIR/log"
chmod 700 "$DIR/munge-key"
chmod 755 "$DIR/munge-run"

# munge: a fresh key and a daemon on a private socket.
if [ ! -f "$DIR/munge-key/munge.key" ]; then
    if command -v mungekey >/dev/null; then
        mungekey -c -k "$DIR/munge-key/munge.key"
    else
        dd if=/dev/urandom bs=1 count=1024 of="$DIR/munge-key/munge.key" 2>/dev/null
    fi
    chmod 400 "$DIR/munge-key/munge.key"
fi
munged --key-file="$DIR/munge-key/munge.key" --socket="$DIR/munge-run/munge.socket.2" \
    --pid-file="$DIR/munged.pid" --log-file="$DIR/log/munged.log" --seed-file="$DIR/munge-key/munge.seed" \
    --force

cat > "$DIR/slurm.conf" <<CONF
ClusterName=gtabtest
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$DIR/munge-run/munge.socket.2
StateSaveLocation=$DIR/state
SlurmdSpoolDir=$DIR/spool
SlurmctldPidFile=$DIR/slurmctld.pid
SlurmdPidFile=$DIR/slurmd.pid
SlurmctldLogFile=$DIR/log/slurmctld.log
SlurmdLogFile=$DIR/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerParameters=batch_sched_delay=0
ReturnToService=2
MpiDefault=none
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF

echo "export SLURM_CONF=$DIR/slurm.conf" > "$DIR/env.sh"
export SLURM_CONF="$DIR/slurm.conf"
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF" -N localhost

for _ in $(seq 1 300); do
    state=$(sinfo -h -N -o %T 2>/dev/null | head -n1 || true)
    if [ "$state" = "idle" ]; then
        echo "slurm up in $DIR (SLURM_CONF=$SLURM_CONF)"
        exit 0
    fi
    sleep 0.1
done
echo "slurm did not become idle within 30 s; logs in $DIR/log" >&2
sinfo -N >&2 || true
tail -n 20 "$DIR/log/slurmctld.log" "$DIR/log/slurmd.log" >&2 || true
exit 1
