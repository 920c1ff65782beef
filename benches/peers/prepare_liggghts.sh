#!/bin/bash
# Build the LIGGGHTS peer state from scratch into PEERDIR (default /tmp/peerbench):
# copy shared/bench, generate the packing and drum.stl, run the full deck (0.15 s settling + NROT
# rotations, niced, 2 ranks), turn the last dump into flow_state.data and measure the free-surface
# angle of the last 10 dumps (surface_angle.txt). Idempotent: does nothing if flow_state.data exists.
#
#   PEERDIR  : output dir (default /tmp/peerbench)
#   BENCHDIR : the reference decks (default: shared/bench beside the repo, else /work/shared/bench)
#   NROT     : rotations after settling (default 3.0; the last dump is then at ~3.02 rotations)
#   NP       : MPI ranks for the full run (default 2)
#   PYTHON   : python with numpy (default /usr/bin/python3, Debian's)
#   PEER_INSTALL=1 : apt-get install the missing Debian packages first
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
PEERDIR=${PEERDIR:-/tmp/peerbench}
if [ -z "${BENCHDIR:-}" ]; then
  if [ -d "$here/../../../shared/bench" ]; then BENCHDIR=$here/../../../shared/bench; else BENCHDIR=/work/shared/bench; fi
fi
NROT=${NROT:-3.0}
NP=${NP:-2}
PYTHON=${PYTHON:-/usr/bin/python3}

if [ -f "$PEERDIR/flow_state.data" ]; then
  echo "prepare_liggghts.sh: $PEERDIR/flow_state.data exists, nothing to do"
  exit 0
fi

missing=()
command -v liggghts >/dev/null || missing+=(liggghts)
command -v mpirun >/dev/null || missing+=(openmpi-bin)
"$PYTHON" -c 'import numpy' 2>/dev/null || missing+=(python3-numpy)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "${PEER_INSTALL:-0}" = 1 ]; then
    apt-get update && apt-get install -y "${missing[@]}"
  else
    echo "prepare_liggghts.sh: missing ${missing[*]}: apt-get install -y ${missing[*]} (or PEER_INSTALL=1)" >&2
    exit 1
  fi
fi
[ -f "$BENCHDIR/liggghts_drum.in" ] || { echo "prepare_liggghts.sh: no liggghts_drum.in in $BENCHDIR" >&2; exit 1; }

mkdir -p "$PEERDIR"
cp "$BENCHDIR"/* "$PEERDIR"/
chmod -R u+w "$PEERDIR"
cd "$PEERDIR"
rm -rf post
"$PYTHON" make_particles.py
"$PYTHON" make_drum_stl.py

mpi_root=()
[ "$(id -u)" = 0 ] && mpi_root=(--allow-run-as-root)
echo "prepare_liggghts.sh: full run (settling + $NROT rotations, np=$NP) in $PEERDIR, load $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s)
nice -n 19 mpirun "${mpi_root[@]}" -np "$NP" liggghts -in liggghts_drum.in -var nrot "$NROT" > out.txt 2> err.txt
grep -q "ROTATION DONE" out.txt || { echo "prepare_liggghts.sh: full run did not finish, see $PEERDIR/out.txt" >&2; exit 1; }
echo "prepare_liggghts.sh: full run took $(( $(date +%s) - start )) s"

mapfile -t dumps < <(ls post/dump.*.txt | sort -t. -k2 -n)
last=${dumps[-1]}
step=$(sed -n 2p "$last")
# dumps are at multiples of 4255 steps; rotation starts after 31915 settling steps of dt 4.7e-6
awk -v s="$step" 'BEGIN { printf "prepare_liggghts.sh: last dump %s = %.3f rotations\n", s, (s - 31915) * 4.7e-6 / 0.420796096949731 }'
"$PYTHON" dump2data.py "$last" flow_state.data.tmp
mv flow_state.data.tmp flow_state.data
"$PYTHON" surface_angle.py "${dumps[@]: -10}" | tee surface_angle.txt
echo "prepare_liggghts.sh: wrote $PEERDIR/flow_state.data"
