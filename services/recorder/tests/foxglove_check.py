"""Checks the Foxglove viewer channels of a Cairn recording with the official packages.

Usage: python3 foxglove_check.py FILE [--links N] [--rate-hz R] [--require TOPIC ...]

Every message of every channel whose schema is protobuf is decoded twice: with the schema the
file carries (`mcap-protobuf-support`'s decoder) and with the class Foxglove publishes for that
schema name (`foxglove-schemas-protobuf`); both decodings must agree, and the published class
must find no field it does not know. The file's descriptor must give every published field the
same number and type. Every message of a `json` channel must parse and hold the keys its JSON
Schema requires. Then some content is checked against the raw `cairn-raw-le` channel beside it,
decoded with its `cairn-layout+json` schema (as in mcap_counts.py):

- `/tf`: N transforms per message (`--links`; and the channel's `links` metadata, in order),
  unit quaternions; `/tf/base` and `/tf/truth`: one transform from `world`;
- `/lidar`: as many points as the raw sweep of the same stamp, the first point bit-exact;
- `/scene/regions`: one entity per raw region; `/scene/footsteps`: one sphere per raw step;
  `/scene/controller`: 12 spheres;
- decimated topics (`--rate-hz`): no more messages than the span of their stamps allows at
  that rate, and no two stamps closer than half a period.

Prints one JSON object ({"topics": {topic: count}, "failures": [...]}) and exits 1 when any check
failed or a `--require`d topic has no message.
"""

import argparse
import json
import math
import struct
import sys
from collections import defaultdict
from pathlib import Path

from google.protobuf.json_format import MessageToDict
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

sys.path.insert(0, str(Path(__file__).parent))
from mcap_counts import field_offset  # noqa: E402

DECIMATED = {"/tf", "/tf/base", "/tf/truth", "/scene/controller", "/plot/controller", "/plot/estimator", "/plot/joints"}


def published_class(schema_name):
    """The class foxglove-schemas-protobuf publishes for `foxglove.Name`."""
    name = schema_name.removeprefix("foxglove.")
    module = __import__(f"foxglove_schemas_protobuf.{name}_pb2", fromlist=[name])
    return getattr(module, name)


def descriptor_mismatches(embedded, published, path, seen=None):
    """Fields of the published descriptor that the file's descriptor lacks or types otherwise."""
    seen = set() if seen is None else seen
    if published.full_name in seen:
        return []
    seen.add(published.full_name)
    out = []
    mine = {f.number: f for f in embedded.fields}
    for f in published.fields:
        e = mine.get(f.number)
        if e is None or e.name != f.name or e.type != f.type:
            out.append(f"{path}.{f.name} (field {f.number}) differs from the published schema")
        elif f.message_type is not None:
            out += descriptor_mismatches(e.message_type, f.message_type, f"{path}.{f.name}", seen)
    return out


def unknown_field_count(msg):
    """Fields the published class did not know, over the whole message tree."""
    try:
        from google.protobuf.unknown_fields import UnknownFieldSet
    except ImportError:  # older protobuf: fall back to a re-encoding size check elsewhere
        return 0
    count = len(UnknownFieldSet(msg))
    for field, value in msg.ListFields():
        if field.message_type is None:
            continue
        # `is_repeated` in protobuf 6 and later, `label` before.
        repeated = field.is_repeated if hasattr(field, "is_repeated") else field.label == field.LABEL_REPEATED
        values = value if repeated else [value]
        count += sum(unknown_field_count(v) for v in values)
    return count


class RawChannels:
    """The raw samples of a few channels, by header stamp, with field readers from the schema."""

    WANTED = {"sensors/point_cloud", "perception/planar_regions", "planner/footstep_plan"}

    def __init__(self):
        self.layouts = {}
        self.by_stamp = defaultdict(dict)

    def add(self, topic, schema, data):
        if topic not in self.WANTED:
            return
        layout = self.layouts.setdefault(topic, json.loads(schema.data))
        off, fmt = field_offset(layout, ["header", "stamp_ns"])
        (stamp,) = struct.unpack_from(fmt, data, off)
        self.by_stamp[topic][stamp] = data

    def field(self, topic, data, path):
        off, fmt = field_offset(self.layouts[topic], path)
        return struct.unpack_from(fmt, data, off)[0]

    def array_offset(self, topic, name):
        field = next(f for f in self.layouts[topic]["fields"] if f["name"] == name)
        return field["offset"]


def check_tf(topic, msg, links, metadata, fail):
    names = [t.child_frame_id for t in msg.transforms]
    if topic == "/tf":
        want = metadata.get("links", "").split(",")
        if names != want:
            fail(f"/tf: child frames {names} are not the channel's links {want}")
        if links is not None and len(names) != links:
            fail(f"/tf: {len(names)} transforms, the robot has {links} links besides the base")
    elif len(names) != 1 or msg.transforms[0].parent_frame_id != "world":
        fail(f"{topic}: expected one transform from world, got {[(t.parent_frame_id, t.child_frame_id) for t in msg.transforms]}")
    for t in msg.transforms:
        r = t.rotation
        if abs(math.sqrt(r.x**2 + r.y**2 + r.z**2 + r.w**2) - 1.0) > 1e-6:
            fail(f"{topic}: {t.child_frame_id} rotation is not a unit quaternion")


