#!/bin/bash
# Build the LIGGGHTS established-flow state of the benchmark drum from scratch:
#
#   benches/peers/prepare_liggghts.sh [WORKDIR]
#
# WORKDIR (default: a new mktemp -d "${TMPDIR:-/tmp}/liggghts_peer.XXXXXX") must be new or empty;
# if it already holds flow_state.data the script does nothing. Everything it writes goes there:
# the decks it runs (copies of liggghts/*.in), particles_init.{txt,data} and drum.stl (made by
# liggghts/make_particles.py and liggghts/make_drum_stl.py), the full run's out.txt, err.txt,
# log.lammps and post/dump.<step>.txt (every 0.02 s, ~43 MB), flow_state.data (the last dump,
# converted by liggghts/dump2data.py) and surface_angle.txt (free-surface angle of the last 10
# dumps, liggghts/surface_angle.py). Nothing outside WORKDIR is written, nothing is deleted.
#
# The full run is liggghts/liggghts_drum.in: TSETTLE s settling at rest, then NROT rotations
# (0.15 s + 3.0 rotations = 304235 steps, about 2 min on 2 idle cores); the last dump is at step
# 302105 (3.018 rotations). With 2 ranks the result is bit-for-bit reproducible.
#
#   NROT     : rotations after settling (default 3.0)
#   TSETTLE  : settling time in s (default 0.15; change only for quick checks of the script)
#   NP       : MPI ranks for the full run (default 2)
#   PYTHON   : python3 with numpy (default: python3 from PATH if it has numpy, else /usr/bin/python3)
#   PEER_INSTALL=1 : apt-get install missing Debian packages (liggghts openmpi-bin python3-numpy)
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
. "$here/common.sh"
src=$here/liggghts
NROT=${NROT:-3.0}
TSETTLE=${TSETTLE:-0.15}
NP=${NP:-2}

work=$(peer_workdir liggghts_peer "${1:-}")
if [ -f "$work/flow_state.data" ]; then
  echo "prepare_liggghts.sh: $work/flow_state.data exists, nothing to do"
  exit 0
fi
peer_empty prepare_liggghts.sh "$work"
peer_tools prepare_liggghts.sh liggghts liggghts mpirun openmpi-bin
peer_mpirun

read -r nsettle nflow <<<"$(peer_flow_steps "$TSETTLE" "$NROT")"
cp "$src/liggghts_drum.in" "$src/liggghts_time.in" "$work/"
chmod u+w "$work"/*.in
cd "$work"
"$PYTHON" "$src/make_particles.py"
"$PYTHON" "$src/make_drum_stl.py"

echo "prepare_liggghts.sh: full run (settling $TSETTLE s + $NROT rotations, np=$NP) in $work, load $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s)
nice -n 19 "${MPIRUN[@]}" -np "$NP" liggghts -in liggghts_drum.in -var nrot "$NROT" -var tsettle "$TSETTLE" \
  > out.txt 2> err.txt || true
grep -q "ROTATION DONE" out.txt || { echo "prepare_liggghts.sh: full run did not finish, see $work/out.txt, err.txt" >&2; exit 1; }
echo "prepare_liggghts.sh: full run took $(( $(date +%s) - start )) s"

mapfile -t dumps < <(ls post/dump.*.txt | sort -t. -k2 -n)
last=${dumps[-1]}
step=$(sed -n 2p "$last")
[ "$step" = $(( nsettle + nflow )) ] || echo "prepare_liggghts.sh: warning: last dump at step $step, expected $(( nsettle + nflow ))" >&2
awk -v s="$step" -v n0="$nsettle" \
  'BEGIN { printf "prepare_liggghts.sh: last dump at step %d = %.3f rotations\n", s, (s - n0) * 4.7e-6 / 0.420796096949731 }'
"$PYTHON" "$src/dump2data.py" "$last" flow_state.data.tmp
first=$(( ${#dumps[@]} > 10 ? ${#dumps[@]} - 10 : 0 ))   # the last 10 dumps
if "$PYTHON" "$src/surface_angle.py" "${dumps[@]:first}" > surface_angle.txt; then
  cat surface_angle.txt
else
  echo "prepare_liggghts.sh: warning: surface_angle.py failed, see $work/surface_angle.txt" >&2
fi
mv flow_state.data.tmp flow_state.data
echo "prepare_liggghts.sh: wrote $work/flow_state.data"
