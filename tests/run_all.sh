#!/usr/bin/env bash
# Sets up what the tests need and runs them all. This is the README's test
# command and what CI (.ci/run) calls on a clean clone.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked
cargo test --release --locked
