"""Whose is the tail: the late handlings of a recorded wall-clock run against the time each
vCPU lost, from the kernel's timer interrupts traced beside it (launch/tail_trace.sh runs both).

With every core kept busy (--keep-cores-awake), a CPU takes a timer interrupt at least once a
scheduler tick. A longer gap between two of them is time the CPU did not run at all: on a VM,
the host had descheduled the vCPU (steal), or interrupts were off for that long. A stage
handling its input late while a vCPU was lost is the host's tail; the others are ours.

    python launch/tail_trace.py RUN.mcap TRACE.txt REPORT.json TICK_MS OUT.json
"""

import collections
import json
import re
import sys

from mcap.reader import make_reader

# What each stage's message answers: its input's topic (the brain waits for both of its).
INPUTS = {
    "sensor_frame": ("sensor-ingest", ["robot_state"]),
    "reward": ("dopamine", ["robot_state"]),
    "spikes": ("tct-brain", ["sensor_frame", "reward"]),
    "motor": ("motor-command", ["spikes"]),
}
LINE = re.compile(r"\[(\d+)\]\s+\S+\s+(\d+\.\d+):\s+local_timer_entry")


def lost_windows(trace_path, threshold_s):
    """Per CPU, the gaps between timer interrupts longer than `threshold_s`: (cpu, from, to)."""
    last, gaps, count = {}, [], collections.Counter()
    with open(trace_path) as f:
        for line in f:
            m = LINE.search(line)
            if not m:
                continue
            cpu, t = int(m.group(1)), float(m.group(2))
            count[cpu] += 1
            if cpu in last and t - last[cpu] > threshold_s:
                gaps.append((cpu, last[cpu], t))
            last[cpu] = t
    return gaps, count


def messages(mcap_path):
    """Send time (s) of every cycle's message on each topic."""
    sent = collections.defaultdict(dict)
    with open(mcap_path, "rb") as f:
        for _, channel, m in make_reader(f).iter_messages():
            topic = channel.topic.rsplit("/", 1)[-1]
            if topic in INPUTS or topic == "robot_state":
                sent[m.sequence][topic] = m.publish_time / 1e9
    return sent


def main():
    mcap_path, trace_path, report_path, tick_ms, out_path = sys.argv[1:6]
    tick_s = float(tick_ms) / 1e3
    # A tick and a bit more: the interrupt itself may come a little late on a busy CPU.
    threshold_s = tick_s * 1.15
    gaps, interrupts = lost_windows(trace_path, threshold_s)
    if not interrupts:
        sys.exit("tail_trace: no timer interrupt in the trace (was irq_vectors:local_timer_entry traced?)")
    sent = messages(mcap_path)
    report = json.load(open(report_path))
    pipeline = report["pipeline"]

    def overlaps(a, b):
        return any(g0 < b and g1 > a for _, g0, g1 in gaps)

    late = {thr: {"handlings": 0, "while_a_vcpu_was_lost": 0, "others": []} for thr in (1, 2)}
    per_stage = collections.Counter()
    for cycle in sorted(sent):
        d = sent[cycle]
        for topic, (stage, inputs) in INPUTS.items():
            if topic not in d or not all(i in d for i in inputs):
                continue
            a, b = max(d[i] for i in inputs), d[topic]
            ms = (b - a) * 1e3
            for thr, row in late.items():
                if ms > thr:
                    row["handlings"] += 1
                    if overlaps(a, b):
                        row["while_a_vcpu_was_lost"] += 1
                    else:
                        row["others"].append({"cycle": cycle, "process": stage, "late_ms": round(ms, 2)})
            if ms > 2:
                per_stage[stage] += 1
    slow = [c for c in sent if "motor" in sent[c] and "robot_state" in sent[c] and sent[c]["motor"] - sent[c]["robot_state"] > 1e-3]
    slow_lost = sum(overlaps(sent[c]["robot_state"], sent[c]["motor"]) for c in slow)
    span = (min(v["robot_state"] for v in sent.values() if "robot_state" in v), max(v.get("motor", 0) for v in sent.values()))
    lost = collections.defaultdict(lambda: {"gaps": 0, "ms_beyond_a_tick": 0.0, "longest_ms": 0.0})
    for cpu, g0, g1 in gaps:
        if span[0] <= g1 and g0 <= span[1]:
            row = lost[cpu]
            row["gaps"] += 1
            row["ms_beyond_a_tick"] += (g1 - g0 - tick_s) * 1e3
            row["longest_ms"] = max(row["longest_ms"], (g1 - g0) * 1e3)
    e2e = pipeline["end_to_end"]
    out = {
        "tick_ms": float(tick_ms),
        "lost_when_no_timer_interrupt_for_ms": round(threshold_s * 1e3, 3),
        "run_s": round(span[1] - span[0], 1),
        "cycles": pipeline["cycles"],
        "misses": pipeline["misses"],
        "end_to_end_us": {k: e2e[k] for k in ("p50_us", "p999_us", "max_us")},
        "vcpu_lost": {str(c): {k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()} for c, row in sorted(lost.items())},
        "late_handlings": {f"over_{thr}_ms": row for thr, row in late.items()},
        "late_over_2_ms_by_process": dict(per_stage),
        "cycles_over_1_ms_end_to_end": {"cycles": len(slow), "while_a_vcpu_was_lost": slow_lost},
    }
    json.dump(out, open(out_path, "w"), indent=1)
    print(f"run: {out['run_s']} s, {out['cycles']} cycles, misses {out['misses']}, end to end p50 / p99.9 / max "
          f"{e2e['p50_us']:.0f} / {e2e['p999_us']:.0f} / {e2e['max_us']:.0f} us")
    print(f"a vCPU counts as lost where it took no timer interrupt for over {threshold_s * 1e3:.2f} ms (tick {tick_ms} ms):")
    for cpu, row in sorted(lost.items()):
        print(f"  cpu {cpu}: {row['gaps']} gaps, {row['ms_beyond_a_tick']:.1f} ms beyond a tick, the longest {row['longest_ms']:.1f} ms")
    for thr, row in late.items():
        print(f"handlings more than {thr} ms after their input: {row['handlings']}, "
              f"{row['while_a_vcpu_was_lost']} of them while a vCPU was lost")
    print(f"cycles over 1 ms end to end (motor command sent): {len(slow)}, {slow_lost} of them while a vCPU was lost")
    others = late[2]["others"]
    if others:
        print("late by more than 2 ms with no vCPU lost (ours, or a loss shorter than a tick):")
        for o in others[:20]:
            print(f"  cycle {o['cycle']}: {o['process']} {o['late_ms']} ms")


if __name__ == "__main__":
    main()
