#!/usr/bin/env bash
# What recording costs (issue 15), measured in one run, runs interleaved (A B A B ...):
#   1. wall clock: --seconds of the trained brain driving the simulated robot, without and
#      with `--record` of every message: end to end p50 / p99.9, 16 ms misses, the recording's
#      size, messages, MB/s of JSON and what it dropped;
#   2. lockstep: a --train-s training without and with `--record --record-every 10`: the
#      realtime factor, the file's size, the messages and what they cost to training speed.
#
#   bash launch/record_bench.sh [--seconds S] [--train-s S] [--reps N] [--brain FILE] [--out DIR]
#                               [-- LAUNCH-OPTIONS...]
#
# Defaults: --seconds 60, --train-s 1200, --reps 2 (0 skips a part: --seconds 0, --train-s 0).
# --brain: the brain of the wall-clock runs (default: one trained here for 1200 simulated s).
# Prints the CPU it ran on; keeps every report and recording in --out (default: a temporary
# directory, printed). Options after `--` go to every wall-clock run, with and without the
# recording (e.g. `-- --realtime --keep-cores-awake`). About 2 x reps x (seconds + 1200/60) s,
# plus the build.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=60 train=1200 reps=2 brain="" out="" wall_opts=()
while [[ $# -gt 0 ]]; do
    case "$1" in
        --seconds) seconds=$2; shift 2 ;;
        --train-s) train=$2; shift 2 ;;
        --reps) reps=$2; shift 2 ;;
        --brain) brain=$2; shift 2 ;;
        --out) out=$2; shift 2 ;;
        --) shift; wall_opts=("$@"); break ;;
        -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
cargo build --release --workspace --bins
tct=./target/release/tct
out=${out:-$(mktemp -d /tmp/tct-record-bench.XXXXXX)}
mkdir -p "$out"
cpu=$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //')
echo "CPU: $cpu, $(nproc) cores; reports and recordings in $out" >&2
[[ ${#wall_opts[@]} -gt 0 ]] && echo "wall-clock runs with: ${wall_opts[*]}" >&2
if [[ $seconds -gt 0 && -z "$brain" ]]; then
    brain=$out/brain-1200s.tctbrain
    echo "training a brain for 1200 simulated s into $brain ..." >&2
    $tct experiment --train-s 1200 --eval-trials 1 --save-brain "$brain" -q --no-save >/dev/null
fi
launch() { # name, options...
    local name=$1; shift
    rm -f "$out/$name.mcap"
    $tct launch --no-bridge --prefix "recbench_" --no-save -q --report "$out/$name.json" "$@" >/dev/null
}
for k in $(seq 1 "$reps"); do
    if [[ $seconds -gt 0 ]]; then
        echo "wall clock $k of $reps: ${seconds} s without, then with --record ..." >&2
        launch "wall-plain-$k" --clock wall --duration-s "$seconds" --load-brain "$brain" "${wall_opts[@]}"
        launch "wall-record-$k" --clock wall --duration-s "$seconds" --load-brain "$brain" "${wall_opts[@]}" \
            --record "$out/wall-record-$k.mcap"
    fi
    if [[ $train -gt 0 ]]; then
        echo "lockstep $k of $reps: ${train} s training without, then with --record --record-every 10 ..." >&2
        launch "train-plain-$k" --train-s "$train" --eval-trials 0
        launch "train-record-$k" --train-s "$train" --eval-trials 0 --record "$out/train-record-$k.mcap" --record-every 10
    fi
done
python3 - "$out" "$reps" "$seconds" "$train" "$cpu" "${wall_opts[@]}" <<'EOF'
import json, sys
out, reps, seconds, train, cpu = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
def rep(name):
    return json.load(open(f"{out}/{name}.json"))
def rec(r):
    x = r.get("record")
    if not x:
        return "-", "-", "-", "-"
    msgs = sum(x["messages"].values())
    lost = x["dropped_queue_full"] + x["dropped_write_failed"]
    return f"{x['bytes'] / 1e6:.1f}", f"{msgs}", f"{x['json_mb_per_s']:.2f}", f"{lost}"
print(f"CPU: {cpu}")
if seconds > 0:
    opts = " ".join(sys.argv[6:])
    print(f"\nwall clock, {seconds} s, trained brain (µs){', ' + opts if opts else ''}\n")
    print("| run | e2e p50 | e2e p99.9 | e2e max | 16 ms misses | file MB | messages | JSON MB/s | dropped |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for k in range(1, reps + 1):
        for kind in ("plain", "record"):
            r = rep(f"wall-{kind}-{k}")
            e = r["pipeline"]["end_to_end"]
            m = r["pipeline"]["misses"]["cycle_16ms"]
            print(f"| {kind} {k} | {e['p50_us']:.0f} | {e['p999_us']:.0f} | {e['max_us']:.0f} | {m} | " + " | ".join(rec(r)) + " |")
if train > 0:
    print(f"\nlockstep, {train} s training, --record-every 10\n")
    print("| run | realtime factor | wall s | file MB | messages | JSON MB/s | dropped |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    f = {"plain": [], "record": []}
    for k in range(1, reps + 1):
        for kind in ("plain", "record"):
            r = rep(f"train-{kind}-{k}")
            f[kind].append(r["realtime_factor"])
            print(f"| {kind} {k} | {r['realtime_factor']:.1f} | {r['wall_s']:.1f} | " + " | ".join(rec(r)) + " |")
    a, b = sum(f["plain"]) / reps, sum(f["record"]) / reps
    print(f"\nmean realtime factor: {a:.1f} without, {b:.1f} with the recording ({100 * (1 - b / a):.1f} % slower)")
EOF
