#!/bin/bash
# A benchmark sitting of the wet `paper` flow: drum and LIGGGHTS timed from one and the same
# wetted drum checkpoint, in interleaved rounds, then medians and ratios (summarize.py).
#
#   benches/peers/wet_sitting.sh CKPT WORKDIR [ROUNDS]
#
# CKPT is a drum checkpoint after the wetting (e.g. a `paper` run's, or one continued from it
# with `drum resume --dt`). WORKDIR receives LIGGGHTS' inputs, made from CKPT by
# liggghts/checkpoint2wet.py unless it already holds them (then they must have been made from
# CKPT: its state_blake3 is checked), and one timing.XXXXXX directory of logs per call.
# ROUNDS default 3.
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
[ -x "$DRUM" ] || { echo "wet_sitting.sh: no drum binary at $DRUM (cargo build --release, or set DRUM)" >&2; exit 1; }
"$PYTHON" -c 'import h5py, numpy' 2>/dev/null \
  || { echo "wet_sitting.sh: $PYTHON lacks h5py or numpy (set PYTHON, or make the repository's .venv)" >&2; exit 1; }
ckpt_hash=$("$PYTHON" -c 'import h5py, sys; h = h5py.File(sys.argv[1], "r").attrs["state_blake3"]; print(h.decode() if isinstance(h, bytes) else h)' "$CKPT")
work=$(peer_workdir liggghts_wet "$WORK")
if [ ! -f "$work/wet_state.data" ]; then
  # (checkpoint2wet.py writes wet_state.data last, so its presence means a whole conversion.)
  peer_empty wet_sitting.sh "$work" wet_state.data
  cp "$here/liggghts/liggghts_wet_time.in" "$work/"
  "$PYTHON" "$here/liggghts/checkpoint2wet.py" "$CKPT" "$work" "$DRUM" >&2
fi
for f in wet_state.data drum.stl wet_params.in wet_group.in liggghts_wet_time.in; do
  [ -f "$work/$f" ] || { echo "wet_sitting.sh: $work/$f missing (an incomplete conversion?); give a new directory" >&2; exit 1; }
done
grep -q "^# state_blake3 $ckpt_hash\$" "$work/wet_params.in" \
  || { echo "wet_sitting.sh: $work was made from another checkpoint than $CKPT (state_blake3 differs); give a new directory" >&2; exit 1; }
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
    | drum_result_lines | tee -a "$lines"
  for np in $THREADS; do
    log=log.r$round.np$np
    (cd "$logdir" && "${MPIRUN[@]}" -np "$np" liggghts -in liggghts_wet_time.in -log "$log" \
       -var nwarm "$NWARM" -var ntime "$NSTEPS" > "$log.stdout" 2> "$log.stderr") \
      || { echo "wet_sitting.sh: LIGGGHTS failed at np=$np, see $logdir/$log*" >&2; exit 1; }
    # The kinetic energy at the start and the end of the timed run, so that a run that
    # blew up (the explicit dashpots above their stable dt) shows.
    # (thermo: step atoms ke liquid cpu; compare the rank counts: the same state should give
    # about the same energies and the same total liquid.)
    awk '!t && NF == 5 && $1 ~ /^[0-9]+$/ && $2 ~ /^[0-9]+$/ { if (!s0) { s0 = $3; l0 = $4 } }
         /TIMED RUN START/ { t = 1 } t && NF == 5 && $1 ~ /^[0-9]+$/ && $2 ~ /^[0-9]+$/ { if (!s) s = $3; e = $3; l = $4 }
         END { printf "# liggghts np=%s kinetic energy [J] %s at the start, %s -> %s over the timed run; total liquid content %s -> %s\n", np, s0, s, e, l0, l }' \
      np="$np" "$logdir/$log"
    peer_loop_line liggghts "$logdir/$log" "$natoms" | tee -a "$lines"
  done
done
echo "# medians over $ROUNDS rounds (particle-steps per second; min-max in brackets), then the best rounds"
python3 "$here/summarize.py" "$lines"
