#!/bin/bash
# One benchmark sitting: drum, LIGGGHTS and LAMMPS timed on the bench drum in interleaved
# rounds, then the medians per code and thread/rank count and the ratios drum/peer.
#
#   benches/peers/sitting.sh LIGGGHTS_WORKDIR LAMMPS_WORKDIR [ROUNDS]
#
# The two work directories are those of prepare_liggghts.sh / prepare_lammps.sh (made first
# if they hold no flow_state.data). ROUNDS default 3. Prints the medians and, as a second
# estimate less hostage to the host, each code's best round. Environment:
#   DRUM       : the drum binary (default target/release/drum)
#   DRUM_FROM  : a drum checkpoint to time from (e.g. a bench-liggghts run's rot_0003.h5, the
#                flow state after 3 rotations as the peers'); without it `drum bench` pours,
#                settles and warms 3 rotations itself, untimed, every round
#   NSTEPS     : timed steps per run, all codes (default 20000); THREADS (default "1 2")
# stdout: every result line as it comes, then a summary table. Run on an otherwise idle machine.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
L=${1:?usage: sitting.sh LIGGGHTS_WORKDIR LAMMPS_WORKDIR [ROUNDS]}
M=${2:?usage: sitting.sh LIGGGHTS_WORKDIR LAMMPS_WORKDIR [ROUNDS]}
ROUNDS=${3:-3}
DRUM=${DRUM:-$here/../../target/release/drum}
NSTEPS=${NSTEPS:-20000}
THREADS=${THREADS:-"1 2"}
export NSTEPS RANKS="$THREADS"
lines=$(mktemp)
drum_args=(bench --threads "$(tr ' ' ',' <<<"$THREADS")" --steps "$NSTEPS")
if [ -n "${DRUM_FROM:-}" ]; then drum_args+=(--from "$DRUM_FROM"); else drum_args+=(--warm-rotations 3); fi
echo "# sitting: $(date -u +%FT%TZ), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), drum $("$DRUM" --version 2>/dev/null || echo '?'), commit $(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo '?')"
for round in $(seq 1 "$ROUNDS"); do
  echo "# round $round"
  "$DRUM" "${drum_args[@]}" | awk '/^threads=/ { print "drum ranks=" substr($1, 9) " " $NF }' | tee -a "$lines"
  "$here/liggghts_timing.sh" "$L" 2>/dev/null | tee -a "$lines"
  "$here/lammps_timing.sh" "$M" 2>/dev/null | tee -a "$lines"
done
echo "# medians over $ROUNDS rounds (particle-steps per second; min-max in brackets), then the best rounds"
python3 - "$lines" <<'PY'
import re, sys, statistics
rows = {}
for line in open(sys.argv[1]):
    m = re.match(r"(\w+) ranks=(\d+).*particle_steps_per_s=([0-9.eE+-]+)", line)
    if m:
        rows.setdefault((m[1], int(m[2])), []).append(float(m[3]))
med = {k: statistics.median(v) for k, v in rows.items()}
print("| code | threads/ranks | median | range | drum / code |")
print("|---|---|---|---|---|")
for (code, n), v in sorted(rows.items(), key=lambda kv: (kv[0][1], kv[0][0])):
    ratio = med.get(("drum", n), float("nan")) / med[(code, n)]
    print(f"| {code} | {n} | {med[(code, n)]:.3e} | {min(v):.3e}-{max(v):.3e} | {ratio:.2f} |")
def two_over_one(stat, label):
    for code in sorted({c for c, _ in rows}):
        if (code, 1) in stat and (code, 2) in stat:
            print(f"{code}: {label} = {stat[(code, 2)] / stat[(code, 1)]:.2f}")
two_over_one(med, "2 over 1")
# The host's noise only ever slows a round (other tenants' cache and memory
# traffic), so each code's fastest round is a second estimate of its speed,
# less hostage to the host than the median; both are printed, neither chosen.
best = {k: max(v) for k, v in rows.items()}
for (code, n) in sorted(best, key=lambda k: (k[1], k[0])):
    if code != "drum" and ("drum", n) in best:
        print(f"best rounds, {n} thread(s)/rank(s): drum / {code} = {best[('drum', n)] / best[(code, n)]:.2f}")
two_over_one(best, "best 2 over best 1")
PY
rm -f "$lines"
