#!/usr/bin/env bash
# Build, then train and evaluate the brain through the five-process graph (iceoryx2 shared
# memory, simulated robot, lockstep clock): the untrained brain, 12 000 s of training, the
# trained brain and its direction control, then the result table and the latency report. The
# report, the trained brain and the configuration are kept in runs/<date>-<time>-seed<S>-<id>/
# (the last line says which; `tct runs` lists them; --no-save keeps nothing).
#
#   bash launch/train.sh                          # seed 1, the defaults of `tct experiment`
#   bash launch/train.sh --seed 3 --save-brain brain.tctbrain --report run.json
#
# Any `tct launch` option can follow (see `tct launch --help`).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
exec ./target/release/tct launch launch/graph.toml --gateway sim --clock lockstep "$@"
