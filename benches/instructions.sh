#!/usr/bin/env bash
# Instruction counts of drum builds on the same steps, per pass, with
# valgrind's callgrind: deterministic for a given binary and input, whatever
# else the machine is doing, so an A/B of a small change can be decided on a
# shared or noisy machine where wall-clock timings drift by more than the
# change. Counts are not seconds (a cache miss costs nothing here unless
# --cache-sim is asked for); confirm a kept change with `drum bench` or
# benches/peers/sitting.sh on a quiet machine.
#
#   benches/instructions.sh [--cache-sim] BINARY...
#
# Environment: STEPS (default 200), FROM (default the committed bench-drum
# state validation/reference/drum/bench_liggghts_seed1_rot1.5.h5: 5000
# particles in established flow), BENCH_ARGS (more `drum bench` options, e.g.
# "--skin-per-d-min 0.15"). Needs valgrind (Debian's `valgrind`).
# stdout: one line per binary: total instructions, then per pass (inclusive),
# and with --cache-sim the D1 and last-level data misses.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
sim=no
if [ "${1:-}" = --cache-sim ]; then sim=yes; shift; fi
[ $# -ge 1 ] || { echo "usage: benches/instructions.sh [--cache-sim] BINARY..." >&2; exit 2; }
command -v valgrind >/dev/null || { echo "benches/instructions.sh: valgrind is not installed (apt-get install valgrind)" >&2; exit 2; }
STEPS=${STEPS:-200}
FROM=${FROM:-$here/validation/reference/drum/bench_liggghts_seed1_rot1.5.h5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# drum bench records its speed for cost estimates; under valgrind that speed
# is ~50x too slow, so it goes to a throwaway cache, not the user's.
export XDG_CACHE_HOME=$work/cache
printf '# %s steps from %s%s, %s\n' "$STEPS" "$FROM" "${BENCH_ARGS:+ with $BENCH_ARGS}" "$(date -u +%FT%TZ)"
for bin in "$@"; do
  out=$work/callgrind.out
  log=$(valgrind --tool=callgrind --cache-sim=$sim --callgrind-out-file="$out" \
    "$bin" bench --from "$FROM" --threads 1 --steps "$STEPS" ${BENCH_ARGS:-} 2>&1)
  total=$(grep -o 'refs: *[0-9,]*' <<<"$log" | head -1 | tr -dc 0-9)
  passes=$(callgrind_annotate --inclusive=yes --auto=no "$out" 2>/dev/null |
    awk '/Engine::(step|pair_forces|guard_and_commit|stability_sums|gather_walls_and_kick|rebuild_neighbours)$/ {
           gsub(",", "", $1); n = split($NF, a, "::"); name = a[n]
           # The first (largest) Engine::step is the whole step; the second
           # is pass 1, whose parallel loop is inlined into it.
           if (name == "step") name = (steps++ ? "kick_drift_and_walls" : "whole_step")
           printf " %s=%s", name, $1 }')
  misses=""
  if [ $sim = yes ]; then
    misses=" D1_misses=$(grep -o 'D1  misses: *[0-9,]*' <<<"$log" | tr -dc 0-9) LLd_misses=$(grep -o 'LLd misses: *[0-9,]*' <<<"$log" | tr -dc 0-9)"
  fi
  echo "$(basename "$bin") instructions=$total$passes$misses"
done
