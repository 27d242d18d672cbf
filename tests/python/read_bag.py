#!/usr/bin/env python3
"""Reads a ROS 2 bag written by rheograsp with the PyPI `rosbags` package and
checks it against the messages the writer meant to write.

Usage: read_bag.py BAG_DIR EXPECTED_JSON

EXPECTED_JSON holds {"metadata": {...}, "messages": [{"topic", "type",
"stamp_ns", "msg"}]} where "msg" is the message as serde_json writes the Rust
struct. rosbags parses the ros2msg definitions stored in the bag itself (no
type store of its own is used), decodes every message, and the decoded fields
must equal the expected ones by name and value; re-encoding each decoded
message with rosbags must give back the stored bytes exactly (same CDR layout,
padding included). Prints a JSON summary; exits 1 on the first mismatch.
"""

import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader


def fail(msg):
    print(f"read_bag.py: {msg}", file=sys.stderr)
    sys.exit(1)


def plain(value):
    """rosbags message object -> JSON-like value."""
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "__dataclass_fields__"):
        # dataclasses.fields() leaves out the ClassVar constants.
        return {
            f.name: plain(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if f.name[0].islower()  # fields; constants are upper case
        }
    if isinstance(value, np.generic):
        return value.item()
    return value


def compare(path, got, want):
    if isinstance(want, dict):
        if not isinstance(got, dict):
            fail(f"{path}: expected a message, got {got!r}")
        # (serde_json sorts keys; the order is checked by re-encoding below)
        if sorted(got.keys()) != sorted(want.keys()):
            fail(f"{path}: fields {list(got.keys())} (from the definition) != {list(want.keys())} (Rust struct)")
        for k in want:
            compare(f"{path}.{k}", got[k], want[k])
    elif isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            fail(f"{path}: expected {len(want)} elements, got {got!r:.200}")
        for i, (g, w) in enumerate(zip(got, want)):
            compare(f"{path}[{i}]", g, w)
    elif isinstance(want, bool) or isinstance(got, bool):
        if bool(got) != want or type(got) is not type(want):
            fail(f"{path}: {got!r} != {want!r}")
    elif isinstance(want, float) or isinstance(got, float):
        g, w = float(got), float(want)
        # float32 fields round-trip through single precision.
        if not (g == w or math.isclose(g, w, rel_tol=1e-6, abs_tol=1e-30)):
            fail(f"{path}: {g!r} != {w!r}")
    elif got != want:
        fail(f"{path}: {got!r} != {want!r}")


def main():
    if len(sys.argv) != 3:
        fail("usage: read_bag.py BAG_DIR EXPECTED_JSON")
    bag = Path(sys.argv[1])
    expected = json.loads(Path(sys.argv[2]).read_text())

    # metadata.yaml through the plain rosbag2 reader.
    with Reader(bag) as reader:
        meta = expected["metadata"]
        if reader.message_count != meta["message_count"]:
            fail(f"message_count {reader.message_count} != {meta['message_count']}")
        if reader.start_time != meta["start_ns"]:
            fail(f"start_time {reader.start_time} != {meta['start_ns']}")
        if reader.duration != meta["duration_ns"] + 1:  # rosbags reports end - start + 1
            fail(f"duration {reader.duration} != {meta['duration_ns']} + 1")
        if "\n  storage_identifier: mcap\n" not in (bag / "metadata.yaml").read_text():
            fail("metadata.yaml does not name the mcap storage")
        topics = {c.topic: c for c in reader.connections}
        for name, want in meta["topics"].items():
            c = topics.get(name)
            if c is None:
                fail(f"topic {name} missing from the bag")
            if c.msgtype != want["type"] or c.msgcount != want["count"]:
                fail(f"topic {name}: {c.msgtype} x{c.msgcount} != {want['type']} x{want['count']}")
            qos = c.ext.offered_qos_profiles
            if len(qos) != 1:
                fail(f"topic {name}: {len(qos)} QoS profiles")
            q = qos[0]
            got_q = [q.history.name.lower(), q.depth, q.reliability.name.lower(), q.durability.name.lower()]
            if got_q != want["qos"]:
                fail(f"topic {name}: QoS {got_q} != {want['qos']}")
            if c.ext.serialization_format != "cdr":
                fail(f"topic {name}: serialization {c.ext.serialization_format}")
        if set(topics) != set(meta["topics"]):
            fail(f"topics {sorted(topics)} != {sorted(meta['topics'])}")

    # Messages through AnyReader: types only from the bag's own definitions.
    checked = 0
    types = set()
    pending = {}
    for want in expected["messages"]:
        pending.setdefault((want["topic"], want["stamp_ns"]), []).append(want)
    with AnyReader([bag]) as reader:
        for conn, stamp, raw in reader.messages():
            where = f"message {checked} ({conn.topic}, {conn.msgtype}, stamp {stamp})"
            queue = pending.get((conn.topic, stamp))
            if not queue:
                fail(f"{where}: not expected")
            want = queue.pop(0)
            if conn.msgtype != want["type"]:
                fail(f"{where}: expected type {want['type']}")
            msg = reader.deserialize(raw, conn.msgtype)
            compare(where, plain(msg), want["msg"])
            again = reader.typestore.serialize_cdr(msg, conn.msgtype, little_endian=True)
            if bytes(again) != bytes(raw):
                fail(f"{where}: rosbags re-encodes to {len(again)} bytes that differ from the stored {len(raw)}")
            checked += 1
            types.add(conn.msgtype)
    missing = sum(len(q) for q in pending.values())
    if missing:
        fail(f"{missing} expected messages not in the bag")
    print(json.dumps({"messages": checked, "types": sorted(types)}))


if __name__ == "__main__":
    main()
