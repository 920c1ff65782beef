#!/usr/bin/env bash
# Sets up what the tests need and runs them all. This is the README's test
# command and what CI (.ci/run) calls on a clean clone.
set -euo pipefail
cd "$(dirname "$0")/.."

# System packages: HDF5 for checkpoints (hdf5-metno links Debian's libhdf5
# through pkg-config), the font `drum analyze` draws its plot labels with,
# and venv support for the Python client tests.
need=()
dpkg -s libhdf5-dev >/dev/null 2>&1 || need+=(libhdf5-dev)
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi

cargo build --release --locked
cargo test --release --locked

# Python clients (pandas, h5py, PyPI's mcap) read the outputs as users do.
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install -q --disable-pip-version-check pytest pandas h5py mcap MDAnalysis
.venv/bin/python -m pytest -q tests/python
