#!/usr/bin/env bash
# What checkpoints and restarts cost a lockstep training (issue 14), measured in one run:
#   1. training speed with a checkpoint every 60 simulated s against none, runs interleaved
#      (A B A B ...), each run's realtime_factor and train_wall_s from its report;
#   2. a chaos run: --chaos-kills kills of random processes, each after a new checkpoint, with
#      the recovery time of every restart (p50, max) and the checkpoint's size; its result must
#      equal an undisturbed run's (weights_sha256 compared);
#   3. the wall clock with the robot emulator over TCP: the brain killed (SIGKILL) --wall-kills
#      times, every 11 s (so that each restart waits the default first delay, 200 ms: the
#      doubling resets after 10 s up); per kill, from the kill to the robot's stop (the
#      emulator's log), to the new brain ready (the launcher's recovery_ms), to the gateway's
#      next answered cycle (the outage) and to the robot driven again (p50, max of each).
#
#   bash launch/recovery_bench.sh [--train-s S] [--reps N] [--kills K] [--wall-kills K] [--out DIR]
#
# Defaults: --train-s 1200, --reps 2, --kills 20, --wall-kills 20 (0 skips a part). The chaos run
# restarts with --restart-delay-ms 0 (the mechanism's time); the wall-clock part with the default
# delay. Also prints each process's checkpoint size and its snapshot and write times (from the
# summaries). Prints the CPU it ran on; keeps every report in --out (default: a temporary
# directory, printed). About 13 minutes on a 2-core VM.
set -euo pipefail
cd "$(dirname "$0")/.."
train=1200 reps=2 kills=20 wall_kills=20 out=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --train-s) train=$2; shift 2 ;;
        --reps) reps=$2; shift 2 ;;
        --kills) kills=$2; shift 2 ;;
        --wall-kills) wall_kills=$2; shift 2 ;;
        --out) out=$2; shift 2 ;;
        -h|--help) sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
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
for k in $(seq 1 "$reps"); do  # (none with --reps 0)
    echo "run $k of $reps: no checkpoints, then a checkpoint every 60 s ..." >&2
    run "plain-$k" --checkpoint-every-s 0
    run "ckpt-$k" --checkpoint-every-s 60
done
if [[ $kills -gt 0 ]]; then
    echo "chaos run: $kills kills, a checkpoint every 30 s ..." >&2
    run chaos --checkpoint-every-s 30 --chaos 20261216 --chaos-kills "$kills" --max-restarts "$kills" --restart-delay-ms 0
fi
if [[ $wall_kills -gt 0 ]]; then
    echo "wall clock, robot emulator: the brain killed $wall_kills times, every 11 s ..." >&2
    port=$((20000 + RANDOM % 20000))
    rm -f "$out/emulator.jsonl" "$out/kills.txt"
    $tct robot-emulator --listen "127.0.0.1:$port" --log "$out/emulator.jsonl" >/dev/null &
    emu=$!
    trap 'kill $emu 2>/dev/null || true' EXIT
    sleep 0.5
    $tct launch --no-bridge --prefix "recbenchw_" --gateway hardware --robot "127.0.0.1:$port" --clock wall \
        --duration-s $((wall_kills * 11 + 6)) --max-restarts "$wall_kills" -q \
        --report "$out/wall.json" >/dev/null &
    launcher=$!
    sleep 4
    for _ in $(seq 1 "$wall_kills"); do
        pid=$(pgrep -f -- "tct-brain .*--prefix recbenchw_" | head -1 || true)
        if [[ -z "$pid" ]]; then
            echo "no brain process to kill (the run ended?)" >&2
            break
        fi
        date +%s%3N >>"$out/kills.txt"
        kill -9 "$pid"
        sleep 11
    done
    wait "$launcher" || echo "the wall-clock launch exited $?" >&2
    kill -INT "$emu" 2>/dev/null || true
    wait "$emu" 2>/dev/null || true
    trap - EXIT
