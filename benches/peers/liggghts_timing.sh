#!/bin/bash
# Time LIGGGHTS 3.8.0 (Debian package) on the benchmark drum from its established-flow state,
# at 1 and 2 MPI ranks:
#
#   benches/peers/liggghts_timing.sh [WORKDIR]
#
# WORKDIR holds the state made by prepare_liggghts.sh (flow_state.data, drum.stl,
# liggghts_time.in). If it has no flow_state.data, prepare_liggghts.sh WORKDIR is run first
# (untimed: 0.15 s settling + 3 rotations, ~2 min; WORKDIR must then be new or empty). Without
# WORKDIR a new mktemp -d is used (so the state is built every time). Each call writes its
# runs and logs into a new WORKDIR/timing.XXXXXX and changes nothing else.
#
# Protocol per rank count: read flow_state.data (the LIGGGHTS dump at 3.018 rotations; no
# contact history), NWARM untimed steps, then NSTEPS timed steps (liggghts_time.in).
#
#   NSTEPS : timed steps per run (default 20000)
#   NWARM  : untimed steps before them (default 1000)
#   RANKS  : rank counts to time (default "1 2")
#   (NROT, TSETTLE, NP, PYTHON, PEER_INSTALL are passed on to prepare_liggghts.sh)
#
# stdout: exactly one line per rank count,
#   liggghts ranks=<n> steps=<s> wall_s=<w> particle_steps_per_s=<value>
# (wall_s = LIGGGHTS "Loop time" of the timed run; particle_steps_per_s = atoms*steps/wall_s).
# Load averages and log locations go to stderr.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
. "$here/common.sh"
NSTEPS=${NSTEPS:-20000}
NWARM=${NWARM:-1000}
RANKS=${RANKS:-"1 2"}

work=$(peer_workdir liggghts_peer "${1:-}")
if [ ! -f "$work/flow_state.data" ]; then
  echo "# liggghts_timing: no $work/flow_state.data, running prepare_liggghts.sh $work (untimed)" >&2
  "$here/prepare_liggghts.sh" "$work" >&2
fi
for f in drum.stl liggghts_time.in flow_state.data; do
  [ -f "$work/$f" ] || { echo "liggghts_timing.sh: $work/$f missing" >&2; exit 1; }
done
for c in liggghts mpirun; do
  command -v "$c" >/dev/null || { echo "liggghts_timing.sh: $c not found (apt-get install -y liggghts openmpi-bin)" >&2; exit 1; }
done
peer_mpirun
natoms=$(awk '$2 == "atoms" { print $1; exit }' "$work/flow_state.data")

logdir=$(mktemp -d "$work/timing.XXXXXX")
# liggghts_time.in opens drum.stl relative to the cwd; the state files stay untouched
for f in drum.stl liggghts_time.in flow_state.data; do ln -s "$work/$f" "$logdir/$f"; done

echo "# liggghts_timing: nproc=$(nproc) WORKDIR=$work logs=$logdir steps=$NSTEPS warm=$NWARM" >&2
for np in $RANKS; do
  log="log.time.np$np"
  echo "# liggghts np=$np load before: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
  if ! (cd "$logdir" && "${MPIRUN[@]}" -np "$np" liggghts -in liggghts_time.in -log "$log" \
          -var state flow_state.data -var nwarm "$NWARM" -var ntime "$NSTEPS" \
          > "$log.stdout" 2> "$log.stderr"); then
    echo "liggghts_timing.sh: LIGGGHTS failed at np=$np, see $logdir/$log*" >&2
    tail -20 "$logdir/$log.stderr" "$logdir/$log.stdout" >&2 || true
    exit 1
  fi
  grep -q "TIMED RUN START" "$logdir/$log" || { echo "liggghts_timing.sh: no timed run in $logdir/$log" >&2; exit 1; }
  peer_loop_line liggghts "$logdir/$log" "$natoms"
done
echo "# liggghts load after: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
