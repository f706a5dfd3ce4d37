"""Reads a `tct launch --record` MCAP file with the official `mcap` package, as any user would,
and prints what it found as JSON (tests/tests/record.rs compares it with the run's report).

    python read_recording.py FILE.mcap            whole file: summary, schemas, every message
    python read_recording.py --stream FILE.mcap   a damaged file: messages up to the damage

Whole file: every channel's schema is a JSON Schema every one of its messages validates against;
each message's MCAP sequence is its header's cycle; every float of the chain's messages (all f32
fields) is exactly a 32-bit float (so it reads back bit for bit); per topic the count, the cycles, and for the chain
whether the cycles follow each other without a gap. Also: catches in training counted from the
robot states, the motor commands as f32 bit patterns, the metadata and the attachments.
"""

import hashlib
import json
import struct
import sys

import jsonschema
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader


def floats(v, out):
    if isinstance(v, float):
        out.append(v)
    elif isinstance(v, dict):
        for x in v.values():
            floats(x, out)
    elif isinstance(v, list):
        for x in v:
            floats(x, out)


def f32_bits(x):
    return struct.unpack("<I", struct.pack("<f", x))[0]


def stream(path):
    """Messages of a damaged file, in file order, until the reader stops at the damage."""
    n = 0
    error = None
    with open(path, "rb") as f:
        try:
            for _schema, _channel, _message in NonSeekingReader(f, validate_crcs=True).iter_messages(log_time_order=False):
                n += 1
        except (McapError, EOFError, ValueError, struct.error, Exception) as e:  # noqa: BLE001
            error = f"{type(e).__name__}: {e}"
    return {"messages": n, "error": error}


def whole(path):
    out = {"topics": {}, "metadata": {}, "attachments": {}, "not_f32": 0, "invalid": 0}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        validators = {}
        for c in summary.channels.values():
            s = summary.schemas[c.schema_id]
            schema = json.loads(s.data)
            jsonschema.Draft202012Validator.check_schema(schema)
            validators[c.topic] = jsonschema.Draft202012Validator(schema)
            out["topics"][c.topic] = {
                "schema": s.name,
                "schema_encoding": s.encoding,
                "message_encoding": c.message_encoding,
                "metadata": dict(c.metadata),
                "count": 0,
                "first": None,
                "last": None,
                "consecutive": True,
                "sequence_is_cycle": True,
            }
        out["statistics_count"] = summary.statistics.message_count if summary.statistics else None
        out["chunks"] = [
            {"start": ci.chunk_start_offset, "length": ci.chunk_length} for ci in summary.chunk_indexes
        ]
        train_catches = 0
        train_cycles = 0
        trial_cycles = {}
        last_catches = None
        motor = hashlib.sha256()
        motor_n = 0
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            m = json.loads(message.data)
            t = out["topics"][channel.topic]
            if not validators[channel.topic].is_valid(m):
                out["invalid"] += 1
            cycle = m["header"]["cycle"]
            if message.sequence != cycle % (1 << 32):
                t["sequence_is_cycle"] = False
            if t["last"] is not None and cycle != t["last"] + 1 and channel.metadata.get("per_cycle") == "true":
                t["consecutive"] = False
            t["first"] = cycle if t["first"] is None else t["first"]
            t["last"] = cycle
            t["count"] += 1
            # Every float of the chain's messages is an f32 field (the statistics have f64 ones).
            if channel.metadata.get("per_cycle") == "true":
                fs = []
                floats(m, fs)
                out["not_f32"] += sum(1 for x in fs if struct.unpack("<f", struct.pack("<f", x))[0] != x)
                out["floats_checked"] = out.get("floats_checked", 0) + len(fs)
            if channel.topic == "/tct/robot_state":
                e = m["episode"]
                if not e["stop"]:
                    if e["phase"] == 0:
                        train_cycles += 1
                        train_catches += m["caught_after_cycles"] > 0
                    elif e["phase"] in (1, 2, 3):
                        key = f"{e['phase']}/{e['trial']}"
                        trial_cycles[key] = trial_cycles.get(key, 0) + 1
                last_catches = m["catches"]
            if channel.topic == "/tct/motor" and not m["episode"]["stop"]:
                motor.update(struct.pack("<QII", cycle, f32_bits(m["velocity_cm_s"]), m["spike_difference"] & 0xFFFFFFFF))
                motor_n += 1
        # (A catch on the last cycle of training shows in no robot state: the next state is
        # the next episode's.)
        out["train_catches"] = train_catches
        out["train_cycles"] = train_cycles
        out["trial_cycles"] = trial_cycles
        out["last_catches"] = last_catches
        out["motor_sha256"] = motor.hexdigest()
        out["motor_commands"] = motor_n
        for r in reader.iter_metadata():
            out["metadata"][r.name] = dict(r.metadata)
        for a in reader.iter_attachments():
            out["attachments"][a.name] = {"media_type": a.media_type, "bytes": len(a.data)}
            if a.name == "report.json":
                out["report"] = json.loads(a.data)
    return out


if __name__ == "__main__":
    if sys.argv[1] == "--stream":
        print(json.dumps(stream(sys.argv[2])))
    else:
        print(json.dumps(whole(sys.argv[1])))
