#!/usr/bin/env bash
# Whose is the tail: a recorded wall-clock run of the graph (--realtime --keep-cores-awake,
# no bridge) with the kernel's timer interrupts traced beside it; then, for every stage that
# handled its input late, whether a vCPU was lost at that time (no timer interrupt for longer
# than a scheduler tick: the host had descheduled it). Prints the count of each and lists the
# late handlings no lost vCPU explains.
#
#   sudo bash launch/tail_trace.sh [--minutes N] [--brain FILE] [--out DIR]
#
# --minutes: length (default 4, at most 10). --brain: the brain to drive (default: one trained
# here for 1200 simulated s). --out: keep the recording, the trace and tail.json there (default:
# a temporary directory). Needs root and tracefs (mounted here if it is not); the tracing
# settings it changes are put back at the end. The cores are kept awake because the detector
# needs them busy: an idle core stops its tick.
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=4 brain="" out=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --minutes) minutes=$2; shift 2 ;;
        --brain) brain=$2; shift 2 ;;
        --out) out=$2; shift 2 ;;
        -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
if ! [[ "$minutes" =~ ^[0-9]+$ ]] || (( minutes < 1 || minutes > 10 )); then
    echo "tail_trace.sh: --minutes must be a whole number from 1 to 10, not $minutes" >&2
    exit 2
fi
if [[ $(id -u) -ne 0 ]]; then
    echo "tail_trace.sh: tracing the kernel's timer interrupts needs root" >&2
    exit 1
fi
T=/sys/kernel/tracing
if [[ ! -e $T/trace ]]; then
    mount -t tracefs nodev $T 2>/dev/null || { echo "tail_trace.sh: no tracefs at $T" >&2; exit 1; }
fi
ev=$T/events/irq_vectors/local_timer_entry
if [[ ! -e $ev/enable ]]; then
    echo "tail_trace.sh: this kernel has no irq_vectors:local_timer_entry event (x86 only)" >&2
    exit 1
fi
# The tick the detector measures gaps against.
hz=$( (zcat /proc/config.gz 2>/dev/null || cat "/boot/config-$(uname -r)" 2>/dev/null || true) | sed -n 's/^CONFIG_HZ=//p')
hz=${hz:-250}
tick_ms=$(awk -v hz="$hz" 'BEGIN { printf "%.3f", 1000 / hz }')
# The reader of the recording (the test command's environment).
py=target/py-mcap/bin/python
if ! $py -c "import mcap" >/dev/null 2>&1; then
    rm -rf target/py-mcap
    python3 -m venv target/py-mcap
    $py -m pip install -q -r tests/python/requirements.txt
fi
cargo build --release --workspace --bins
tct=$PWD/target/release/tct
out=${out:-$(mktemp -d /tmp/tct-tail.XXXXXX)}
mkdir -p "$out"
source launch/lib.sh
default_brain "$tct" "$out"
rm -f "$out/run.mcap"
# What is changed, to put back.
old_on=$(cat $T/tracing_on) old_clock=$(sed 's/.*\[\(.*\)\].*/\1/' $T/trace_clock)
old_kb=$(cat $T/buffer_size_kb | sed 's/ .*//') old_ev=$(cat $ev/enable)
restore() {
    echo 0 >$T/tracing_on
    echo "$old_ev" >$ev/enable
    echo >$T/trace
    echo "$old_clock" >$T/trace_clock
    echo "$old_kb" >$T/buffer_size_kb
    echo "$old_on" >$T/tracing_on
}
trap restore EXIT
echo 0 >$T/tracing_on
echo >$T/trace
# The recording's times are the wall clock (CLOCK_REALTIME); the trace's then CLOCK_TAI, which
# on a machine without a TAI offset set is the same (checked below).
echo tai >$T/trace_clock
echo 32768 >$T/buffer_size_kb
echo 1 >$ev/enable
offset=$(python3 -c "import time; print(abs(time.clock_gettime(time.CLOCK_TAI) - time.time()) < 0.001)")
if [[ $offset != True ]]; then
    echo "tail_trace.sh: CLOCK_TAI is offset from the wall clock here; the trace cannot be lined up" >&2
    exit 1
fi
echo 1 >$T/tracing_on
echo "tracing the timer interrupts during a ${minutes}-minute run (tick ${tick_ms} ms) ..." >&2
status=0
$tct launch --clock wall --no-bridge --duration-s $((minutes * 60)) --load-brain "$brain" \
    --realtime --keep-cores-awake --record "$out/run.mcap" --report "$out/report.json" \
    --prefix "tcttail$$_" -q >"$out/launch.txt" 2>&1 || status=$?
echo 0 >$T/tracing_on
overrun=$(awk '/^overrun/ {s += $2} END {print s + 0}' $T/per_cpu/cpu*/stats)
cat $T/trace >"$out/trace.txt"
restore
trap - EXIT
cat "$out/launch.txt"
if [[ $status -ne 0 ]]; then
    echo "tail_trace.sh: the run failed (exit $status)" >&2
    exit "$status"
fi
if [[ $overrun -ne 0 ]]; then
    echo "tail_trace.sh: the trace lost $overrun events (buffer overrun); the gaps are not to be trusted" >&2
    exit 1
fi
echo
$py launch/tail_trace.py "$out/run.mcap" "$out/trace.txt" "$out/report.json" "$tick_ms" "$out/tail.json"
echo "recording, trace and tail.json: $out"
