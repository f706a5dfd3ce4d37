#!/usr/bin/env bash
# The project's test command (README "Set up"): builds every binary once in release mode, then
# runs every test against those binaries. Extra arguments go to cargo nextest.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
cargo nextest run --workspace --release --no-fail-fast "$@"
