#!/usr/bin/env bash
# Build, then drive a robot (the Tabrizbot, or `tct robot-emulator`) with a saved brain through
# the five-process graph: the gateway's hardware backend on the wall clock, everything else as in
# the simulation.
#
#   bash launch/hardware.sh BRAIN HOST:PORT [SECONDS] [tct launch options...]
#
# A robot that is not on loopback needs the key it shares with the gateway (the authenticated
# link, docs/robot-link.md): add --robot-key FILE (`tct robot-key FILE` makes one).
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 2 || "$1" == -* || "$2" == -* ]]; then
    echo "usage: bash launch/hardware.sh BRAIN HOST:PORT [SECONDS] [tct launch options...]" >&2
    exit 2
fi
brain=$1
robot=$2
shift 2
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
exec ./target/release/tct launch launch/graph.toml --gateway hardware --robot "$robot" --clock wall \
    --load-brain "$brain" --duration-s "$seconds" "$@"
