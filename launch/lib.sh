# Sourced by the launch scripts that drive a trained brain (realtime_bench.sh, soak.sh,
# tail_trace.sh).

# The brain to drive: $brain when given, else one trained here for 1200 simulated s into
# OUT/brain-1200s.tctbrain with the tct binary TCT; sets $brain.
default_brain() { # TCT OUT
    [[ -n "$brain" ]] && return 0
    brain=$2/brain-1200s.tctbrain
    echo "training a brain for 1200 simulated s into $brain ..." >&2
    "$1" experiment --train-s 1200 --eval-trials 1 --save-brain "$brain" -q >/dev/null
}
