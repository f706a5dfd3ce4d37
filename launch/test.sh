#!/usr/bin/env bash
# The project's test command (README "Set up"): builds every binary once in release mode, then
# runs every test against those binaries. Extra arguments go to cargo nextest.
set -euo pipefail
cd "$(dirname "$0")/.."
# The two-host tests make network namespaces with iproute2's `ip` (as root).
if ! command -v ip >/dev/null 2>&1; then
    if command -v apt-get >/dev/null 2>&1; then
        apt-get update -qq && apt-get install -y -qq iproute2
    else
        echo "launch/test.sh: the two-host tests need iproute2 (ip); install it" >&2
        exit 1
    fi
fi
cargo build --release --workspace --bins
cargo nextest run --workspace --release --no-fail-fast "$@"
