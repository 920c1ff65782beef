#!/usr/bin/env bash
# End-to-end check of the private Slurm cluster, shaped like what
# `drum sweep submit --slurm` will do:
#
#   * installs Slurm if missing (setup.sh), starts a cluster (start.sh) in a
#     fresh state dir, always stops it on exit (stop.sh, trap EXIT);
#   * submits a 4-task array, 2 at a time (--array=0-3%2), with --requeue,
#     --open-mode=append and --signal=B:USR1@5; the task script traps USR1,
#     runs its work (`sleep`) in the background and `wait`s for it, since bash
#     runs a trap only after the foreground command ends;
#       task 0: requeued while it runs (scontrol requeue JOBID_0), must run
#               again and finish; its append-mode log must show both runs;
#       task 1: cancelled while it runs (scancel JOBID_1);
#       task 2: sent USR1 while it runs (scancel --signal=USR1 --batch), must
#               catch it and exit 0 (the checkpoint-and-exit path);
#       task 3: runs to the end;
#   * submits a job with --dependency=afterany:<array job id>, which must run
#     only after all four tasks have ended;
#   * waits (bounded: DRUM_SLURM_SMOKE_TIMEOUT, default 120 s), checks logs
#     and final states from the jobcomp/filetxt log, prints one line
#     "slurm smoke: PASS ..." or "slurm smoke: FAIL ...", exits non-zero on FAIL.
#
# DRUM_SLURM_SMOKE_TIMESIG=1 also checks that --signal=B:USR1@55 with
# --time=1 really delivers USR1 on Slurm's own timer (slurmctld checks about
# every 30 s, so this adds up to ~30 s).
# DRUM_SLURM_KEEP=1 keeps the state dir after a PASS (it is always kept, and
# its path printed, after a FAIL).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
limit=${DRUM_SLURM_SMOKE_TIMEOUT:-120}
now_ms() { echo $(( $(date +%s%N) / 1000000 )); }
secs() { # ms -> "1.23"
    printf '%d.%02d' $(( $1 / 1000 )) $(( ($1 % 1000) / 10 ))
}

