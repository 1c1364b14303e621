#!/usr/bin/env bash
# Stop the one-node cluster that start.sh started from STATE_DIR: cancel its jobs, stop slurmd,
# slurmctld and munged by their recorded PIDs, and put /etc/slurm back as it was.  Safe to run
# twice and after a half-finished start.  STATE_DIR itself is left for the caller to delete
# (pass --purge to remove it too).
#
#   bash tests/integration/slurm/stop.sh STATE_DIR [--purge]
set -uo pipefail

[ $# -ge 1 ] || { echo "usage: $0 STATE_DIR [--purge]" >&2; exit 2; }
S=$(cd "$1" 2>/dev/null && pwd -P) || { echo "stop.sh: no such directory $1" >&2; exit 0; }
PURGE=0
[ "${2:-}" = "--purge" ] && PURGE=1
ENV_FILE="$S/cluster.env"
if [ ! -f "$ENV_FILE" ]; then
    echo "stop.sh: nothing recorded in $S"
    exit 0
fi

get() { sed -n "s/^$1=//p" "$ENV_FILE" | tail -n 1; }
MUNGED_PID=$(get MUNGED_PID)
SLURMCTLD_PID=$(get SLURMCTLD_PID)
SLURMD_PID=$(get SLURMD_PID)
CONF=$(get CONF_WRITTEN)
CONF_BACKUP=$(get CONF_BACKUP)
ETC_DIR_CREATED=$(get ETC_DIR_CREATED)
MARKER="# written by mpsflow tests/integration/slurm/start.sh, state dir: $S"
status=0

alive() {  # alive PID NAME: the PID still runs the program we started
    [ -n "$1" ] && [ -r "/proc/$1/comm" ] && [ "$(cat "/proc/$1/comm" 2>/dev/null)" = "$2" ]
}

stop_pid() {  # stop_pid PID NAME
    local pid=$1 name=$2
    alive "$pid" "$name" || return 0
    kill -TERM "$pid" 2>/dev/null
    for _ in $(seq 1 50); do
        alive "$pid" "$name" || { echo "stop.sh: stopped $name ($pid)"; return 0; }
        sleep 0.2
    done
    echo "stop.sh: $name ($pid) ignored SIGTERM; SIGKILL" >&2
    kill -KILL "$pid" 2>/dev/null
    sleep 0.5
    alive "$pid" "$name" && { echo "stop.sh: $name ($pid) still alive" >&2; status=1; }
    return 0
}

# Cancel whatever is still queued or running, while slurmctld is up and our slurm.conf in place.
if alive "$SLURMCTLD_PID" slurmctld && [ -f "${CONF:-/nonexistent}" ] \
        && head -n 1 "$CONF" | grep -qxF "$MARKER"; then
    jobs=$(timeout -k 2 10 squeue -h -o '%i' 2>/dev/null | tr '\n' ' ')
    if [ -n "${jobs// /}" ]; then
        echo "stop.sh: cancelling jobs $jobs"
        # shellcheck disable=SC2086
        timeout -k 2 10 scancel $jobs 2>/dev/null
        for _ in $(seq 1 75); do
            [ -z "$(timeout -k 2 10 squeue -h -o '%i' 2>/dev/null)" ] && break
            sleep 0.2
        done
    fi
fi

stop_pid "$SLURMD_PID" slurmd
stop_pid "$SLURMCTLD_PID" slurmctld
stop_pid "$MUNGED_PID" munged

# Put /etc/slurm back, but only touch a slurm.conf that this state dir wrote.
if [ -n "${CONF:-}" ] && [ -f "$CONF" ]; then
    if head -n 1 "$CONF" | grep -qxF "$MARKER"; then
        if [ -n "$CONF_BACKUP" ] && [ -f "$CONF_BACKUP" ]; then
            cp -p "$CONF_BACKUP" "$CONF" && echo "stop.sh: restored $CONF"
        else
            rm -f "$CONF" && echo "stop.sh: removed $CONF"
        fi
    else
        echo "stop.sh: $CONF was replaced by someone else; left alone" >&2
    fi
fi
if [ "$ETC_DIR_CREATED" = "1" ] && [ -d /etc/slurm ]; then
    rmdir /etc/slurm 2>/dev/null && echo "stop.sh: removed /etc/slurm"
fi

mv "$ENV_FILE" "$ENV_FILE.stopped"
if [ "$PURGE" -eq 1 ]; then
    rm -rf "$S"
fi
exit $status