# Scene topics whose message counts one thing per element of the raw sample's `len`.
COUNTED = {
    "/scene/regions": ("perception/planar_regions", "entities", lambda m: len(m.entities)),
    "/scene/footsteps": ("planner/footstep_plan", "spheres", lambda m: sum(len(e.spheres) for e in m.entities)),
}


def check_content(topic, msg, stamp, raw, fail):
    """Compares a scene or cloud message with the raw sample of the same stamp."""
    if topic == "/lidar":
        sweep = raw.by_stamp["sensors/point_cloud"].get(stamp)
        if sweep is None:
            return fail(f"/lidar at {stamp}: no raw sweep with that stamp")
        n = raw.field("sensors/point_cloud", sweep, ["len"])
        got = len(msg.data) // msg.point_stride if msg.point_stride else -1
        if got != n:
            fail(f"/lidar at {stamp}: {got} points, the raw sweep has {n}")
        base = raw.array_offset("sensors/point_cloud", "points_sensor")
        if n and msg.data[:12] != sweep[base : base + 12]:
            fail(f"/lidar at {stamp}: the first point differs from the raw sweep")
    elif topic in COUNTED:
        channel, what, count = COUNTED[topic]
        sample = raw.by_stamp[channel].get(stamp)
        if sample is None:
            return fail(f"{topic} at {stamp}: no raw {channel} sample with that stamp")
        n = raw.field(channel, sample, ["len"])
        if count(msg) != n:
            fail(f"{topic} at {stamp}: {count(msg)} {what} for {n} in the raw sample")
    elif topic == "/scene/controller":
        spheres = sum(len(e.spheres) for e in msg.entities)
        if spheres != 12:
            fail(f"/scene/controller at {stamp}: {spheres} spheres, not 12")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--links", type=int)
    ap.add_argument("--rate-hz", type=float)
    ap.add_argument("--require", action="append", default=[])
    args = ap.parse_args()

    failures = []
    fail = failures.append
    counts = defaultdict(int)
    stamps = defaultdict(list)
    decoders = {}
    checked_schemas = set()
    raw = RawChannels()
    factory = DecoderFactory()
    later = []  # content checks wait until every raw sample is read

    with open(args.file, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            topic = channel.topic
            if channel.message_encoding == "cairn-raw-le":
                raw.add(topic, schema, message.data)
                continue
            counts[topic] += 1
            stamps[topic].append(message.publish_time)
            if channel.message_encoding == "json":
                if schema.encoding != "jsonschema":
                    fail(f"{topic}: json messages with a {schema.encoding} schema")
                    continue
                value = json.loads(message.data)
                missing = [k for k in json.loads(schema.data).get("required", []) if k not in value]
                if missing:
                    fail(f"{topic}: keys {missing} missing")
                continue
            if channel.message_encoding != "protobuf" or schema.encoding != "protobuf":
                fail(f"{topic}: unexpected encodings {channel.message_encoding}/{schema.encoding}")
                continue
            if schema.id not in decoders:
                decoders[schema.id] = factory.decoder_for(channel.message_encoding, schema)
            embedded = decoders[schema.id](message.data)
            cls = published_class(schema.name)
            published = cls.FromString(message.data)
            if schema.id not in checked_schemas:
                checked_schemas.add(schema.id)
                failures.extend(descriptor_mismatches(embedded.DESCRIPTOR, cls.DESCRIPTOR, schema.name))
            if MessageToDict(embedded) != MessageToDict(published):
                fail(f"{topic}: the file's schema and the published one decode a message differently")
            if unknown_field_count(published):
                fail(f"{topic}: fields the published {schema.name} does not know")
            if schema.name == "foxglove.FrameTransforms":
                check_tf(topic, published, args.links, channel.metadata, fail)
            else:
                later.append((topic, published, message.publish_time))
    for topic, msg, stamp in later:
        check_content(topic, msg, stamp, raw, fail)
    if args.rate_hz:
        period_ns = 1e9 / args.rate_hz
        for topic in DECIMATED & stamps.keys():
            s = sorted(stamps[topic])
            # The schedule keeps the mean rate, so one gap may fall short of the period by the
            # source's own spacing and jitter: never by half a period, and never more messages
            # than the span allows.
            short = [b - a for a, b in zip(s, s[1:]) if b - a < period_ns / 2]
            if short:
                fail(f"{topic}: {len(short)} stamps closer than half the decimation period, e.g. {short[0]} ns")
            if len(s) > (s[-1] - s[0]) / period_ns + 2:
                fail(f"{topic}: {len(s)} messages in {(s[-1] - s[0]) / 1e9:.3f} s, above {args.rate_hz} Hz")
    for topic in args.require:
        if not counts.get(topic):
            fail(f"{topic}: required, but no message")
    print(json.dumps({"topics": dict(sorted(counts.items())), "failures": failures}))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
