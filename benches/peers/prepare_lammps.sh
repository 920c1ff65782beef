#!/bin/bash
# Build the LAMMPS established-flow state of the benchmark drum from scratch, with the same
# generator and the same untimed settle + flow as prepare_liggghts.sh:
#
#   benches/peers/prepare_lammps.sh [WORKDIR]
#
# WORKDIR (default: a new mktemp -d "${TMPDIR:-/tmp}/lammps_peer.XXXXXX") must be new or empty;
# if it already holds flow_state.data the script does nothing. Everything it writes goes there:
# drum.in (a copy of lammps/drum.in), particles_init.{txt,data} (liggghts/make_particles.py, the
# packing LIGGGHTS starts from), the full run's out.txt, err.txt, log.prepare and
# post/dump.<step>.txt (every 0.02 s, ~43 MB), flow_state.data (LAMMPS write_data at the end of
# the flow: positions, velocities, spins, no contact history) and surface_angle.txt (free-surface
# angle of the last 10 dumps, liggghts/surface_angle.py). Nothing outside WORKDIR is written,
# nothing is deleted.
#
# The full run: TSETTLE s settling with the drum at rest, then rotation up to the step of the
# LIGGGHTS flow state (the last LIGGGHTS dump of TSETTLE + NROT rotations: 31915 + 270190 =
# 302105 steps = 3.018 rotations for the defaults), on NP ranks under nice -n 19.
#
#   NROT     : rotations after settling, as for prepare_liggghts.sh (default 3.0)
#   TSETTLE  : settling time in s (default 0.15; change only for quick checks of the script)
#   NP       : MPI ranks for the full run (default 2)
#   NEIGH    : LAMMPS neighbor style, bin (default, as LIGGGHTS) or multi
#   PYTHON   : python3 with numpy (default: python3 from PATH if it has numpy, else /usr/bin/python3)
#   PEER_INSTALL=1 : apt-get install missing Debian packages (lammps openmpi-bin python3-numpy)
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
. "$here/common.sh"
NROT=${NROT:-3.0}
TSETTLE=${TSETTLE:-0.15}
NP=${NP:-2}
NEIGH=${NEIGH:-bin}
export OMP_NUM_THREADS=1

work=$(peer_workdir lammps_peer "${1:-}")
if [ -f "$work/flow_state.data" ]; then
  echo "prepare_lammps.sh: $work/flow_state.data exists, nothing to do"
  exit 0
fi
peer_empty prepare_lammps.sh "$work"
peer_tools prepare_lammps.sh lmp lammps mpirun openmpi-bin
peer_mpirun

read -r nsettle nflow <<<"$(peer_flow_steps "$TSETTLE" "$NROT")"
cp "$here/lammps/drum.in" "$work/"
chmod u+w "$work/drum.in"
cd "$work"
"$PYTHON" "$here/liggghts/make_particles.py"

echo "prepare_lammps.sh: full run (settling $nsettle steps + $nflow rotating steps, np=$NP, neighbor $NEIGH) in $work, load $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s)
nice -n 19 "${MPIRUN[@]}" -np "$NP" lmp -in drum.in -log log.prepare -var init particles_init.data \
  -var nsettle "$nsettle" -var nflow "$nflow" -var ntime 0 -var ndump 4255 -var neigh "$NEIGH" \
  -var write 1 -var out flow_state.data.tmp > out.txt 2> err.txt || true
grep -q "FLOW STATE WRITTEN" out.txt || { echo "prepare_lammps.sh: full run did not finish, see $work/out.txt, err.txt" >&2; exit 1; }
echo "prepare_lammps.sh: full run took $(( $(date +%s) - start )) s"
grep -B1 "^Loop time" log.prepare | grep -v "^Loop\|^--" | awk '{ printf "prepare_lammps.sh: end of phase: step %s atoms %s rmax %s m zmax %s m\n", $1, $2, $5, $6 }'

mapfile -t dumps < <(ls post/dump.*.txt | sort -t. -k2 -n)
awk -v s="$(sed -n 2p "${dumps[-1]}")" -v n0="$nsettle" \
  'BEGIN { printf "prepare_lammps.sh: last dump at step %d = %.3f rotations\n", s, (s - n0) * 4.7e-6 / 0.420796096949731 }'
first=$(( ${#dumps[@]} > 10 ? ${#dumps[@]} - 10 : 0 ))   # the last 10 dumps
if "$PYTHON" "$here/liggghts/surface_angle.py" "${dumps[@]:first}" > surface_angle.txt; then
  cat surface_angle.txt
else
  echo "prepare_lammps.sh: warning: surface_angle.py failed, see $work/surface_angle.txt" >&2
fi
mv flow_state.data.tmp flow_state.data
echo "prepare_lammps.sh: wrote $work/flow_state.data"
