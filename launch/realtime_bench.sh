#!/usr/bin/env bash
# The deadline evidence in one go: `tct bench latency` (a timer wake-up floor beside the whole
# run, a raw iceoryx2 ping-pong, then the pipeline on the wall clock, in the same run) on a
# quiet machine and with a CPU hog on every core, each at normal priority and under
# --realtime; quiet also with --keep-cores-awake, without and with the zenoh bridge and a
# monitor attached; then one table of them all.
#
#   bash launch/realtime_bench.sh [--minutes N] [--brain FILE] [--with-build] [--out DIR]
#
# --minutes: length of each pipeline run (default 5). --brain: the brain to drive (default:
# one trained here for 1200 simulated s). --with-build: one more realtime row while a cargo
# build of this workspace runs (into a scratch target directory). --out: keep the JSON of each
# row there (default: a temporary directory, printed). Takes about N+1 minutes per row.
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=5 brain="" with_build=0 out=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --minutes) minutes=$2; shift 2 ;;
        --brain) brain=$2; shift 2 ;;
        --with-build) with_build=1; shift ;;
        --out) out=$2; shift 2 ;;
        -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
cargo build --release --workspace --bins
tct=./target/release/tct
out=${out:-$(mktemp -d /tmp/tct-realtime-bench.XXXXXX)}
mkdir -p "$out"
source launch/lib.sh
default_brain "$tct" "$out"
seconds=$((minutes * 60))
port=$(( 7460 + RANDOM % 400 ))
rows=()
row() {
    local name=$1; shift
    echo "== $name ($minutes min) ==" >&2
    # (A short prefix of the row's own: the bench derives longer ones from it.)
    $tct bench latency --duration-s "$seconds" --load-brain "$brain" --prefix "tctrtb${#rows[@]}_" \
        --json "$out/$name.json" -q "$@" >/dev/null
    rows+=("$out/$name.json")
}
row quiet-normal
row quiet-realtime --realtime
row quiet-realtime-awake --realtime --keep-cores-awake
row quiet-realtime-awake-bridge --realtime --keep-cores-awake --bridge "tcp/127.0.0.1:$port"
row loaded-normal --load
row loaded-realtime --realtime --load
if [[ $with_build -eq 1 ]]; then
    scratch=$(mktemp -d /tmp/tct-build-load.XXXXXX)
    echo "starting a cargo build into $scratch as the load ..." >&2
    # In a session of its own, so that its rustc processes stop with it.
    setsid nohup cargo build --release --workspace --target-dir "$scratch" >/dev/null 2>&1 &
    build=$!
    row build-realtime --realtime --keep-cores-awake
    kill -- "-$build" 2>/dev/null || kill "$build" 2>/dev/null || true
    wait "$build" 2>/dev/null || true
    pkill -f -- "$scratch" 2>/dev/null || true
    sleep 1
    rm -rf "$scratch" || echo "could not remove the build's scratch directory $scratch" >&2
fi
$tct bench table "${rows[@]}"
echo "each row's full result (every hop, every process): $out" >&2
