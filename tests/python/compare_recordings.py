"""Compares the chain's messages of two recordings (e.g. `tct experiment --record` and `tct
launch --record` of the same seed and options), cycle by cycle, with the official `mcap`
reader. Header times and the robot state's run-wide catch counter are left out (the pipeline's
are wall-clock times and its gateway counts catches over the whole run), and so is the
pipeline's stop message after the last cycle. Prints one JSON object: per topic, both counts
and the first cycle where they differ (null when none).

usage: compare_recordings.py A.mcap B.mcap
"""

import json
import sys

from mcap.reader import make_reader

CHAIN = ["/tct/robot_state", "/tct/sensor_frame", "/tct/reward", "/tct/spikes", "/tct/motor"]


def chain(path):
    out = {t: [] for t in CHAIN}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=CHAIN, log_time_order=False):
            m = json.loads(message.data)
            if m["episode"]["stop"]:
                continue
            del m["header"]["sample_ns"], m["header"]["sent_ns"]
            m.pop("catches", None)
            out[channel.topic].append(m)
    return out


a, b = chain(sys.argv[1]), chain(sys.argv[2])
result = {}
for t in CHAIN:
    first = next((x["header"]["cycle"] for x, y in zip(a[t], b[t]) if x != y), None)
    diff = None
    if first is not None:
        x, y = next((x, y) for x, y in zip(a[t], b[t]) if x != y)
        diff = {k: [x[k], y[k]] for k in x if x[k] != y.get(k)}
    result[t] = {"a": len(a[t]), "b": len(b[t]), "first_difference": first, "what": diff}
print(json.dumps(result))