failures=()
fail() { failures+=("$*"); echo "slurm smoke: check failed: $*" >&2; }
state=
result=FAIL
timings=
finish() {
    local rc=$?
    if [ -n "$state" ]; then
        local t
        t=$(now_ms)
        "$here/stop.sh" "$state" || true
        timings="$timings stop=$(secs $(( $(now_ms) - t )))s"
    fi
    if [ "$result" = PASS ] && [ "$rc" -eq 0 ]; then
        echo "slurm smoke: PASS ($timings)"
        [ -n "$state" ] && [ "${DRUM_SLURM_KEEP:-0}" != 1 ] && rm -rf "$state"
        exit 0
    fi
    if [ -n "$state" ] && [ -d "$state" ]; then
        for f in "$state"/out/*.out "$state"/jobcomp.log; do
            [ -f "$f" ] || continue
            echo "---- $f" >&2
            tail -n 20 "$f" >&2
        done
        for f in "$state"/log/*.log; do
            echo "---- tail $f" >&2
            tail -n 15 "$f" >&2
        done
    fi
    local why="${failures[*]:-exit status $rc}"
    echo "slurm smoke: FAIL ($why; state kept in ${state:-none}; $timings)"
    exit 1
}
trap finish EXIT

t=$(now_ms)
"$here/setup.sh"
timings="setup=$(secs $(( $(now_ms) - t )))s"

state=$(mktemp -d /tmp/drum-slurm-smoke.XXXXXX)
t=$(now_ms)
"$here/start.sh" "$state" >/dev/null
timings="$timings start=$(secs $(( $(now_ms) - t )))s"
# shellcheck disable=SC1091
. "$state/env.sh"
out=$state/out

# The task script. SLEEP_<task> gives each task's work length; task 0 is
# short on its second run (SLURM_RESTART_COUNT=1).
cat >"$state/task.sh" <<'EOF'
#!/bin/bash
task=$SLURM_ARRAY_TASK_ID
run=${SLURM_RESTART_COUNT:-0}
log() { echo "$(date +%T.%N) task=$task job=$SLURM_JOB_ID run=$run $*"; }
on_usr1() {
    log "caught USR1"
    # (a real task would checkpoint here)
    kill $(jobs -p) 2>/dev/null # the background work, whether or not $! was saved yet
    wait
    log "exit after USR1"
    exit 0
}
trap on_usr1 USR1
case $task:$run in
    0:0) n=60 ;;  # requeued while running
    0:*) n=1 ;;
    1:*) n=60 ;;  # cancelled while running
    2:*) n=60 ;;  # gets USR1 while running
    timesig:*) n=90 ;;  # gets USR1 from --signal on Slurm's timer
    *)   n=1 ;;
esac
log "start sleep=$n"
# Work in the background + wait: bash defers a trap until the foreground
# command ends, but `wait` returns as soon as a trapped signal arrives.
sleep "$n" &
wait $!
log "done"
EOF

cat >"$state/after.sh" <<'EOF'
#!/bin/bash
echo "dependent job $SLURM_JOB_ID started $(date +%T.%N)"
# Every array task must have ended: none may be pending, running or completing.
left=$(squeue -h -j "$ARRAY_JOB" -o '%i %T')
echo "array tasks still active: ${left:-none}"
[ -z "$left" ]
EOF
chmod +x "$state/task.sh" "$state/after.sh"

t_jobs=$(now_ms)
deadline=$(( $(date +%s) + limit ))
expired() { [ "$(date +%s)" -ge "$deadline" ]; }
task_state() { squeue -h -j "$1" -o %T 2>/dev/null | head -n 1; }
wait_until() { # description, command...
    local what=$1; shift
    until "$@"; do
        expired && { fail "timed out (${limit}s) waiting for $what"; exit 1; }
        sleep 0.2
    done
}
log_has() { [ -f "$1" ] && grep -q -- "$2" "$1"; }

array=$(sbatch --parsable --job-name=smoke-array --chdir="$out" \
    --array=0-3%2 --ntasks=1 --cpus-per-task=1 \
    --requeue --open-mode=append --signal=B:USR1@5 \
    --output="$out/array_%A_%a.out" "$state/task.sh")
array=${array%%;*}
echo "slurm smoke: array job $array submitted" >&2

# Tasks 0 and 1 run first (throttle 2); their "start" line means the trap is set.
started() { # task ids...: every one has logged its start (so its trap is set)
    local t
    for t in "$@"; do log_has "$out/array_${array}_$t.out" "run=0 start" || return 1; done
}
wait_until "tasks 0 and 1 to start" started 0 1
[ "$(task_state "${array}_2")" = PENDING ] || fail "task 2 not held back by %2 while 0 and 1 run"
scontrol requeue "${array}_0"
scancel "${array}_1"

wait_until "task 2 to start" started 2
scancel --signal=USR1 --batch "${array}_2"

dep=$(sbatch --parsable --job-name=smoke-after --chdir="$out" \
    --dependency="afterany:$array" --export=ALL,ARRAY_JOB="$array" \
    --output="$out/after.out" "$state/after.sh")
echo "slurm smoke: dependent job $dep submitted" >&2

all_done() { # job ids: none pending/running/completing (a failed squeue is not "done")
    local active
    active=$(squeue -h -j "$1" -o %i 2>/dev/null) || return 1
    [ -z "$active" ]
}
wait_until "all jobs to finish" all_done "$array,$dep"
timings="$timings jobs=$(secs $(( $(now_ms) - t_jobs )))s"

# Optional, after the rest so it does not take a CPU from the array.
timesig=
if [ "${DRUM_SLURM_SMOKE_TIMESIG:-0}" = 1 ]; then
    t=$(now_ms)
    timesig=$(sbatch --parsable --job-name=smoke-timesig --chdir="$out" \
        --time=1 --signal=B:USR1@55 --output="$out/timesig.out" \
        --export=ALL,SLURM_ARRAY_TASK_ID=timesig "$state/task.sh")
    wait_until "the --signal job to finish" all_done "$timesig"
    timings="$timings timesig=$(secs $(( $(now_ms) - t )))s"
fi

# ---- checks --------------------------------------------------------------
comp=$state/jobcomp.log
# One line per finished job; a requeue also writes one (JobState=PENDING).
# Array tasks carry "ArrayJobId=A ArrayTaskId=T"; the last line counts.
records() { # array task id, or "job:<id>" for a plain job
    case $1 in
        job:*) grep "^JobId=${1#job:} " "$comp" 2>/dev/null ;;
        *) grep " ArrayJobId=$array ArrayTaskId=$1 " "$comp" 2>/dev/null ;;
    esac
}
final_state() {
    records "$1" | tail -n 1 | sed -n 's/.* JobState=\([A-Z_]*\) .*/\1/p'
}
expect_state() { # label, task id or job:<id>, state
    local got
    got=$(final_state "$2")
    [ "$got" = "$3" ] || fail "$1 ended ${got:-unrecorded}, expected $3"
}

f0=$out/array_${array}_0.out f1=$out/array_${array}_1.out
f2=$out/array_${array}_2.out f3=$out/array_${array}_3.out

# task 0: two runs in one append-mode log, the second finished.
[ "$(grep -c ' start ' "$f0" 2>/dev/null)" = 2 ] || fail "task 0 log does not show 2 starts"
log_has "$f0" "run=0 start" || fail "task 0 first run missing"
log_has "$f0" "run=1 start" || fail "task 0 second run (after requeue) missing"
log_has "$f0" "run=1 done" || fail "task 0 second run did not finish"
log_has "$f0" "DUE TO JOB REQUEUE" || fail "task 0 log lacks slurmstepd's requeue note"
expect_state "task 0" 0 COMPLETED
records 0 | grep -q " JobState=PENDING " ||
    fail "jobcomp log has no requeue (PENDING) record for task 0"
# task 1: cancelled mid-run.
log_has "$f1" "run=0 start" || fail "task 1 never started"
log_has "$f1" " done" && fail "task 1 finished although cancelled"
expect_state "task 1" 1 CANCELLED
# task 2: USR1 trapped while waiting on the background sleep, exit 0.
log_has "$f2" "caught USR1" || fail "task 2 did not catch USR1"
log_has "$f2" "exit after USR1" || fail "task 2 did not exit from its USR1 trap"
expect_state "task 2" 2 COMPLETED
# task 3: plain run.
log_has "$f3" "run=0 done" || fail "task 3 did not finish"
expect_state "task 3" 3 COMPLETED
# dependent job: ran after every task ended.
log_has "$out/after.out" "array tasks still active: none" ||
    fail "dependent job did not run, or ran while array tasks were active"
expect_state "dependent job" "job:$dep" COMPLETED
if [ -n "$timesig" ]; then
    log_has "$out/timesig.out" "caught USR1" || fail "--signal=B:USR1@55 never delivered USR1"
    expect_state "timesig job" "job:$timesig" COMPLETED
fi

[ ${#failures[@]} -eq 0 ] && result=PASS
