#!/usr/bin/env bash
# Build, then drive the simulated robot with a saved brain through the five-process graph on
# the wall clock (a real 16 ms cycle) and print the deadline and latency report.
#
#   bash launch/realtime.sh BRAIN [SECONDS] [tct launch options...]
#   bash launch/realtime.sh brain.tctbrain 300 --report realtime.json
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 1 || "$1" == -* ]]; then
    echo "usage: bash launch/realtime.sh BRAIN [SECONDS] [tct launch options...]" >&2
    exit 2
fi
brain=$1
shift
seconds=60
if [[ $# -gt 0 && "$1" != -* ]]; then
    seconds=$1
    shift
fi
if [[ ! -f "$brain" ]]; then
    echo "no brain file at $brain (train one with: bash launch/train.sh --save-brain $brain)" >&2
    exit 2
fi
cargo build --release --workspace --bins
exec ./target/release/tct launch launch/graph.toml --gateway sim --clock wall --load-brain "$brain" --duration-s "$seconds" "$@"