fi
python3 - "$out" "$reps" "$cpu" "$kills" "$wall_kills" <<'EOF'
import json, os, statistics, sys
out, reps, cpu, kills, wall_kills = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
load = lambda n: json.load(open(f"{out}/{n}.json"))
def spread(xs):
    return f"p50 {statistics.median(xs):.0f} ms, max {max(xs):.0f} ms (n={len(xs)})" if xs else "none"
rows = []
for kind in ("plain", "ckpt"):
    rs = [load(f"{kind}-{k}") for k in range(1, reps + 1)]
    rtf = [r["realtime_factor"] for r in rs]
    rows.append((kind, rtf, rs))
print(f"CPU: {cpu}")
if reps > 0:
    print(f"checkpoint cost, lockstep training ({cpu}):")
    for kind, rtf, rs in rows:
        label = "no checkpoints" if kind == "plain" else "every 60 s"
        print(f"  {label:<16} realtime factor {', '.join(f'{x:.1f}' for x in rtf)}  (mean {statistics.mean(rtf):.1f})")
    plain, ckpt = statistics.mean(rows[0][1]), statistics.mean(rows[1][1])
    print(f"  cost: {100 * (plain - ckpt) / plain:+.1f} % of the training speed")
    print("  per checkpoint (run ckpt-1): process, written, file bytes, snapshot max ms (the pipeline waits), encode+write mean / max ms (own thread)")
    for name, s in rows[1][2][0]["pipeline"]["processes"].items():
        k = s.get("checkpoints")
        if k:
            print(f"    {name:<14} {k['written']:>4} {k['bytes']:>9} {k['snapshot_ms_max']:8.2f} {k['write_ms_mean']:8.2f} / {k['write_ms_max']:.2f}")
same = {r["weights_sha256"] for _, _, rs in rows for r in rs}
if kills > 0:
    c = load("chaos")
    rec = c["recovery"]
    ms = [e["recovery_ms"] for e in rec["restarts"]]
    print(f"chaos run (lockstep, whole graph restarted): {len(ms)} restarts; recovery {spread(ms)}")
    print(f"  checkpoint size {rec['checkpoint_bytes'] / 1e6:.2f} MB (latest, cycle {rec['latest_checkpoint']})")
    if same:
        print(f"  weights_sha256 equal to the undisturbed runs': {c['weights_sha256'] in same and len(same) == 1}")
if wall_kills > 0 and os.path.exists(f"{out}/wall.json"):
    w = load("wall")
    killed = [float(x) for x in open(f"{out}/kills.txt").read().split()]
    events = [json.loads(l) for l in open(f"{out}/emulator.jsonl")]
    def after(t, what):
        hit = [e["unix_ms"] for e in events if t <= e["unix_ms"] < t + 10_000 and e["what"] == what]
        return hit[0] - t if hit else None
    stop = [d for t in killed if (d := after(t, "motors stopped: host")) is not None]
    again = [d for t in killed if (d := after(t, "motors driven again: host")) is not None]
    rec = w["recovery"]
    ready = [e["recovery_ms"] for e in rec["restarts"]]
    outage = [o["ms"] for o in rec["outages"]]
    print(f"wall clock, robot emulator over TCP: {len(killed)} kills of the brain, {len(ready)} restarts, outcome {w['outcome']}")
    print(f"  kill -> the robot's stop (emulator): {spread(stop)}  [two link periods: 200 ms]")
    print(f"  death seen -> new brain ready (launcher, with the 200 ms restart delay): {spread(ready)}")
    print(f"  outage (gateway, cycles unanswered): {spread(outage)}; cycles {sum(o['cycles'] for o in rec['outages'])} in {rec['outages_total']} outages")
    print(f"  kill -> robot driven again (emulator): {spread(again)}  [the link sends at 10 Hz]")
    print(f"  link: safety stops {w['link']['safety_stops']}, connects {w['link']['connects']}, 100 ms deadline misses {w['pipeline']['misses']['link_100ms']}")
EOF
