"""Counts the messages per topic of a Cairn recording with the official `mcap` package.

Usage: python3 mcap_counts.py FILE

Prints one JSON object: {"end": "complete" | "truncated: <why>", "topics": {topic: {"count": n,
"seqs": [header seq of each message, in file order], "writers": [header writer_id of each, in
the same order]}}}. A sequence runs per writer: a channel that changed writers (a restarted or
hot-swapped process) has one run of seqs for each.

It reads with `mcap.stream_reader.StreamReader`, which walks the file from the start and never
needs the summary, so it also reads a file cut short by `kill -9`: every record before the cut is
yielded, and the cut shows as an exception (`EndOfFile` when a record is cut short, or
`RecordLengthLimitExceeded` when the cut falls in a chunk whose length the writer had not filled
in yet), reported here as the end. The sequence number of each message is decoded from its raw
bytes with the channel's `cairn-layout+json` schema, as any replay tool would, so this also
checks that the schema is enough to find a field. The viewer channels beside the raw ones
(protobuf and JSON, see the crate docs) are counted, with no seqs.
"""

import json
import struct
import sys

from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader

# The viewer channels (foxglove_check.py checks them): counted here, their seqs left empty.
VIEWER_SCHEMA_ENCODINGS = {"protobuf", "jsonschema"}

PRIMS = {"u8": "<B", "u16": "<H", "u32": "<I", "u64": "<Q", "i32": "<i", "i64": "<q", "f32": "<f", "f64": "<d"}


def field_offset(layout, path):
    """Byte offset and struct format of the primitive at `path` (field names) in a layout."""
    offset = 0
    for name in path:
        if layout.get("kind") != "struct":
            raise ValueError(f"{name}: not a struct")
        field = next(f for f in layout["fields"] if f["name"] == name)
        offset += field["offset"]
        layout = field["type"]
    if layout.get("kind") != "prim":
        raise ValueError(f"{'.'.join(path)} is not a primitive")
    return offset, PRIMS[layout["name"]]


def main(path):
    seq_field = {}  # schema id -> ((offset, format) of header.seq, of header.writer_id)
    topic_of = {}  # channel id -> (topic, schema id)
    topics = {}
    end = "truncated: no footer"
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    if record.encoding in VIEWER_SCHEMA_ENCODINGS:
                        seq_field[record.id] = None
                        continue
                    if record.encoding != "cairn-layout+json":
                        raise ValueError(f"schema {record.name}: unexpected encoding {record.encoding}")
                    layout = json.loads(record.data)
                    seq_field[record.id] = (field_offset(layout, ["header", "seq"]), field_offset(layout, ["header", "writer_id"]))
                elif isinstance(record, Channel):
                    topic_of[record.id] = (record.topic, record.schema_id)
                    topics.setdefault(record.topic, {"count": 0, "seqs": [], "writers": []})
                elif isinstance(record, Message):
                    topic, schema_id = topic_of[record.channel_id]
                    topics[topic]["count"] += 1
                    if seq_field[schema_id] is None:  # a viewer channel: no Cairn header
                        continue
                    for (offset, fmt), key in zip(seq_field[schema_id], ["seqs", "writers"]):
                        (value,) = struct.unpack_from(fmt, record.data, offset)
                        topics[topic][key].append(value)
                elif isinstance(record, Footer):
                    end = "complete"
        except Exception as e:  # the cut of a crashed recording, whatever form it takes
            end = f"truncated: {type(e).__name__}: {e}"
    print(json.dumps({"end": end, "topics": topics}))


if __name__ == "__main__":
    main(sys.argv[1])
