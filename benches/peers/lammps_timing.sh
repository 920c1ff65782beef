#!/bin/bash
# Time LAMMPS (Debian package lammps, 29 Sep 2021) on the benchmark drum from its
# established-flow state, at 1 and 2 MPI ranks, with the protocol of liggghts_timing.sh:
#
#   benches/peers/lammps_timing.sh [WORKDIR]
#
# WORKDIR holds the state made by prepare_lammps.sh (flow_state.data, drum.in). If it has no
# flow_state.data, prepare_lammps.sh WORKDIR is run first (untimed: 0.15 s settling + flow to
# the step of the LIGGGHTS flow state, 3.018 rotations; WORKDIR must then be new or empty).
# Without WORKDIR a new mktemp -d is used (so the state is built every time). Each call writes
# its runs and logs into a new WORKDIR/timing.XXXXXX and changes nothing else.
#
# Protocol per rank count: read flow_state.data (no contact history, as LIGGGHTS'), NWARM
# untimed steps with the drum turning, then NSTEPS timed steps (drum.in phases 2 and 3).
#
#   NSTEPS : timed steps per run (default 20000)
#   NWARM  : untimed steps before them (default 1000)
#   RANKS  : rank counts to time (default "1 2")
#   NEIGH  : LAMMPS neighbor style, bin (default, as LIGGGHTS) or multi
#   STATE  : time from this data file instead of WORKDIR/flow_state.data (e.g. the LIGGGHTS
#            flow_state.data, which has the same format), copied into the timing directory
#   (NROT, TSETTLE, NP, PYTHON, PEER_INSTALL are passed on to prepare_lammps.sh)
#
# stdout: exactly one line per rank count,
#   lammps ranks=<n> steps=<s> wall_s=<w> particle_steps_per_s=<value>
# (wall_s = LAMMPS "Loop time" of the timed run; particle_steps_per_s = atoms*steps/wall_s).
# Load averages and log locations go to stderr.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
. "$here/common.sh"
NSTEPS=${NSTEPS:-20000}
NWARM=${NWARM:-1000}
RANKS=${RANKS:-"1 2"}
NEIGH=${NEIGH:-bin}
ncpu=$(nproc)
export OMP_NUM_THREADS=1   # (nproc would report this)

work=$(peer_workdir lammps_peer "${1:-}")
if [ -z "${STATE:-}" ] && [ ! -f "$work/flow_state.data" ]; then
  echo "# lammps_timing: no $work/flow_state.data, running prepare_lammps.sh $work (untimed)" >&2
  "$here/prepare_lammps.sh" "$work" >&2
fi
for c in lmp mpirun; do
  command -v "$c" >/dev/null || { echo "lammps_timing.sh: $c not found (apt-get install -y lammps openmpi-bin)" >&2; exit 1; }
done
peer_mpirun

logdir=$(mktemp -d "$work/timing.XXXXXX")
if [ -n "${STATE:-}" ]; then
  cp "$STATE" "$logdir/flow_state.data"
  cp "$here/lammps/drum.in" "$logdir/drum.in"
else
  for f in drum.in flow_state.data; do
    [ -f "$work/$f" ] || { echo "lammps_timing.sh: $work/$f missing" >&2; exit 1; }
    ln -s "$work/$f" "$logdir/$f"
  done
fi
natoms=$(awk '$2 == "atoms" { print $1; exit }' "$logdir/flow_state.data")

echo "# lammps_timing: nproc=$ncpu WORKDIR=$work logs=$logdir steps=$NSTEPS warm=$NWARM neighbor=$NEIGH state=${STATE:-$work/flow_state.data}" >&2
for np in $RANKS; do
  log="log.time.np$np"
  echo "# lammps np=$np load before: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
  if ! (cd "$logdir" && "${MPIRUN[@]}" -np "$np" lmp -in drum.in -log "$log" \
          -var init flow_state.data -var nsettle 0 -var nflow "$NWARM" -var ntime "$NSTEPS" \
          -var neigh "$NEIGH" > "$log.stdout" 2> "$log.stderr"); then
    echo "lammps_timing.sh: LAMMPS failed at np=$np, see $logdir/$log*" >&2
    tail -20 "$logdir/$log.stderr" "$logdir/$log.stdout" >&2 || true
    exit 1
  fi
  grep -q "TIMED RUN START" "$logdir/$log" || { echo "lammps_timing.sh: no timed run in $logdir/$log" >&2; exit 1; }
  peer_loop_line lammps "$logdir/$log" "$natoms"
done
echo "# lammps load after: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
