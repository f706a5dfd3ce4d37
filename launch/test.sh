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
# The recording tests read MCAP files with the official Python reader, pinned
# (tests/python/requirements.txt), in a virtual environment of their own.
if ! target/py-mcap/bin/python -c "import mcap, jsonschema, websockets" >/dev/null 2>&1; then
    rm -rf target/py-mcap
    if ! python3 -m venv target/py-mcap >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
        apt-get update -qq && apt-get install -y -qq python3-venv
        python3 -m venv target/py-mcap
    fi
    target/py-mcap/bin/python -m pip install -q -r tests/python/requirements.txt
fi
cargo build --release --workspace --bins
# tct-benches has no tests, only criterion benches (`cargo bench -p tct-benches`); leaving it out
# keeps criterion's dev-dependencies from changing the features of zenoh's dependencies, which
# would compile zenoh a second time for the tests.
cargo nextest run --workspace --exclude tct-benches --release --no-fail-fast "$@"
