#!/bin/bash
# Time LIGGGHTS 3.8.0 (Debian package) on the benchmark drum from an established-flow state,
# at 1 and 2 MPI ranks, like shared/bench/bench_timing.sh does.
#
#   PEERDIR : dir with drum.stl, liggghts_time.in, flow_state.data (default /tmp/peerbench;
#             prepare_liggghts.sh makes it)
#   NSTEPS  : timed steps per run (default 20000); NWARM untimed warm-up steps first (default 1000)
#   RANKS   : rank counts to time (default "1 2")
#   LOGDIR  : where the runs and their logs go (default: a new /tmp/liggghts_timing.XXXXXX)
#
# stdout: exactly one line per rank count,
#   liggghts ranks=<n> steps=<s> wall_s=<w> particle_steps_per_s=<value>
# (wall_s = LIGGGHTS "Loop time" of the timed run; particle_steps_per_s = atoms*steps/wall_s).
# Load average and log locations go to stderr.
set -euo pipefail

PEERDIR=${PEERDIR:-/tmp/peerbench}
NSTEPS=${NSTEPS:-20000}
NWARM=${NWARM:-1000}
RANKS=${RANKS:-"1 2"}

for f in drum.stl liggghts_time.in flow_state.data; do
  if [ ! -f "$PEERDIR/$f" ]; then
    echo "liggghts_timing.sh: $PEERDIR/$f missing (run prepare_liggghts.sh first)" >&2
    exit 1
  fi
done
for c in liggghts mpirun; do
  command -v "$c" >/dev/null || { echo "liggghts_timing.sh: $c not found (apt-get install -y liggghts openmpi-bin)" >&2; exit 1; }
done

PEERDIR=$(cd "$PEERDIR" && pwd)
LOGDIR=${LOGDIR:-$(mktemp -d /tmp/liggghts_timing.XXXXXX)}
mkdir -p "$LOGDIR"
# run in LOGDIR (liggghts_time.in opens drum.stl relative to the cwd), PEERDIR stays untouched
for f in drum.stl liggghts_time.in flow_state.data; do ln -sf "$PEERDIR/$f" "$LOGDIR/$f"; done

mpi_root=()
[ "$(id -u)" = 0 ] && mpi_root=(--allow-run-as-root)

echo "# liggghts_timing: nproc=$(nproc) PEERDIR=$PEERDIR LOGDIR=$LOGDIR steps=$NSTEPS warm=$NWARM" >&2
for np in $RANKS; do
  log="log.time.np$np"
  echo "# np=$np load before: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
  if ! (cd "$LOGDIR" && mpirun "${mpi_root[@]}" -np "$np" liggghts -in liggghts_time.in -log "$log" \
          -var state flow_state.data -var nwarm "$NWARM" -var ntime "$NSTEPS" \
          > "$log.stdout" 2> "$log.stderr"); then
    echo "liggghts_timing.sh: LIGGGHTS failed at np=$np, see $LOGDIR/$log*" >&2
    tail -20 "$LOGDIR/$log.stderr" "$LOGDIR/$log.stdout" >&2 || true
    exit 1
  fi
  # "Loop time of <wall> on <np> procs for <steps> steps with <atoms> atoms" of the timed (last) run
  loop=$(grep "^Loop time" "$LOGDIR/$log" | tail -1)
  [ -n "$loop" ] || { echo "liggghts_timing.sh: no Loop time in $LOGDIR/$log" >&2; exit 1; }
  read -r wall procs steps atoms <<<"$(awk '{print $4, $6, $9, $12}' <<<"$loop")"
  [ "$atoms" = 5000 ] || echo "# warning: np=$np ended with $atoms atoms (lost particles?)" >&2
  awk -v np="$procs" -v s="$steps" -v w="$wall" -v n="$atoms" \
    'BEGIN { printf "liggghts ranks=%d steps=%d wall_s=%.3f particle_steps_per_s=%.4e\n", np, s, w, n * s / w }'
done
echo "# load after: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
