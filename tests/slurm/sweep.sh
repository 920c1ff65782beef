#!/usr/bin/env bash
# `drum sweep submit --slurm` end to end on the loopback cluster:
#
#   * starts a private Slurm (setup.sh, start.sh; stop.sh on exit);
#   * submits a two-point sweep (200 wet particles, 3 rotations, checkpoint
#     every 4000 steps) as a job array plus an afterany collect job;
#   * preempts task 0 while it runs (scancel --signal=USR1 --batch, what
#     --signal=B:USR1@lead does before the time limit): its script must
#     forward USR1, drum must checkpoint and exit 75, the script must requeue
#     the task, and the requeued run must resume and finish;
#   * waits for the collect job, then checks: both points done in sweep.csv,
#     point 0 took more than one attempt, and each point's final state_blake3
#     equals `drum run <point>/point.toml` run alone outside Slurm;
#   * checks that --max-array-size splits a study into arrays with offsets.
#
# Prints "slurm sweep: PASS (...)" or "slurm sweep: FAIL (...)" and exits 1 on
# failure (the state directory is then kept and named).
# DRUM: the drum binary (default target/release/drum); DRUM_SLURM_SWEEP_TIMEOUT
# bounds the wait (default 300 s).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
repo=$(cd "$here/../.." && pwd)
drum=$(realpath "${DRUM:-$repo/target/release/drum}")
limit=${DRUM_SLURM_SWEEP_TIMEOUT:-300}
failures=()
fail() { failures+=("$*"); echo "slurm sweep: check failed: $*" >&2; }
state=
result=FAIL
t0=$(date +%s)
finish() {
    local rc=$?
    [ -n "$state" ] && "$here/stop.sh" "$state" >/dev/null 2>&1 || true
    local took=$(( $(date +%s) - t0 ))
    if [ "$result" = PASS ] && [ "$rc" -eq 0 ]; then
        echo "slurm sweep: PASS (${took} s)"
        [ -n "$state" ] && rm -rf "$state"
        exit 0
    fi
    if [ -n "$state" ] && [ -d "$state" ]; then
        for f in "$state"/root/slurm/*.out; do
            [ -f "$f" ] || continue
            echo "---- $f" >&2
            tail -n 25 "$f" >&2
        done
    fi
    echo "slurm sweep: FAIL (${failures[*]:-exit status $rc}; state kept in ${state:-none}; ${took} s)"
    exit 1
}
trap finish EXIT

"$here/setup.sh"
state=$(mktemp -d /tmp/drum-slurm-sweep.XXXXXX)
"$here/start.sh" "$state" >/dev/null
# shellcheck disable=SC1091
. "$state/env.sh"

cp "$repo/tests/sweeps/tiny.toml" "$state/tiny.toml"
root=$state/root

# The split: MaxArraySize 1 gives one array per point, each with its offset.
"$drum" sweep submit "$state/tiny.toml" --slurm --out "$state/dry" --max-array-size 1 --dry-run >"$state/dry.txt"
[ -f "$state/dry/slurm/array_000000.sh" ] && [ -f "$state/dry/slurm/array_000001.sh" ] \
    || fail "--max-array-size 1 did not write two arrays"
grep -q 'SLURM_ARRAY_TASK_ID + 1))' "$state/dry/slurm/array_000001.sh" || fail "second array lacks offset 1"

out=$("$drum" sweep submit "$state/tiny.toml" --slurm --out "$root" --time 00:10:00 \
    --signal-lead 60 --max-running 2)
echo "$out" >&2
array=$(echo "$out" | sed -n 's/^submitted array job \([0-9]*\).*/\1/p' | head -n 1)
collect=$(echo "$out" | sed -n 's/^submitted collect job \([0-9]*\).*/\1/p')
[ -n "$array" ] && [ -n "$collect" ] || { fail "no job ids in: $out"; exit 1; }

deadline=$(( $(date +%s) + limit ))
wait_until() { # what, command...
    local what=$1; shift
    until "$@"; do
        [ "$(date +%s)" -ge "$deadline" ] && { fail "timed out waiting for $what"; exit 1; }
        sleep 0.2
    done
}
task_log() { echo "$root/slurm/${array}_$1.out"; }
checkpointed() { [ -f "$(task_log 0)" ] && grep -q '^checkpoint ' "$(task_log 0)"; }
wait_until "task 0's first checkpoint" checkpointed
scancel --signal=USR1 --batch "${array}_0"

all_done() {
    local active
    active=$(squeue -h -j "$array,$collect" -o %i 2>/dev/null) || return 1
    [ -z "$active" ]
}
wait_until "the array and the collect job" all_done

log0=$(task_log 0)
grep -q 'checkpointed; requeueing' "$log0" || fail "task 0 did not checkpoint and requeue"
grep -q 'restart 1' "$log0" || fail "task 0 did not run again after the requeue"
csv=$root/sweep.csv
[ -f "$csv" ] || fail "the collect job wrote no sweep.csv"
[ "$(grep -c ',done,' "$csv" 2>/dev/null || true)" = 2 ] || fail "sweep.csv does not have 2 done points"
attempts=$(find "$root/0000-friction0.6-seed1" -maxdepth 1 -name 'run-*' | wc -l)
[ "$attempts" -ge 2 ] || fail "point 0 ran in $attempts attempt(s), the preemption did not interrupt it"
for id in 0000-friction0.6-seed1 0001-friction0.6-seed2; do
    dir=$root/$id
    want=$("$drum" run "$dir/point.toml" --out "$state/alone-$id" --threads 1 2>/dev/null | sed -n 's/^state_blake3=//p')
    got=$(sed -n 's/.*"state_blake3": "\([0-9a-f]*\)".*/\1/p' "$dir/done.json")
    [ -n "$want" ] && [ "$want" = "$got" ] || fail "$id: Slurm gave ${got:-none}, alone ${want:-none}"
done
[ ${#failures[@]} -eq 0 ] && result=PASS
