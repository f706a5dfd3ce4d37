#!/usr/bin/env bash
# Soak: the graph on the wall clock for a long time with the zenoh bridge and a monitor
# attached; every minute the resident memory of every process; at the end the deadline
# report, the memory table (first, last and largest sample of each process) and what is left
# in /dev/shm under the run's prefix (must be nothing).
#
#   bash launch/soak.sh [--minutes N] [--brain FILE] [--normal] [--awake] [--out DIR]
#
# --minutes: length (default 30). --brain: the brain to drive (default: one trained here for
# 1200 simulated s). --normal: at normal priority instead of --realtime; --awake: also --keep-cores-awake.
# --out: keep the report and the memory samples there (default: a temporary directory).
set -euo pipefail
cd "$(dirname "$0")/.."
minutes=30 brain="" realtime=(--realtime) out=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --minutes) minutes=$2; shift 2 ;;
        --brain) brain=$2; shift 2 ;;
        --normal) realtime=(); shift ;;
        --awake) realtime+=(--keep-cores-awake); shift ;;
        --out) out=$2; shift 2 ;;
        -h|--help) sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
cargo build --release --workspace --bins
tct=$PWD/target/release/tct
out=${out:-$(mktemp -d /tmp/tct-soak.XXXXXX)}
mkdir -p "$out"
source launch/lib.sh
default_brain "$tct" "$out"
prefix=tctsoak$$_
endpoint=tcp/127.0.0.1:$(( 7460 + RANDOM % 400 ))
$tct launch --clock wall --duration-s $((minutes * 60)) --load-brain "$brain" --prefix "$prefix" \
    --zenoh-listen "$endpoint" "${realtime[@]}" --report "$out/report.json" -q >"$out/launch.txt" 2>&1 &
launcher=$!
monitor=""
stop() {
    kill "$launcher" 2>/dev/null || true
    [[ -n "$monitor" ]] && kill "$monitor" 2>/dev/null || true
}
trap stop INT TERM
# The processes of this run: their binary and --prefix on the command line.
pids_of() {
    for p in /proc/[0-9]*; do
        cmd=$(tr '\0' ' ' 2>/dev/null <"$p/cmdline") || continue
        case "$cmd" in *"--prefix $prefix "*) echo "${p#/proc/} $(basename "${cmd%% *}")" ;; esac
    done
}
for _ in $(seq 1 60); do
    [[ $(pids_of | wc -l) -ge 6 ]] && break
    sleep 1
done
for _ in $(seq 1 20); do
    $tct monitor --connect "$endpoint" --once --json >/dev/null 2>&1 && break
    sleep 1
done
$tct monitor --connect "$endpoint" >/dev/null 2>&1 &
monitor=$!
echo "minute process rss_kb" >"$out/rss.txt"
for m in $(seq 0 "$minutes"); do
    kill -0 "$launcher" 2>/dev/null || break
    while read -r pid name; do
        rss=$(awk '/^VmRSS/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
        [[ -n "$rss" ]] && echo "$m $name $rss" >>"$out/rss.txt"
    done < <(pids_of; echo "$monitor monitor")
    echo "minute $m: $(grep -c "^$m " "$out/rss.txt") processes sampled" >&2
    [[ $m -lt $minutes ]] && sleep 60
done
status=0
wait "$launcher" || status=$?
kill "$monitor" 2>/dev/null || true
wait "$monitor" 2>/dev/null || true
cat "$out/launch.txt"
echo
echo "resident memory, kB (sampled each minute): first, last, largest"
awk 'NR > 1 { if (!($2 in first)) first[$2] = $3; last[$2] = $3; if ($3 > max[$2]) max[$2] = $3 }
     END { for (p in first) printf "  %-15s %8d %8d %8d\n", p, first[p], last[p], max[p] }' "$out/rss.txt" | sort
left=$(ls /dev/shm | grep -c "^$prefix" || true)
echo "left in /dev/shm under $prefix: $left files"
echo "report and samples: $out"
[[ $status -eq 0 && $left -eq 0 ]]
