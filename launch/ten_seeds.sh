#!/usr/bin/env bash
# Reproduces the README's ten-seed tables: `tct experiment --seeds 1-10` with every default but
# the regime (one seed per core at a time), which prints the `tct summary` table at the end.
#   bash launch/ten_seeds.sh [tuned|tuned-constant|tuned-fast|paper] [OUT_DIR] [SEEDS] [more tct experiment options]
# OUT_DIR/seedS.json is each seed's report, OUT_DIR/summary.md the table; SEEDS is a --seeds
# list (default 1-10), e.g. 101-110 for seeds nobody tuned on.
set -euo pipefail
regime=${1:-tuned}
out=${2:-ten-seeds-$regime}
seeds=${3:-1-10}
shift $(($# < 3 ? $# : 3))
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
mkdir -p "$out"
./target/release/tct experiment --regime "$regime" --seeds "$seeds" --no-save \
    --json "$out/seed{seed}.json" "$@" | tee "$out/summary.md"
