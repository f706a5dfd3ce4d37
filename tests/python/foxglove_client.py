"""A Foxglove WebSocket client (the `websockets` package, pinned in requirements.txt) against
`tct launch --foxglove`: it connects, checks the handshake, subscribes to every advertised
channel, validates every message against its advertised JSON Schema, then tries to publish into
the graph and to set a parameter, connects without the subprotocol, from a foreign web origin and
from Foxglove's, and prints what it saw as one JSON object.

usage: foxglove_client.py ws://HOST:PORT SECONDS [--idle]

With --idle it subscribes to every channel and then reads nothing for SECONDS (a client that
falls behind), and prints what it got before closing.
"""

import json
import struct
import sys
import time

import jsonschema
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.websocket.v1"
STATS = ("/tct/process_stats", "/tct/brain_stats")


def connect_when_up(url, deadline, **kw):
    while True:
        try:
            return connect(url, open_timeout=5, **kw)
        except (ConnectionRefusedError, OSError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def main():
    url, seconds = sys.argv[1], float(sys.argv[2])
    out = {}
    ws = connect_when_up(url, time.monotonic() + 60, subprotocols=[SUBPROTOCOL], max_size=1 << 20)
    out["subprotocol"] = ws.subprotocol
    info = json.loads(ws.recv(timeout=5))
    advertise = json.loads(ws.recv(timeout=5))
    out["server_info"] = info
    channels = {c["id"]: c for c in advertise["channels"]}
    out["channels"] = sorted(c["topic"] for c in channels.values())
    validators = {}
    for cid, c in channels.items():
        schema = json.loads(c["schema"])
        jsonschema.Draft202012Validator.check_schema(schema)
        validators[cid] = jsonschema.Draft202012Validator(schema)
    subs = {100 + i: cid for i, cid in enumerate(sorted(channels))}
    ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": s, "channelId": c} for s, c in subs.items()]}))
    if "--idle" in sys.argv[3:]:
        time.sleep(seconds)
        ws.close()
        print(json.dumps(out))
        return
    counts = {c["topic"]: 0 for c in channels.values()}
    invalid, errors, statuses, last_cycle, backwards = 0, [], [], {}, 0
    unknown_subscription = 0
    first_ts, last_ts, seen = {}, {}, {}

    def take(msg):
        nonlocal invalid, backwards, unknown_subscription
        if isinstance(msg, str):
            statuses.append(json.loads(msg))
            return
        op, sub, ts = struct.unpack_from("<BIQ", msg)
        if op != 1 or sub not in subs:
            unknown_subscription += 1
            return
        cid = subs[sub]
        payload = json.loads(msg[13:])
        errs = list(validators[cid].iter_errors(payload))
        if errs or ts == 0:
            invalid += 1
            if len(errors) < 5:
                errors.append(f"{channels[cid]['topic']}: {errs[0].message if errs else 'timestamp 0'}")
        topic = channels[cid]["topic"]
        counts[topic] += 1
        cycle = payload["header"]["cycle"]
        if topic in last_cycle and cycle <= last_cycle[topic] and topic not in STATS:
            backwards += 1
        last_cycle[topic] = cycle
        seen.setdefault(topic, []).append(cycle)
        first_ts.setdefault(topic, (ts, time.monotonic()))
        last_ts[topic] = (ts, time.monotonic())
        return topic

    def receive(for_s):
        end = time.monotonic() + for_s
        while (left := end - time.monotonic()) > 0:
            try:
                take(ws.recv(timeout=left))
            except TimeoutError:
                break
            except ConnectionClosed:
                out["closed_early"] = True
                break

    def until_the_chain_runs(limit_s):
        # The server is up before the graph is: the window starts at its first chain message
        # (the statistics come before the first cycle), however long the graph took to start.
        end = time.monotonic() + limit_s
        while (left := end - time.monotonic()) > 0:
            try:
                topic = take(ws.recv(timeout=left))
            except TimeoutError:
                return
            except ConnectionClosed:
                out["closed_early"] = True
                return
            if topic is not None and topic not in STATS:
                return

    until_the_chain_runs(60)
    receive(seconds)
    out["counts"] = dict(counts)
    out["invalid"] = invalid
    out["errors"] = errors
    out["cycles_backwards"] = backwards
    out["unknown_subscription"] = unknown_subscription
    out["last_cycle"] = last_cycle
    # Per topic: the span of the messages' timestamps and of their arrival, s.
    out["seen"] = {t: [v[0], v[-1], len(v), len(set(v))] for t, v in seen.items()}
    out["spans_s"] = {t: [(last_ts[t][0] - first_ts[t][0]) / 1e9, last_ts[t][1] - first_ts[t][1]] for t in first_ts}

    # Try to write into the graph: advertise a client channel on the motor topic and publish a
    # full-speed motor command on it; set a parameter; call a service.
    motor = {"header": {"cycle": 1, "sample_ns": 1, "sent_ns": 1}, "velocity_cm_s": 20.0}
    ws.send(json.dumps({"op": "advertise", "channels": [
        {"id": 1, "topic": "/tct/motor", "encoding": "json", "schemaName": "tct::MotorFrame"}]}))
    ws.send(struct.pack("<BI", 1, 1) + json.dumps(motor).encode())
    ws.send(json.dumps({"op": "setParameters", "parameters": [{"name": "/seed", "value": 3}]}))
    ws.send(struct.pack("<BIII", 2, 1, 1, 4) + b"json")
    before = dict(counts)
    statuses.clear()
    receive(1.5)
    out["statuses"] = statuses
    out["counts_after_refusal"] = {t: counts[t] - before[t] for t in counts}
    ws.close()

    # A client that does not speak the protocol is refused at the handshake.
    try:
        connect(url, open_timeout=5).close()
        out["plain_websocket"] = "accepted"
    except InvalidStatus as e:
        out["plain_websocket"] = e.response.status_code
    # A page of another web origin is refused at the handshake (HTTP 403); Foxglove's web app is
    # served like a client without an origin.
    try:
        connect(url, open_timeout=5, subprotocols=[SUBPROTOCOL], origin="http://evil.example").close()
        out["foreign_origin"] = "accepted"
    except InvalidStatus as e:
        out["foreign_origin"] = e.response.status_code
    with connect(url, open_timeout=5, subprotocols=[SUBPROTOCOL], origin="https://app.foxglove.dev") as app:
        out["foxglove_origin"] = json.loads(app.recv(timeout=5))["op"]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
