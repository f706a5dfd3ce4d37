"""Writes an MCAP file holding, for each entry of a JSON list read from stdin ([topic, cycle,
publish time in ns]), one message on channel /tct/TOPIC whose sequence is the cycle: the
timeline launch/tail_trace.py reads from a recording, without a run.

    python write_timeline.py OUT.mcap < timeline.json
"""

import json
import sys

from mcap.writer import Writer


def main():
    entries = json.load(sys.stdin)
    with open(sys.argv[1], "wb") as f:
        w = Writer(f)
        w.start()
        schema = w.register_schema(name="timeline", encoding="jsonschema", data=b'{"type": "object"}')
        channels = {}
        for topic, cycle, ns in entries:
            if topic not in channels:
                channels[topic] = w.register_channel(topic=f"/tct/{topic}", message_encoding="json", schema_id=schema)
            w.add_message(channels[topic], log_time=ns, data=b"{}", publish_time=ns, sequence=cycle)
        w.finish()


if __name__ == "__main__":
    main()
