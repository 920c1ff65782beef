#!/usr/bin/env bash
# Install Slurm (slurm-wlm: slurmctld + slurmd + client tools) and MUNGE from
# Debian's packages, if they are missing. Idempotent and quiet; when everything
# is already installed it only runs `command -v` and returns at once.
#
# Must run as root (it does in CI and in the dev sessions). Starts no service:
# while installing, a temporary /usr/sbin/policy-rc.d (exit 101) stops the
# packages' postinst scripts from starting system munged/slurmd/slurmctld,
# unless a policy-rc.d is already there (Docker-style images ship one).
set -euo pipefail

need=()
for bin in munged mungekey slurmctld slurmd sinfo sbatch squeue scontrol scancel; do
    command -v "$bin" >/dev/null 2>&1 || { need=(slurm-wlm munge); break; }
done
[ ${#need[@]} -eq 0 ] && exit 0

if [ "$(id -u)" -ne 0 ]; then
    echo "tests/slurm/setup.sh: need root to apt-get install ${need[*]}" >&2
    exit 1
fi

export DEBIAN_FRONTEND=noninteractive
log=$(mktemp /tmp/slurm-setup.XXXXXX.log)

policy=/usr/sbin/policy-rc.d
made_policy=0
if [ ! -e "$policy" ]; then
    printf '#!/bin/sh\nexit 101\n' >"$policy"
    chmod 755 "$policy"
    made_policy=1
fi
cleanup() { if [ "$made_policy" = 1 ]; then rm -f "$policy"; fi; }
trap cleanup EXIT

install() {
    apt-get install -y -q --no-install-recommends -o DPkg::Lock::Timeout=300 \
        "${need[@]}" >>"$log" 2>&1
}
if ! install; then
    # Package lists may be missing or stale on a fresh machine.
    apt-get update -q -o DPkg::Lock::Timeout=300 >>"$log" 2>&1 || true
    if ! install; then
        echo "tests/slurm/setup.sh: apt-get install ${need[*]} failed; last lines of $log:" >&2
        tail -n 30 "$log" >&2
        exit 1
    fi
fi
rm -f "$log"
