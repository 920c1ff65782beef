#!/usr/bin/env bash
# The convergence study of the paper preset (issue: the paper's physics at the
# paper's time step). For each seed: pour, settle and turn the `paper` preset
# to its wetting checkpoint (rotation 4, dt = 1e-7 s), then continue that same
# state at dt = 1e-7, 5e-8, 2.5e-8 s and t_c/20 for two wet rotations
# (`drum resume --dt`), checkpointing every rotation.
#
# Idempotent and resumable: a branch whose summary reaches rotation 6 (in
# WORK_DIR, or already copied to the results directory) is skipped; an interrupted one resumes from its newest checkpoint. Everything is
# re-creatable from the preset and the seed, so a new machine just runs this
# again. Only the small per-branch summaries are copied into
# validation/convergence/results/ (commit those, never checkpoints).
#
# A study outlasts a session, and a new session may be a new machine: the
# wetting checkpoints and the newest checkpoint of every unfinished branch can
# be saved into the repository (validation/convergence/state/, about 1 MB
# each; `run.sh --save-state WORK_DIR [SEEDS...]`, then commit), and a run on
# a machine whose WORK_DIR lacks them starts from there. They are inputs that
# can be re-created from the preset and the seed, saved only because
# re-creating them costs hours.
#
# usage: validation/convergence/run.sh [WORK_DIR] [SEEDS...]
#        validation/convergence/run.sh --save-state [WORK_DIR] [SEEDS...]
#   WORK_DIR default /work/bg/conv; SEEDS default "1 2 3"
#   DRUM=path/to/drum (default target/release/drum), THREADS (default 1), NICE (default 19)
#   DTS="1e-7 5e-8 2.5e-8 tc20" (default; tc<N> = t_c/N)
#   GUARD=uniform|dashpots_first|dashpot_sweep: the branches continue with this stability
#   guard (`drum resume --guard`; default `uniform`, always passed explicitly); their
#   summaries go to results/guard-$GUARD/ (the uniform study's stay in results/)
set -euo pipefail
cd "$(dirname "$0")/../.."
SAVE_STATE=false
if [ "${1:-}" = --save-state ]; then SAVE_STATE=true; shift; fi
WORK=${1:-/work/bg/conv}
shift || true
SEEDS=${*:-1 2 3}
DRUM=${DRUM:-target/release/drum}
THREADS=${THREADS:-1}
NICE=${NICE:-19}
GUARD=${GUARD:-}
RESULTS=validation/convergence/results${GUARD:+/guard-$GUARD}
# Always an explicit guard: a base re-created from today's `paper` preset
# carries time.wet_guard = dashpots_first, which a resume's --dt alone would
# leave in force at the wetting.
GUARD_ARGS="--guard ${GUARD:-uniform}"
STATE=validation/convergence/state${GUARD:+/guard-$GUARD}
# With the kernel's autogroup scheduling, `nice` ranks processes only within
# their session: a lane started with setsid would take an equal share from a
# build or a benchmark in another session. Niceness of the whole group too.
if [ -w /proc/self/autogroup ]; then echo "$NICE" > /proc/self/autogroup 2>/dev/null || true; fi
mkdir -p "$WORK" "$RESULTS"
# t_c of the smallest pair of the paper preset, from drum itself.
TC=$("$DRUM" config --preset paper | awk -F' = ' '/^collision_time_min/ && !seen {print $2; seen = 1}')
# DTS: the branches' dts in s; a token tc<N> stands for t_c/N (tc20, tc40),
# spelled as in the results' file names (%.6e). Default: the study's four;
# `DTS=tc40` runs the finer set that tests the coordination's plateau.
tc_over() { python3 -c "print(f'{$TC/$1:.6e}')"; }
DTS_SPEC=${DTS:-1e-7 5e-8 2.5e-8 tc20}
DTS=""
for d in $DTS_SPEC; do
  case $d in
    tc[1-9]*) DTS="$DTS $(tc_over "${d#tc}")" ;;
    [0-9]*) DTS="$DTS $d" ;;
    *) echo "run.sh: DTS entry '$d' is neither a dt in s nor tc<N> (t_c/N)" >&2; exit 2 ;;
  esac
done
WET_END=6
PERIOD=$("$DRUM" config --preset paper | awk -F' = ' '/^period/ && !seen {print $2; seen = 1}')
# A checkpoint every tenth of a rotation of the branch's own dt: a rotation at
# t_c/20 is ~2.5 h of one niced core, longer than a session may keep a process.
cadence() { python3 -c "print(f'{max(1, round($PERIOD / $1 / 10))}steps')"; }

# The newest summary.csv under DIR that reaches rotation R, if any.
finished() {
  local dir=$1 r=$2 f
  [ -d "$dir" ] || return 1
  for f in $(find "$dir" -name summary.csv | sort); do
    if awk -F, -v r="$r" 'NR > 1 && $1 + 0 > r - 0.01 {found = 1} END {exit !found}' "$f"; then
      echo "$f"; return 0
    fi
  done
  return 1
}

# The newest checkpoint (rot_*, step_* or stop_step_*) under DIR, by the
# simulated step it holds: resumes nest, so names alone do not order them.
newest_checkpoint() {
  [ -d "$1" ] || return 0
  local f best="" best_step=-1 step
  for f in $(find "$1" -path '*/checkpoints/*.h5'); do
    step=$(step_of "$f")
    if [ "$step" -gt "$best_step" ]; then best=$f; best_step=$step; fi
  done
  echo "$best"
}

