#!/usr/bin/env bash
# The convergence study of the paper preset (issue: the paper's physics at the
# paper's time step). For each seed: pour, settle and turn the `paper` preset
# to its wetting checkpoint (rotation 4, dt = 1e-7 s), then continue that same
# state at dt = 1e-7, 5e-8, 2.5e-8 s and t_c/20 for two wet rotations
# (`drum resume --dt`), checkpointing every rotation.
#
# Idempotent and resumable: a branch whose summary reaches rotation 6 is
# skipped; an interrupted one resumes from its newest checkpoint. Everything is
# re-creatable from the preset and the seed, so a new machine just runs this
# again. Only the small per-branch summaries are copied into
# validation/convergence/results/ (commit those, never checkpoints).
#
# usage: validation/convergence/run.sh [WORK_DIR] [SEEDS...]
#   WORK_DIR default /work/bg/conv; SEEDS default "1 2 3"
#   DRUM=path/to/drum (default target/release/drum), THREADS (default 1), NICE (default 19)
set -euo pipefail
cd "$(dirname "$0")/../.."
WORK=${1:-/work/bg/conv}
shift || true
SEEDS=${*:-1 2 3}
DRUM=${DRUM:-target/release/drum}
THREADS=${THREADS:-1}
NICE=${NICE:-19}
RESULTS=validation/convergence/results
mkdir -p "$WORK" "$RESULTS"
# t_c of the smallest pair of the paper preset, from drum itself.
TC=$("$DRUM" config --preset paper | awk -F' = ' '/^collision_time_min/ {print $2; exit}')
DT_TC20=$(python3 -c "print(f'{$TC/20:.6e}')")
DTS="1e-7 5e-8 2.5e-8 $DT_TC20"
WET_END=6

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

# The checkpoint with the highest rotation number under DIR.
newest_checkpoint() {
  [ -d "$1" ] || return 0
  find "$1" -path '*/checkpoints/rot_*.h5' | awk -F'rot_' '{print $NF" "$0}' | sort -n | tail -1 | cut -d' ' -f2-
}

# run_branch DIR UNTIL START_ARGS...: runs (or resumes) until rotation UNTIL.
run_branch() {
  local dir=$1 until=$2; shift 2
  if finished "$dir" "$until" >/dev/null; then return 0; fi
  local ckpt
  ckpt=$(newest_checkpoint "$dir")
  if [ -n "$ckpt" ]; then
    echo "$(date -u +%FT%TZ) resume $ckpt -> rotation $until"
    nice -n "$NICE" "$DRUM" resume "$ckpt" --until-rotation "$until" --threads "$THREADS" --force > "$dir.resume.log" 2>&1
  else
    echo "$(date -u +%FT%TZ) start $dir -> rotation $until: $*"
    nice -n "$NICE" "$DRUM" "$@" --threads "$THREADS" --checkpoint-every 1rot --out "$dir" --force > "$dir.log" 2>&1
  fi
}

for seed in $SEEDS; do
  base=$WORK/base_s$seed
  run_branch "$base" 4 run --preset paper --seed "$seed" --rotations 4
  wet_ckpt=$(find "$base" -path '*/checkpoints/rot_0004.h5' | head -1)
  for dt in $DTS; do
    branch=$WORK/s${seed}_dt$dt
    if ! finished "$branch" "$WET_END" >/dev/null; then
      if [ -z "$(newest_checkpoint "$branch")" ]; then
        echo "$(date -u +%FT%TZ) branch $branch from $wet_ckpt"
        nice -n "$NICE" "$DRUM" resume "$wet_ckpt" --dt "$dt" --until-rotation "$WET_END" \
          --threads "$THREADS" --checkpoint-every 1rot --out "$branch" --force > "$branch.log" 2>&1 || true
      fi
      run_branch "$branch" "$WET_END"
    fi
    f=$(finished "$branch" "$WET_END")
    cp "$f" "$RESULTS/summary_seed${seed}_dt${dt}.csv"
    echo "$(date -u +%FT%TZ) done seed $seed dt $dt"
  done
done
