# Helpers shared by the peer scripts (sourced, not run). Bash.
# Nothing here reads outside the repository except the tools found on PATH.

# peer_python: set PYTHON to a python3 with numpy: $PYTHON if set (and only it), else python3
# from PATH, else Debian's /usr/bin/python3 (package python3-numpy). Returns 1 if none has numpy.
peer_python() {
  local c cands=(python3 /usr/bin/python3)
  [ -n "${PYTHON:-}" ] && cands=("$PYTHON")
  for c in "${cands[@]}"; do
    if command -v "$c" >/dev/null 2>&1 && "$c" -c 'import numpy' 2>/dev/null; then
      PYTHON=$c
      return 0
    fi
  done
  return 1
}

# peer_tools <who> <program> <package> [<program> <package> ...]: check the programs (and a
# python with numpy); with PEER_INSTALL=1 apt-get install the missing Debian packages, else fail.
peer_tools() {
  local who=$1; shift
  local missing=()
  while [ $# -ge 2 ]; do
    command -v "$1" >/dev/null 2>&1 || missing+=("$2")
    shift 2
  done
  peer_python || missing+=(python3-numpy)
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "${PEER_INSTALL:-0}" = 1 ]; then
    apt-get update && apt-get install -y "${missing[@]}"
    peer_python || { echo "$who: no python3 with numpy even after installing python3-numpy" >&2; return 1; }
  else
    echo "$who: missing ${missing[*]}: apt-get install -y ${missing[*]} (or rerun with PEER_INSTALL=1)" >&2
    return 1
  fi
}

# peer_mpirun: the mpirun command (with --allow-run-as-root when running as root), in array MPIRUN
peer_mpirun() {
  MPIRUN=(mpirun)
  if [ "$(id -u)" = 0 ]; then MPIRUN+=(--allow-run-as-root); fi
}

# peer_workdir <prefix> [<dir>]: print the absolute work dir: <dir> (created if missing) or a
# new mktemp -d under ${TMPDIR:-/tmp}
peer_workdir() {
  local d
  if [ -n "${2:-}" ]; then
    mkdir -p "$2"
    d=$2
  else
    d=$(mktemp -d "${TMPDIR:-/tmp}/$1.XXXXXX")
  fi
  (cd "$d" && pwd)
}

# peer_empty <who> <dir> [<marker>]: fail unless <dir> is empty (the scripts never overwrite or
# delete files they did not create); <marker> (default flow_state.data) is the file whose
# absence means the state was not completed
peer_empty() {
  if [ -n "$(ls -A "$2")" ]; then
    echo "$1: $2 is not empty and has no ${3:-flow_state.data} (an interrupted run?);" \
         "give a new or empty directory (nothing is deleted or overwritten)" >&2
    return 1
  fi
}

# peer_flow_steps <tsettle> <nrot>: print "nsettle nflow": the settling steps and the rotation
# steps to the last dump of liggghts_drum.in (dumps every round(0.02/dt) steps from step 0; the
# rotation runs ceil(round(nrot*T/dt)/nsnap) chunks of nsnap steps) -- the state that
# prepare_liggghts.sh turns into flow_state.data. Defaults 0.15 s, 3.0 -> "31915 270190".
peer_flow_steps() {
  awk -v ts="$1" -v nr="$2" 'function rnd(x) { return int(x + 0.5) }
    BEGIN {
      dt = 4.7e-6; omega = sqrt(2 * 9.81 * 0.5 / 0.044); period = 2 * atan2(0, -1) / omega
      nsettle = rnd(ts / dt); nsnap = rnd(0.02 / dt); nrs = rnd(nr * period / dt)
      nchunks = int(nrs / nsnap); if (nchunks * nsnap < nrs) nchunks++
      total = nsettle + nchunks * nsnap
      last = int(total / nsnap) * nsnap
      if (last <= nsettle) { print "peer_flow_steps: no dump after settling" > "/dev/stderr"; exit 1 }
      printf "%d %d\n", nsettle, last - nsettle
    }'
}

# drum_result_lines: read `drum bench` output on stdin, print one `drum ranks=<t>
# particle_steps_per_s=<value>` line per thread count (the format summarize.py reads)
drum_result_lines() {
  awk '/^threads=/ { print "drum ranks=" substr($1, 9) " " $NF }'
}

# peer_loop_line <code> <log> <expected atoms>: print the result line of the last
# "Loop time of <wall> on <np> procs for <steps> steps with <atoms> atoms" in <log>
peer_loop_line() {
  local loop wall procs steps atoms
  loop=$(grep "^Loop time" "$2" | tail -1)
  [ -n "$loop" ] || { echo "no Loop time in $2" >&2; return 1; }
  read -r wall procs steps atoms <<<"$(awk '{print $4, $6, $9, $12}' <<<"$loop")"
  [ "$atoms" = "$3" ] || echo "# warning: $1 np=$procs ended with $atoms atoms, not $3 (lost particles?)" >&2
  awk -v c="$1" -v np="$procs" -v s="$steps" -v w="$wall" -v n="$atoms" \
    'BEGIN { printf "%s ranks=%d steps=%d wall_s=%.3f particle_steps_per_s=%.4e\n", c, np, s, w, n * s / w }'
}
