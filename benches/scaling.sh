#!/bin/bash
# Per-particle throughput of a 100,000-particle bench drum (LARGE: benches/bench-100k.toml,
# the bench bed scaled up by 2.71, or benches/bench-100k-long.toml, grown along the axis only)
# against the 5000-particle one (the `bench-liggghts` preset), at the same flow stage: each is
# poured, settled, spun up and turned WARM_ROTATIONS untimed by `drum bench`, then timed, or
# timed from the checkpoints SMALL_FROM / LARGE_FROM. Prints each bench's result lines, then
# per thread count the ratio (particle-steps/s of 100,000) / (that of 5000) and each drum's
# peak memory per particle, the pairs per particle of each drum and the ratio of
# contact-steps per second (the isotropic 100,000-particle bed holds more contacts per
# particle). Give both the same number of steps where the flow changes fast (spin-up).
# Issue #13 asks for a particle-step ratio of at least 0.8.
#
#   benches/scaling.sh [WARM_ROTATIONS] [OUT_DIR]
#
# WARM_ROTATIONS default 0.1 (the spin-up flow of the 2026-12-15 figures); OUT_DIR
# (default a new temporary directory) receives small.json, large.json (`drum bench --json`)
# and small.log, large.log.
# Environment: DRUM (default target/release/drum), THREADS (default "1,2"),
# STEPS_SMALL (default 10000), STEPS_LARGE (default 1000), LARGE (the large drum's config,
# default benches/bench-100k.toml; benches/bench-100k-long.toml grows the drum along its axis
# only, keeping the bench bed's depth), SMALL_FROM / LARGE_FROM (checkpoints to time from
# instead of pouring: e.g. both at the same step after spin-up, `drum run CONFIG
# --checkpoint-every 6070steps --rotations 0.07`). The untimed pour of 100,000 particles
# dominates the cost (about 35 minutes of one core in 2026-12). Run it on an otherwise idle
# machine.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
WARM=${1:-0.1}
OUT=${2:-$(mktemp -d)}
DRUM=${DRUM:-$here/../target/release/drum}
LARGE=${LARGE:-$here/bench-100k.toml}
THREADS=${THREADS:-1,2}
mkdir -p "$OUT"
echo "# scaling: $(date -u +%FT%TZ), $(nproc) cores, drum $("$DRUM" --version), commit $(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo '?'), large $LARGE, warm $WARM rotations (SMALL_FROM=${SMALL_FROM:-} LARGE_FROM=${LARGE_FROM:-}), out $OUT"
# Each drum from its checkpoint when one is given (SMALL_FROM, LARGE_FROM), else poured,
# settled, spun up and warmed WARM rotations here.
if [ -n "${SMALL_FROM:-}" ]; then small=(--from "$SMALL_FROM"); else small=(--preset bench-liggghts --warm-rotations "$WARM"); fi
if [ -n "${LARGE_FROM:-}" ]; then large=(--from "$LARGE_FROM"); else large=(--config "$LARGE" --warm-rotations "$WARM"); fi
"$DRUM" bench "${small[@]}" --threads "$THREADS" \
  --steps "${STEPS_SMALL:-10000}" --json "$OUT/small.json" | tee "$OUT/small.log" | grep -E '^threads=|phases|memory'
"$DRUM" bench "${large[@]}" --threads "$THREADS" \
  --steps "${STEPS_LARGE:-1000}" --json "$OUT/large.json" | tee "$OUT/large.log" | grep -E '^threads=|phases|memory'
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
docs = {name: json.load(open(f"{out}/{name}.json")) for name in ("small", "large")}
def speeds(name):
    return {r["threads"]: r["particle_steps_per_s"] for r in docs[name]["results"]}
def memory(name):
    d = docs[name]
    return d["peak_resident_bytes"] / d["particles"] if d["peak_resident_bytes"] else float("nan")
def per_particle(name, key):
    values = [r.get(key) for r in docs[name]["results"]]
    return values[0] if values and values[0] is not None else float("nan")
small, large = speeds("small"), speeds("large")
for t in sorted(small):
    if t in large:
        print(f"threads={t}: 5000 {small[t]:.3e}, 100000 {large[t]:.3e} particle-steps/s, ratio {large[t] / small[t]:.3f}")
# The isotropic larger bed is denser (more contacts per particle), so its particle-steps
# cost more work: the ratio per interacting pair says how much of the gap is that.
contacts = {name: per_particle(name, "interacting_pairs_per_particle") for name in docs}
candidates = {name: per_particle(name, "candidate_pairs_per_particle") for name in docs}
print(f"per particle: 5000 {candidates['small']:.3f} candidate and {contacts['small']:.3f} interacting pairs, "
      f"100000 {candidates['large']:.3f} and {contacts['large']:.3f}")
for t in sorted(small):
    if t in large:
        per_contact = (large[t] * contacts["large"]) / (small[t] * contacts["small"])
        print(f"threads={t}: ratio per interacting pair (contact-steps/s) {per_contact:.3f}")
print(f"peak resident memory per particle (whole process): 5000 {memory('small'):.0f} B, 100000 {memory('large'):.0f} B")
PY
