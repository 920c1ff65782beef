#!/usr/bin/env bash
# Start a private single-node Slurm cluster on loopback.
#
#   tests/slurm/start.sh [STATE_DIR]
#
# STATE_DIR (default: a fresh `mktemp -d`) receives everything: slurm.conf,
# the munge key and socket, the daemons' logs, spool and state directories,
# job-completion log, and one PID file per daemon under STATE_DIR/pids/.
# Needs root, no systemd, no cgroups. On success it writes STATE_DIR/env.sh
# and prints its contents (export lines) on stdout, so either
#
#   eval "$(tests/slurm/start.sh "$dir")"      or
#   tests/slurm/start.sh "$dir" >/dev/null && . "$dir/env.sh"
#
# makes sbatch/squeue/scontrol/scancel/sinfo talk to this cluster.
# Everything else (progress, errors) goes to stderr. Stop it with
# tests/slurm/stop.sh STATE_DIR.
#
# Environment knobs (all optional):
#   DRUM_SLURM_CTLD_PORT     slurmctld port              (default 16817)
#   DRUM_SLURM_SLURMD_PORT   slurmd port                 (default 16818)
#   DRUM_SLURM_CPUS          CPUs of the node            (default 2)
#   DRUM_SLURM_CRED_EXPIRE   AuthInfo cred_expire, also the delay before a
#                            requeued job may start again (default 5; Slurm's
#                            own default is 120)
#   DRUM_SLURM_START_TIMEOUT seconds to wait for the node to be idle (default 30)
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
die() { echo "tests/slurm/start.sh: $*" >&2; exit 1; }

[ "$(id -u)" -eq 0 ] || die "must run as root (daemons run as SlurmUser=root)"
for bin in munged mungekey slurmctld slurmd sinfo scontrol; do
    command -v "$bin" >/dev/null 2>&1 || die "$bin not found; run tests/slurm/setup.sh first"
done

ctld_port=${DRUM_SLURM_CTLD_PORT:-16817}
slurmd_port=${DRUM_SLURM_SLURMD_PORT:-16818}
cpus=${DRUM_SLURM_CPUS:-2}
cred_expire=${DRUM_SLURM_CRED_EXPIRE:-5}
timeout=${DRUM_SLURM_START_TIMEOUT:-30}

