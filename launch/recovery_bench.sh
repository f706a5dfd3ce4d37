#!/usr/bin/env bash
# What checkpoints and restarts cost a lockstep training (issue 14), measured in one run:
#   1. training speed with a checkpoint every 60 simulated s against none, runs interleaved
#      (A B A B ...), each run's realtime_factor and train_wall_s from its report;
#   2. a chaos run: --chaos-kills kills of random processes, each after a new checkpoint, with
#      the recovery time of every restart (p50, max) and the checkpoint's size; its result must
#      equal an undisturbed run's (weights_sha256 compared).
#
#   bash launch/recovery_bench.sh [--train-s S] [--reps N] [--kills K] [--out DIR]
#
# Defaults: --train-s 1200, --reps 2, --kills 20. Also prints each process's checkpoint size and
# its encode and write times (from the summaries). Prints the CPU it ran on; keeps every report in
# --out (default: a temporary directory, printed). About 8 minutes on a 2-core VM.
set -euo pipefail
cd "$(dirname "$0")/.."
train=1200 reps=2 kills=20 out=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --train-s) train=$2; shift 2 ;;
        --reps) reps=$2; shift 2 ;;
        --kills) kills=$2; shift 2 ;;
        --out) out=$2; shift 2 ;;
        -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
cargo build --release --workspace --bins
tct=./target/release/tct
out=${out:-$(mktemp -d /tmp/tct-recovery-bench.XXXXXX)}
mkdir -p "$out"
cpu=$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //')
echo "CPU: $cpu, $(nproc) cores; reports in $out" >&2
run() { # name, options...
    local name=$1; shift
    $tct launch --no-bridge --prefix "recbench_" --no-save --train-s "$train" --eval-trials 0 -q \
        --report "$out/$name.json" "$@" >/dev/null
}
field() { python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(r$2)" "$1"; }
for k in $(seq 1 "$reps"); do
    echo "run $k of $reps: no checkpoints, then a checkpoint every 60 s ..." >&2
    run "plain-$k" --checkpoint-every-s 0
    run "ckpt-$k" --checkpoint-every-s 60
done
echo "chaos run: $kills kills, a checkpoint every 30 s ..." >&2
run chaos --checkpoint-every-s 30 --chaos 20261216 --chaos-kills "$kills" --max-restarts "$kills" --restart-delay-ms 0
python3 - "$out" "$reps" "$cpu" <<'EOF'
import json, statistics, sys
out, reps, cpu = sys.argv[1], int(sys.argv[2]), sys.argv[3]
load = lambda n: json.load(open(f"{out}/{n}.json"))
rows = []
for kind in ("plain", "ckpt"):
    rs = [load(f"{kind}-{k}") for k in range(1, reps + 1)]
    rtf = [r["realtime_factor"] for r in rs]
    rows.append((kind, rtf, rs))
print(f"checkpoint cost, lockstep training ({cpu}):")
for kind, rtf, rs in rows:
    label = "no checkpoints" if kind == "plain" else "every 60 s"
    print(f"  {label:<16} realtime factor {', '.join(f'{x:.1f}' for x in rtf)}  (mean {statistics.mean(rtf):.1f})")
plain, ckpt = statistics.mean(rows[0][1]), statistics.mean(rows[1][1])
print(f"  cost: {100 * (plain - ckpt) / plain:+.1f} % of the training speed")
print("  per checkpoint (run ckpt-1): process, written, file bytes, encode max ms (the pipeline waits), write mean / max ms (own thread)")
for name, s in rows[1][2][0]["pipeline"]["processes"].items():
    k = s.get("checkpoints")
    if k:
        print(f"    {name:<14} {k['written']:>4} {k['bytes']:>9} {k['encode_ms_max']:8.2f} {k['write_ms_mean']:8.2f} / {k['write_ms_max']:.2f}")
same = {r["weights_sha256"] for _, _, rs in rows for r in rs}
c = load("chaos")
rec = c["recovery"]
ms = sorted(e["recovery_ms"] for e in rec["restarts"])
print(f"chaos run: {len(ms)} restarts; recovery p50 {statistics.median(ms):.0f} ms, max {max(ms):.0f} ms"
      if ms else "chaos run: no restarts")
print(f"  checkpoint size {rec['checkpoint_bytes'] / 1e6:.2f} MB (latest, cycle {rec['latest_checkpoint']})")
print(f"  weights_sha256 equal to the undisturbed runs': {c['weights_sha256'] in same and len(same) == 1}")
EOF
