#!/usr/bin/env bash
# Reproduces the README's ten-seed table: `tct experiment` with the defaults for seeds 1..10
# (two at a time, one evaluation thread each), then `tct summary` over the JSON reports.
#   bash launch/ten_seeds.sh [tuned|tuned-fast|paper] [OUT_DIR]
set -euo pipefail
regime=${1:-tuned}
out=${2:-ten-seeds-$regime}
cd "$(dirname "$0")/.."
cargo build --release -p tct
mkdir -p "$out"
run() { ./target/release/tct experiment --regime "$regime" --seed "$1" --threads 1 -q --json "$out/seed$1.json" > "$out/seed$1.txt"; }
for s in 1 3 5 7 9; do
  run "$s" & a=$!
  run $((s + 1)) & b=$!
  wait "$a" && wait "$b"
done
./target/release/tct summary "$out"/seed{1,2,3,4,5,6,7,8,9,10}.json
