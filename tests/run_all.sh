#!/usr/bin/env bash
# Sets up what the tests need and runs them all. This is the README's test
# command and what CI (.ci/run) calls on a clean clone.
set -euo pipefail
cd "$(dirname "$0")/.."

bash tests/setup_system.sh

cargo build --release --locked
cargo test --release --locked

# Python clients (pandas, h5py, PyPI's mcap) read the outputs as users do.
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install -q --disable-pip-version-check -r tests/python/requirements.txt
.venv/bin/python -m pytest -q tests/python

# Slurm: a loopback cluster (installs slurm-wlm and munge with apt if missing),
# its own smoke test, then `drum sweep submit --slurm` end to end with a
# preempted, requeued and resumed task.
bash tests/slurm/smoke.sh
bash tests/slurm/sweep.sh