if [ $# -ge 1 ] && [ -n "$1" ]; then
    state=$1
    mkdir -p "$state"
else
    state=$(mktemp -d /tmp/drum-slurm.XXXXXX)
fi
state=$(cd "$state" && pwd -P)
# munged wants every directory above its socket to be executable by all and
# not writable by group/other (sticky /tmp is fine): mktemp -d gives 0700, so
# make it 0755. (--force below turns a parent without o+x, e.g. /root, into a
# warning; only root talks to this munged anyway.)
chmod 0755 "$state"

# Refuse to start twice on one STATE_DIR.
for f in "$state"/pids/*.pid; do
    [ -e "$f" ] || continue
    pid=$(cat "$f" 2>/dev/null || true)
    if [ -n "$pid" ] && { tr '\0' '\n' <"/proc/$pid/environ"; } 2>/dev/null | grep -qxF "DRUM_SLURM_DAEMON_OF=$state"; then
        die "$(basename "$f" .pid) already running (pid $pid) for $state; run tests/slurm/stop.sh $state first"
    fi
    rm -f "$f"
done

# Refuse ports already in use (another cluster, or some other server).
port_busy() { # true if something listens on 127.0.0.1:$1
    (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}
for p in "$ctld_port" "$slurmd_port"; do
    port_busy "$p" && die "port $p on 127.0.0.1 is in use; set DRUM_SLURM_CTLD_PORT / DRUM_SLURM_SLURMD_PORT"
done

mkdir -p "$state"/{pids,log,munge,ctld,spool,out}
chmod 0755 "$state/munge" # munged: socket dir must be 0755 (not 0700, not 0777)
chmod 0700 "$state/ctld" "$state/spool"
conf=$state/slurm.conf
sock=$state/munge/munge.socket.2

cat >"$conf" <<EOF
# Written by tests/slurm/start.sh for a throwaway single-node cluster.
ClusterName=drumtest
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
# cred_expire: job credential lifetime, and how long a requeued job waits
# before it may start again (default 120 s). Read at daemon start only;
# 'scontrol reconfigure' does not change it.
AuthInfo=socket=$sock,cred_expire=$cred_expire
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
# The daemons' own pid files (STATE_DIR/pids/NAME.pid are start.sh's).
SlurmctldPidFile=$state/ctld/slurmctld.pid
SlurmdPidFile=$state/spool/slurmd.pid
# No SlurmctldLogFile/SlurmdLogFile: the daemons run with -D and log to
# stdout, which start.sh sends to STATE_DIR/log/{slurmctld,slurmd}.log.
SlurmctldDebug=info
SlurmdDebug=info
MailProg=/bin/true
# No systemd, no cgroups.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
# No slurmdbd, so sacct has nothing; finished jobs go to a text file instead.
JobCompType=jobcomp/filetxt
JobCompLoc=$state/jobcomp.log
MpiDefault=none
SwitchType=switch/none
# Two 1-CPU jobs may share the node.
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
SchedulerParameters=sched_interval=1,bf_interval=1
ReturnToService=2
# Quick turnaround for tests.
KillWait=5
MinJobAge=600
InactiveLimit=0
SlurmctldTimeout=30
SlurmdTimeout=60
# MaxArraySize is left at its default (1001: task ids 0..1000).
# Accept CPUs=$cpus even if the hardware reports fewer.
SlurmdParameters=config_overrides
NodeName=localhost NodeAddr=127.0.0.1 NodeHostname=localhost CPUs=$cpus State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

# slurmd 22.05 always loads a cgroup plugin, even with proctrack/linuxproc and
# task/none. Its default, "autodetect", fails ("can't stat
# /sys/fs/cgroup/systemd/", "Unable to initialize cgroup plugin") where no
# cgroup hierarchy is mounted. cgroup/v1 named explicitly only touches cgroups
# when a cgroup-based plugin asks, and none is configured. (22.05 has no
# CgroupPlugin=disabled.) slurmd reads cgroup.conf beside slurm.conf.
cat >"$state/cgroup.conf" <<EOF
# Written by tests/slurm/start.sh: no cgroup use at all (see slurm.conf).
CgroupPlugin=${DRUM_SLURM_CGROUP_PLUGIN:-cgroup/v1}
ConstrainCores=no
ConstrainRAMSpace=no
ConstrainSwapSpace=no
ConstrainDevices=no
EOF

# MUNGE: a private key, socket, log, seed and pid file, all in STATE_DIR.
if [ ! -s "$state/munge/munge.key" ]; then
    mungekey --create --keyfile="$state/munge/munge.key" 2>"$state/log/mungekey.log" ||
        { cat "$state/log/mungekey.log" >&2; die "mungekey failed"; }
fi
chmod 0600 "$state/munge/munge.key"

# Each daemon runs in the foreground of its own session (setsid), detached from
# our stdin/stdout so `eval "$(start.sh)"` does not hang; $! is its real PID.
# In the foreground the daemons log to stdout/stderr: that is STATE_DIR/log/NAME.log.
# DRUM_SLURM_DAEMON_OF marks the daemons' environments; stop.sh checks it
# before signalling a recorded PID (PIDs get reused).
launch() { # name, command...
    local name=$1; shift
    DRUM_SLURM_DAEMON_OF=$state SLURM_CONF=$conf \
        setsid "$@" </dev/null >>"$state/log/$name.log" 2>&1 &
    echo $! >"$state/pids/$name.pid"
}

log_tails() {
    local f
    for f in "$state"/log/*.log; do
        [ -s "$f" ] || continue
        echo "---- tail $f" >&2
        tail -n 20 "$f" >&2
    done
}
fail() {
    echo "tests/slurm/start.sh: $*" >&2
    log_tails
    "$here/stop.sh" "$state" >&2 || true
    exit 1
}
running() { # pid: alive and not a zombie (kill -0 succeeds on a zombie, and a
    # daemon that dies during start-up stays our zombie child until we exit)
    local st
    st=$(sed 's/.*) //' "/proc/$1/stat" 2>/dev/null) || return 1
    [ -n "$st" ] && [ "${st%% *}" != Z ]
}
alive() { running "$(cat "$state/pids/$1.pid")"; }

t0=$(date +%s%N)
deadline=$(( $(date +%s) + timeout ))
wait_for() { # description, test command...
    local what=$1; shift
    until "$@" >/dev/null 2>&1; do
        for d in "$state"/pids/*.pid; do
            alive "$(basename "$d" .pid)" || fail "$(basename "$d" .pid) exited while waiting for $what"
        done
        [ "$(date +%s)" -lt "$deadline" ] || fail "timed out after ${timeout}s waiting for $what"
        sleep 0.1
    done
}

launch munged munged --foreground --force \
    --socket="$sock" \
    --key-file="$state/munge/munge.key" \
    --pid-file="$state/munge/munged.pid" \
    --seed-file="$state/munge/munged.seed"
wait_for "munged socket" bash -c "munge -n -S '$sock' | unmunge -S '$sock'"

launch slurmctld slurmctld -D -f "$conf"
wait_for "slurmctld to answer" env SLURM_CONF="$conf" scontrol ping
launch slurmd slurmd -D -f "$conf" -N localhost

node_idle() {
    [ "$(SLURM_CONF=$conf sinfo -h -N -n localhost -o %T 2>/dev/null)" = idle ]
}
wait_for "node localhost to be idle in sinfo" node_idle

cat >"$state/env.sh" <<EOF
export SLURM_CONF=$conf
export DRUM_SLURM_STATE=$state
EOF
ms=$(( ($(date +%s%N) - t0) / 1000000 ))
echo "tests/slurm/start.sh: cluster up in ${ms} ms, state $state" >&2
cat "$state/env.sh"
