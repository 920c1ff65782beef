#!/usr/bin/env bash
# Stop the cluster that tests/slurm/start.sh started in STATE_DIR.
#
#   tests/slurm/stop.sh STATE_DIR
#
# 1. cancels every job still known to that slurmctld (bounded wait),
# 2. sends TERM to slurmd, slurmctld, munged by the PIDs recorded in
#    STATE_DIR/pids/, then KILL after DRUM_SLURM_STOP_TIMEOUT seconds (10),
# 3. kills whatever is left of this cluster's jobs: processes whose
#    environment holds SLURM_CONF=STATE_DIR/slurm.conf *and* that are either
#    a slurmstepd (by /proc/PID/exe) or a job process (SLURM_JOB_ID set).
#    The shell that sourced env.sh has SLURM_CONF too, but neither of those.
# A recorded daemon PID is signalled only if that process still carries the
# marker DRUM_SLURM_DAEMON_OF=STATE_DIR that start.sh put in its environment,
# so a reused PID is never hit. Nothing is ever killed by name alone.
# Idempotent; leaves STATE_DIR (logs, outputs) in place.
set -uo pipefail

die() { echo "tests/slurm/stop.sh: $*" >&2; exit 1; }
if [ $# -ne 1 ] || [ -z "$1" ]; then die "usage: stop.sh STATE_DIR"; fi
[ -d "$1" ] || die "no such directory: $1"
state=$(cd "$1" && pwd -P)
conf=$state/slurm.conf
timeout=${DRUM_SLURM_STOP_TIMEOUT:-10}
marker="DRUM_SLURM_DAEMON_OF=$state"

env_has() { # pid, exact VAR=value line
    # An exited process (also a zombie) has an unreadable environ: not ours.
    { tr '\0' '\n' <"/proc/$1/environ"; } 2>/dev/null | grep -qxF "$2"
}
ours() { # pid: true if the process is alive and is one of our daemons
    env_has "$1" "$marker"
}
stray() { # pid: true if the process is a job step or job process of ours
    local exe env
    # slurmstepd overwrites the start of its environ block with its process
    # title, so the marker is lost there; SLURM_CONF (set by slurmd) survives.
    env=$({ tr '\0' '\n' <"/proc/$1/environ"; } 2>/dev/null) || return 1
    grep -qxF "SLURM_CONF=$conf" <<<"$env" || return 1
    exe=$(readlink "/proc/$1/exe" 2>/dev/null) || return 1
    case ${exe##*/} in slurmstepd*) return 0 ;; esac
    grep -q '^SLURM_JOB_ID=' <<<"$env"
}
recorded() { # name -> pid (empty if none)
    cat "$state/pids/$1.pid" 2>/dev/null || true
}
wait_gone() { # seconds, pids...
    local limit=$(( $(date +%s) + $1 )); shift
    local p left
    while :; do
        left=
        for p in "$@"; do ours "$p" && left="$left $p"; done
        [ -z "$left" ] && return 0
        [ "$(date +%s)" -ge "$limit" ] && { echo "$left"; return 1; }
        sleep 0.1
    done
}
stop_pids() { # what, pids...
    local what=$1; shift
    local p live=() left
    for p in "$@"; do ours "$p" && live+=("$p"); done
    [ ${#live[@]} -eq 0 ] && return 0
    kill -TERM "${live[@]}" 2>/dev/null
    if ! left=$(wait_gone "$timeout" "${live[@]}"); then
        echo "tests/slurm/stop.sh: $what did not exit on TERM within ${timeout}s; KILL$left" >&2
        # shellcheck disable=SC2086 # $left is a list of PIDs
        kill -KILL $left 2>/dev/null
        # shellcheck disable=SC2086
        wait_gone 5 $left >/dev/null
    fi
}

# 1. Cancel remaining jobs while the controller is still up.
ctld=$(recorded slurmctld)
if [ -n "$ctld" ] && ours "$ctld" && [ -f "$conf" ]; then
    export SLURM_CONF=$conf
    jobs=$(timeout 5 squeue -h -o %A 2>/dev/null | sort -u)
    if [ -n "$jobs" ]; then
        # shellcheck disable=SC2086
        timeout 5 scancel $jobs 2>/dev/null
        limit=$(( $(date +%s) + timeout ))
        while [ -n "$(timeout 5 squeue -h -t R,CG,S,CF -o %A 2>/dev/null)" ] &&
              [ "$(date +%s)" -lt "$limit" ]; do
            sleep 0.2
        done
    fi
fi

# 2. Daemons, compute side first.
for name in slurmd slurmctld munged; do
    pid=$(recorded "$name")
    [ -n "$pid" ] && stop_pids "$name" "$pid"
    rm -f "$state/pids/$name.pid"
done

# 3. Leftover job steps and job processes of this cluster.
strays=()
for d in /proc/[0-9]*; do
    p=${d#/proc/}
    [ "$p" = $$ ] && continue
    ours "$p" && strays+=("$p") && continue # e.g. slurmscriptd
    stray "$p" && strays+=("$p")
done
if [ ${#strays[@]} -gt 0 ]; then
    echo "tests/slurm/stop.sh: killing ${#strays[@]} leftover process(es) of this cluster: ${strays[*]}" >&2
    kill -TERM "${strays[@]}" 2>/dev/null
    limit=$(( $(date +%s) + 5 ))
    while [ "$(date +%s)" -lt "$limit" ]; do
        left=()
        for p in "${strays[@]}"; do [ -d "/proc/$p" ] && left+=("$p"); done
        [ ${#left[@]} -eq 0 ] && break
        sleep 0.1
    done
    for p in "${strays[@]}"; do
        { ours "$p" || stray "$p"; } && kill -KILL "$p" 2>/dev/null
    done
fi
exit 0
