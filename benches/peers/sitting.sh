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
. "$here/common.sh"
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
  "$DRUM" "${drum_args[@]}" | drum_result_lines | tee -a "$lines"
  "$here/liggghts_timing.sh" "$L" 2>/dev/null | tee -a "$lines"
  "$here/lammps_timing.sh" "$M" 2>/dev/null | tee -a "$lines"
done
echo "# medians over $ROUNDS rounds (particle-steps per second; min-max in brackets), then the best rounds"
python3 "$here/summarize.py" "$lines"
rm -f "$lines"
