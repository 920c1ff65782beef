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
# The host's speed can change by a third within seconds, and the small drum's runs are short:
# with ROUNDS=N (default 1) each round times the small drum, the large one, then the small one
# again, and takes the large drum's speed over the mean of the two small runs around it; the
# ratio reported is the median over the rounds (each round's is printed too). Rounds are worth
# it only with SMALL_FROM and LARGE_FROM (else every round pours 100,000 particles again).
#
#   benches/scaling.sh [WARM_ROTATIONS] [OUT_DIR]
#
# WARM_ROTATIONS default 0.1 (the spin-up flow of the 2026-12-15 figures); OUT_DIR
# (default a new temporary directory) receives small.json, large.json (`drum bench --json`)
# and small.log, large.log.
# Environment: DRUM (default target/release/drum), THREADS (default "1,2"),
# STEPS_SMALL (default 10000), STEPS_LARGE (default 1000), ROUNDS (default 1), LARGE (the large drum's config,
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
ROUNDS=${ROUNDS:-1}
bench_small() {
  "$DRUM" bench "${small[@]}" --threads "$THREADS" \
    --steps "${STEPS_SMALL:-10000}" --json "$OUT/$1.json" | tee "$OUT/$1.log" | grep -E '^threads=|phases|memory'
}
# Round r: small_r (before), large_r, and from 2 rounds on small_r_after; round 1's runs are
# also small.json and large.json. With one round the large drum is not bracketed.
for r in $(seq "$ROUNDS"); do
  bench_small "small_$r"
  "$DRUM" bench "${large[@]}" --threads "$THREADS" \
    --steps "${STEPS_LARGE:-1000}" --json "$OUT/large_$r.json" | tee "$OUT/large_$r.log" | grep -E '^threads=|phases|memory'
  if [ "$ROUNDS" -gt 1 ]; then bench_small "small_${r}_after"; fi
done
cp "$OUT/small_1.json" "$OUT/small.json"; cp "$OUT/large_1.json" "$OUT/large.json"
python3 - "$OUT" "$ROUNDS" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def load(name):
    return json.load(open(f"{out}/{name}.json"))
docs = {"small": load("small"), "large": load("large")}
def speeds_of(doc):
    return {r["threads"]: r["particle_steps_per_s"] for r in doc["results"]}
def speeds(name):
    return speeds_of(docs[name])
if rounds > 1:
    # Each round's large drum over the mean of the small runs before and after it.
    ratios = {}
    for r in range(1, rounds + 1):
        before, after = speeds_of(load(f"small_{r}")), speeds_of(load(f"small_{r}_after"))
        large_r = speeds_of(load(f"large_{r}"))
        for t in sorted(large_r):
            if t in before and t in after:
                mean = (before[t] + after[t]) / 2
                ratios.setdefault(t, []).append(large_r[t] / mean)
                print(f"round {r} threads={t}: 5000 {before[t]:.3e} and {after[t]:.3e}, "
                      f"100000 {large_r[t]:.3e}, ratio {large_r[t] / mean:.3f}")
    for t, rs in sorted(ratios.items()):
        print(f"threads={t}: median ratio over {len(rs)} rounds {statistics.median(rs):.3f} "
              f"(range {min(rs):.3f}-{max(rs):.3f})")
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
