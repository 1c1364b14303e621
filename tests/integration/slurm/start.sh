#!/usr/bin/env bash
# Start a one-node SLURM cluster on localhost for testing: munged, slurmctld and slurmd, each in
# the background with its PID recorded.  Everything lives in STATE_DIR except the one file SLURM
# insists on: /etc/slurm/slurm.conf (the executor plugin's job step drops SLURM_CONF, so the
# nested srun only finds the default path).  An existing /etc/slurm/slurm.conf is backed up into
# STATE_DIR and put back by stop.sh.
#
#   bash tests/integration/slurm/start.sh STATE_DIR     # prints the cluster's state file
#   bash tests/integration/slurm/stop.sh  STATE_DIR
#
# Environment: SLURMCTLD_PORT (6817), SLURMD_PORT (6818), MIN_JOB_AGE (300 s, keep it >= 3x the
# plugin's --slurm-init-seconds-before-status-checks or the plugin falls back to sacct).
set -euo pipefail

usage() { echo "usage: $0 STATE_DIR" >&2; exit 2; }
[ $# -eq 1 ] || usage
[ "$(id -u)" -eq 0 ] || { echo "start.sh: needs root" >&2; exit 2; }
for exe in munged mungekey munge unmunge slurmctld slurmd sinfo scontrol; do
    command -v "$exe" >/dev/null 2>&1 || { echo "start.sh: $exe not found; run install.sh" >&2; exit 2; }
done

HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$1"
S=$(cd "$1" && pwd -P)
chmod 700 "$S"
ENV_FILE="$S/cluster.env"
if [ -e "$ENV_FILE" ]; then
    echo "start.sh: $ENV_FILE exists: a cluster was already started from $S (stop.sh it first)" >&2
    exit 1
fi

ETC_DIR=/etc/slurm
CONF="$ETC_DIR/slurm.conf"
MARKER="# written by mpsflow tests/integration/slurm/start.sh, state dir: $S"
CTLD_PORT=${SLURMCTLD_PORT:-6817}
D_PORT=${SLURMD_PORT:-6818}
MIN_JOB_AGE=${MIN_JOB_AGE:-300}

port_busy() { (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null; }
for p in "$CTLD_PORT" "$D_PORT"; do
    if port_busy "$p"; then
        echo "start.sh: port $p on 127.0.0.1 is in use (another slurmctld/slurmd?)" >&2
        if [ -f "$CONF" ] && head -n 1 "$CONF" | grep -q '^# written by mpsflow'; then
            echo "start.sh: $CONF is from an earlier run: $(head -n 1 "$CONF")" >&2
        fi
        exit 1
    fi
done

record() { echo "$1=$2" >>"$ENV_FILE"; }
: >"$ENV_FILE"
record STATE_DIR "$S"

# On any failure from here on, undo what was done.
started_ok=0
cleanup_on_fail() {
    if [ "$started_ok" -ne 1 ]; then
        echo "start.sh: start failed; logs in $S; cleaning up" >&2
        for f in "$S"/munge/munged.log "$S"/slurm/slurmctld.log "$S"/slurm/slurmd.log; do
            [ -f "$f" ] && { echo "--- tail $f" >&2; tail -n 20 "$f" >&2; }
        done
        bash "$HERE/stop.sh" "$S" >&2 || true
    fi
}
trap cleanup_on_fail EXIT

# ---- node resources, as slurmd itself sees them ---------------------------------------------
NODE=$(hostname -s)
NODECONF=$(slurmd -C | head -n 1)
field() { echo "$NODECONF" | tr ' ' '\n' | sed -n "s/^$1=//p"; }
CPUS=$(field CPUs); BOARDS=$(field Boards); SOCKETS=$(field SocketsPerBoard)
CORES=$(field CoresPerSocket); THREADS=$(field ThreadsPerCore); MEM=$(field RealMemory)
record NODE_NAME "$NODE"
record NODE_CPUS "$CPUS"
record NODE_MEM_MB "$MEM"

# ---- munge: own key and socket inside STATE_DIR ---------------------------------------------
M="$S/munge"
mkdir -p "$M"; chmod 700 "$M"
mungekey --create --force --keyfile="$M/munge.key"
chmod 600 "$M/munge.key"
SOCK="$M/munge.socket"
setsid munged --foreground --force --key-file="$M/munge.key" --socket="$SOCK" \
    --pid-file="$M/munged.pid" --log-file="$M/munged.log" --seed-file="$M/munged.seed" \
    </dev/null >>"$M/munged.out" 2>&1 &
record MUNGED_PID $!
record MUNGE_SOCKET "$SOCK"
for _ in $(seq 1 50); do
    if munge -n -S "$SOCK" 2>/dev/null | unmunge -S "$SOCK" >/dev/null 2>&1; then break; fi
    sleep 0.1
done
munge -n -S "$SOCK" | unmunge -S "$SOCK" >/dev/null

# ---- slurm.conf at the only place the nested srun looks -------------------------------------
SL="$S/slurm"
mkdir -p "$SL/state" "$SL/spool"
if [ ! -d "$ETC_DIR" ]; then
    mkdir -p "$ETC_DIR"
    record ETC_DIR_CREATED 1
else
    record ETC_DIR_CREATED 0
fi
if [ -e "$CONF" ]; then
    mkdir -p "$S/backup"
    cp -p "$CONF" "$S/backup/slurm.conf"
    record CONF_BACKUP "$S/backup/slurm.conf"
else
    record CONF_BACKUP ""
fi
cat >"$SL/slurm.conf" <<CONF
$MARKER
# One-node test cluster on localhost; no slurmdbd, no accounting, no cgroups.
ClusterName=mpsflowtest
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$D_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$SOCK
StateSaveLocation=$SL/state
SlurmdSpoolDir=$SL/spool
SlurmctldPidFile=$SL/slurmctld.pid
SlurmdPidFile=$SL/slurmd.pid
SlurmctldLogFile=$SL/slurmctld.log
SlurmdLogFile=$SL/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MinJobAge=$MIN_JOB_AGE
KillWait=5
InactiveLimit=0
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$NODE CPUs=$CPUS Boards=$BOARDS SocketsPerBoard=$SOCKETS CoresPerSocket=$CORES ThreadsPerCore=$THREADS RealMemory=$MEM State=UNKNOWN
PartitionName=debug Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
CONF
cp "$SL/slurm.conf" "$CONF"
chmod 644 "$CONF"
record CONF_WRITTEN "$CONF"

# ---- daemons --------------------------------------------------------------------------------
setsid slurmctld -D -c </dev/null >>"$SL/slurmctld.out" 2>&1 &
record SLURMCTLD_PID $!
for _ in $(seq 1 100); do
    scontrol ping 2>/dev/null | grep -q 'is UP' && break
    sleep 0.2
done
scontrol ping | grep -q 'is UP'

setsid slurmd -D -N "$NODE" </dev/null >>"$SL/slurmd.out" 2>&1 &
record SLURMD_PID $!
state=""
for _ in $(seq 1 150); do
    state=$(sinfo -h -N -n "$NODE" -o '%t' 2>/dev/null | head -n 1)
    [ "$state" = "idle" ] && break
    sleep 0.2
done
if [ "$state" != "idle" ]; then
    echo "start.sh: node $NODE is '$state', not idle" >&2
    exit 1
fi

started_ok=1
echo "$ENV_FILE"
