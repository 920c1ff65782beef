#!/usr/bin/env bash
# kill -9 at N random moments (default 50) of a small wet run that
# checkpoints every 3000 steps, so that many kills land inside a checkpoint
# or trajectory write. Each time: the newest checkpoint must verify
# (`drum inspect --verify`) and resume to the uninterrupted run's final
# state_blake3 with a byte-identical summary.csv and events.csv. Prints one
# line per kill and the tally; exits non-zero if any kill lost anything.
#
# usage: tests/faults/kill9.sh [N] [SEED]   (DRUM=path/to/drum, default target/release/drum)
set -euo pipefail
cd "$(dirname "$0")/../.."
N=${1:-50}
SEED=${2:-1}
DRUM=${DRUM:-target/release/drum}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cat > "$WORK/small.toml" <<TOML
$("$DRUM" config --preset quick | sed -n '/^# ---- derived/q;p' | sed 's/^name = .*/name = "kill9"/; s/^count = 1000/count = 400/; s/^rotations = 3.0/rotations = 1.2/; s/^after_rotations = 1.0/after_rotations = 0.5/; s/^seed_granule = 100/seed_granule = 30/; s/^free_wet = 200/free_wet = 60/')
TOML
"$DRUM" run "$WORK/small.toml" --out "$WORK/reference" --threads 2 > "$WORK/reference.out"
truth=$(sed -n 's/^state_blake3=//p' "$WORK/reference.out")
# Time the run and its first checkpoint, so that the kills fall between the
# first checkpoint and the end (earlier kills leave nothing to resume).
start=$(date +%s.%N)
"$DRUM" run "$WORK/small.toml" --out "$WORK/timing" --threads 2 --checkpoint-every 3000steps > /dev/null &
timing=$!
first=""
while kill -0 "$timing" 2>/dev/null; do
  if [ -z "$first" ] && ls "$WORK"/timing/checkpoints/*.h5 > /dev/null 2>&1; then
    first=$(echo "$(date +%s.%N) - $start" | bc)
  fi
  sleep 0.02
done
wait "$timing"
duration=$(echo "$(date +%s.%N) - $start" | bc)
echo "uninterrupted: state_blake3 $truth, ${duration}s with checkpoints, first checkpoint after ${first}s"
ok=0; lost=0; early=0
RANDOM=$SEED
for k in $(seq 1 "$N"); do
  run="$WORK/run$k"
  wait_s=$(echo "scale=3; $first + ($duration - $first) * $RANDOM / 32767" | bc)
  "$DRUM" run "$WORK/small.toml" --out "$run" --threads 2 --checkpoint-every 3000steps > /dev/null 2>&1 &
  pid=$!
  sleep "$wait_s"
  kill -9 "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  ckpt=$(ls "$run"/checkpoints/*.h5 2>/dev/null | sort | tail -1 || true)
  if [ -z "$ckpt" ]; then
    echo "kill $k at ${wait_s}s: before the first checkpoint (nothing to resume)"; early=$((early + 1)); continue
  fi
  if ! "$DRUM" inspect --verify "$ckpt" > /dev/null 2>&1; then
    echo "kill $k at ${wait_s}s: LOST: $ckpt does not verify"; lost=$((lost + 1)); continue
  fi
  "$DRUM" resume "$ckpt" --threads 1 > "$run.resume.out" 2>&1 || true
  got=$(sed -n 's/^state_blake3=//p' "$run.resume.out")
  resumed="$run/resumed-from-$(basename "$ckpt" .h5)"
  if [ "$got" = "$truth" ] && cmp -s "$resumed/summary.csv" "$WORK/reference/summary.csv" \
     && cmp -s "$resumed/events.csv" "$WORK/reference/events.csv"; then
    echo "kill $k at ${wait_s}s: ok from $(basename "$ckpt")"; ok=$((ok + 1))
  else
    echo "kill $k at ${wait_s}s: LOST: resumed from $(basename "$ckpt") ends on ${got:-nothing}"; lost=$((lost + 1))
  fi
  rm -rf "$run" "$run.resume.out"
done
echo "tally: $N kills, $ok resumed bitwise, $early before the first checkpoint, $lost lost"
[ "$lost" -eq 0 ]