# The simulated step of checkpoint FILE (-1 when unreadable).
step_of() {
  local s
  s=$("$DRUM" inspect "$1" 2>/dev/null | awk '/^step: / && !seen {print $2; seen = 1}') || true
  echo "${s:--1}"
}

# run_branch DIR UNTIL START_ARGS...: runs (or resumes) until rotation UNTIL;
# with no checkpoint of its own in DIR, from the saved state of the branch
# (STATE/<basename DIR>.h5) if there is one.
run_branch() {
  local dir=$1 until=$2; shift 2
  if finished "$dir" "$until" >/dev/null; then return 0; fi
  local ckpt saved=$STATE/$(basename "$dir").h5
  ckpt=$(newest_checkpoint "$dir")
  if [ -n "$ckpt" ] && [ -f "$saved" ] && [ "$(step_of "$saved")" -gt "$(step_of "$ckpt")" ]; then
    ckpt=""  # the saved state is further on
  fi
  if [ -z "$ckpt" ] && [ -f "$saved" ]; then
    echo "$(date -u +%FT%TZ) resume saved state $saved (step $(step_of "$saved")) -> rotation $until"
    nice -n "$NICE" "$DRUM" resume "$saved" --until-rotation "$until" --threads "$THREADS" --yes \
      --out "$dir/resumed-from-saved-state" --force > "$dir.saved.log" 2>&1
  elif [ -n "$ckpt" ]; then
    echo "$(date -u +%FT%TZ) resume $ckpt -> rotation $until"
    nice -n "$NICE" "$DRUM" resume "$ckpt" --until-rotation "$until" --threads "$THREADS" --yes --force > "$dir.resume.log" 2>&1
  elif [ $# -gt 0 ]; then
    echo "$(date -u +%FT%TZ) start $dir -> rotation $until: $*"
    nice -n "$NICE" "$DRUM" "$@" --threads "$THREADS" --yes --checkpoint-every 1rot --out "$dir" --force > "$dir.log" 2>&1
  else
    echo "$(date -u +%FT%TZ) $dir: nothing to resume and no way to start it" >&2
    return 1
  fi
}

# The saved wetting state of SEED: this guard's, or another study's (the
# wetting checkpoint is the dry `paper` run's, whatever guard the branches
# continue with).
saved_wetting_state() {
  local f
  for f in "$STATE/base_s$1_rot0004.h5" validation/convergence/state/guard-*/base_s$1_rot0004.h5; do
    if [ -f "$f" ]; then echo "$f"; return 0; fi
  done
  return 1
}

# True when the committed result for (seed, dt) already reaches the wet end:
# a new machine has no work directory, and those branches need no rerun.
committed() {
  local f=$RESULTS/summary_seed$1_dt$2.csv
  [ -f "$f" ] && awk -F, -v r="$WET_END" 'NR > 1 && $1 + 0 > r - 0.01 {found = 1} END {exit !found}' "$f"
}

for seed in $SEEDS; do
  todo=""
  for dt in $DTS; do committed "$seed" "$dt" || todo="$todo $dt"; done
  if [ -z "$todo" ]; then echo "seed $seed: every branch committed"; continue; fi
  base=$WORK/base_s$seed
  wet_ckpt=$(find "$base" -path '*/checkpoints/rot_0004.h5' 2>/dev/null | head -1) || true
  if $SAVE_STATE; then
    mkdir -p "$STATE"
    [ -n "$wet_ckpt" ] && cp "$wet_ckpt" "$STATE/base_s${seed}_rot0004.h5" && echo "saved $wet_ckpt"
    for dt in $todo; do
      ckpt=$(newest_checkpoint "$WORK/s${seed}_dt$dt")
      if [ -n "$ckpt" ]; then
        cp "$ckpt" "$STATE/s${seed}_dt$dt.h5"
        echo "saved $ckpt (step $(step_of "$ckpt"))"
      fi
    done
    continue
  fi
  if [ -z "$wet_ckpt" ] && saved_base=$(saved_wetting_state "$seed"); then
    wet_ckpt=$saved_base
    echo "$(date -u +%FT%TZ) seed $seed: wetting state from $wet_ckpt"
  else
    run_branch "$base" 4 run --preset paper --seed "$seed" --rotations 4
    wet_ckpt=$(find "$base" -path '*/checkpoints/rot_0004.h5' | head -1)
  fi
  for dt in $todo; do
    branch=$WORK/s${seed}_dt$dt
    if ! finished "$branch" "$WET_END" >/dev/null; then
      if [ -z "$(newest_checkpoint "$branch")" ] && [ ! -f "$STATE/s${seed}_dt$dt.h5" ]; then
        echo "$(date -u +%FT%TZ) branch $branch from $wet_ckpt ${GUARD_ARGS}"
        # shellcheck disable=SC2086
        nice -n "$NICE" "$DRUM" resume "$wet_ckpt" --dt "$dt" $GUARD_ARGS --until-rotation "$WET_END" \
          --threads "$THREADS" --yes --checkpoint-every "$(cadence "$dt")" --out "$branch" --force > "$branch.log" 2>&1 ||
          echo "$(date -u +%FT%TZ) branch $branch stopped: $(tail -n 1 "$branch.log")"
      fi
      if ! run_branch "$branch" "$WET_END"; then
        echo "$(date -u +%FT%TZ) seed $seed dt $dt: not finished, going on" >&2
        continue
      fi
    fi
    f=$(finished "$branch" "$WET_END")
    cp "$f" "$RESULTS/summary_seed${seed}_dt${dt}.csv"
    echo "$(date -u +%FT%TZ) done seed $seed dt $dt"
  done
done
