#!/bin/bash
# A benchmark sitting of the wet `paper` flow: drum and LIGGGHTS timed from one and the same
# wetted drum checkpoint, in interleaved rounds, then medians and ratios (summarize.py).
#
#   benches/peers/wet_sitting.sh CKPT WORKDIR [ROUNDS]
#
# CKPT is a drum checkpoint after the wetting (e.g. a `paper` run's, or one continued from it
# with `drum resume --dt`). WORKDIR receives LIGGGHTS' inputs, made from CKPT by
# liggghts/checkpoint2wet.py unless it already holds wet_state.data (then CKPT must be the
# checkpoint it was made from), and one timing.XXXXXX directory of logs per call. ROUNDS default 3.
# Both codes time the checkpoint's own dt. LIGGGHTS integrates the paper's constant dashpots
# explicitly, and is stable only at a dt about 5 times below the 2.5e-8 s that drum's dashpot
# sweep runs (benches/peers/README.md, "The wet comparison"): give it a checkpoint at such a dt,
# made under the sweep so that drum scales nothing either, e.g.
#   drum resume WETTED.h5 --dt 5e-9 --guard dashpot_sweep --until-rotation R --checkpoint-every 100steps
# Environment:
#   DRUM    : the drum binary (default target/release/drum)
#   PYTHON  : a python3 with h5py and numpy for the conversion (default the repository's .venv)
#   NSTEPS  : timed steps per run, both codes (default 5000); NWARM untimed LIGGGHTS steps
#             before them (default 500: it starts without contact history)
#   THREADS : thread/rank counts (default "1 2")
# stdout: every result line as it comes, then the summary. Run on an otherwise idle machine.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
. "$here/common.sh"
CKPT=${1:?usage: wet_sitting.sh CKPT WORKDIR [ROUNDS]}
WORK=${2:?usage: wet_sitting.sh CKPT WORKDIR [ROUNDS]}
ROUNDS=${3:-3}
DRUM=${DRUM:-$here/../../target/release/drum}
PYTHON=${PYTHON:-$here/../../.venv/bin/python}
NSTEPS=${NSTEPS:-5000}
NWARM=${NWARM:-500}
THREADS=${THREADS:-"1 2"}
for c in liggghts mpirun; do
  command -v "$c" >/dev/null || { echo "wet_sitting.sh: $c not found (apt-get install -y liggghts openmpi-bin)" >&2; exit 1; }
done
work=$(peer_workdir liggghts_wet "$WORK")
if [ ! -f "$work/wet_state.data" ]; then
  peer_empty wet_sitting.sh "$work"
  "$PYTHON" "$here/liggghts/checkpoint2wet.py" "$CKPT" "$work" "$DRUM" >&2
  cp "$here/liggghts/liggghts_wet_time.in" "$work/"
fi
natoms=$(awk '$2 == "atoms" { print $1; exit }' "$work/wet_state.data")
peer_mpirun
logdir=$(mktemp -d "$work/timing.XXXXXX")
for f in wet_state.data drum.stl wet_params.in wet_group.in liggghts_wet_time.in; do
  ln -s "$work/$f" "$logdir/$f"
done
lines=$logdir/results.txt
echo "# wet sitting: $(date -u +%FT%TZ), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), drum $("$DRUM" --version 2>/dev/null || echo '?'), commit $(git -C "$here" rev-parse --short HEAD 2>/dev/null || echo '?'), from $CKPT"
for round in $(seq 1 "$ROUNDS"); do
  echo "# round $round"
  "$DRUM" bench --from "$CKPT" --threads "$(tr ' ' ',' <<<"$THREADS")" --steps "$NSTEPS" \
    | awk '/^threads=/ { print "drum ranks=" substr($1, 9) " " $NF }' | tee -a "$lines"
  for np in $THREADS; do
    log=log.r$round.np$np
    (cd "$logdir" && "${MPIRUN[@]}" -np "$np" liggghts -in liggghts_wet_time.in -log "$log" \
       -var nwarm "$NWARM" -var ntime "$NSTEPS" > "$log.stdout" 2> "$log.stderr") \
      || { echo "wet_sitting.sh: LIGGGHTS failed at np=$np, see $logdir/$log*" >&2; exit 1; }
    # The kinetic energy at the start and the end of the timed run, so that a run that
    # blew up (the explicit dashpots above their stable dt) shows.
    awk '/TIMED RUN START/ { t = 1 } t && NF == 4 && $1 ~ /^[0-9]+$/ && $2 ~ /^[0-9]+$/ { if (!s) s = $3; e = $3 }
         END { printf "# liggghts np=%s kinetic energy [J] %s -> %s over the timed run\n", np, s, e }' \
      np="$np" "$logdir/$log" >&2
    peer_loop_line liggghts "$logdir/$log" "$natoms" | tee -a "$lines"
  done
done
echo "# medians over $ROUNDS rounds (particle-steps per second; min-max in brackets), then the best rounds"
python3 "$here/summarize.py" "$lines"
