#!/usr/bin/env bash
# Sets up what the tests need and runs them all. This is the README's test
# command and what CI (.ci/run) calls on a clean clone.
set -euo pipefail
cd "$(dirname "$0")/.."

# System packages: the font `drum analyze` draws its plot labels with.
need=()
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
if [ ${#need[@]} -gt 0 ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi

cargo build --release --locked
cargo test --release --locked
