#!/usr/bin/env python3
"""Reads a trial / scene / grasp ROS 2 bag with the PyPI `rosbags` package
(types only from the ros2msg definitions stored in the bag) and prints its
time series as JSON, in the same shape tests/ros_bag.rs builds with the
mcap crate, so that one checker compares both readers against the run's
own outputs (forces.csv, instruments.csv, shapes):

{"clock": [ns...],
 "wrench": {topic: [[ns, frame_id, fx, fy, fz, tx, ty, tz], ...]},
 "tf": {child: [[ns, parent, x, y, z, qx, qy, qz, qw], ...]},
 "tf_static": [[parent, child, x, y, z, qx, qy, qz, qw], ...],
 "nodes": [[ns, frame_id, [[x, y, z], ...], [contact, ...]], ...],
 "mesh": [[ns, frame_id, type, [[x, y, z], ...]], ...],
 "joint_states": count}

Every message is also re-encoded with rosbags and must give back the
stored bytes. PointCloud2 points are unpacked from the fields the message
declares (names, offsets, datatypes), not from a layout known in advance.

Usage: bag_series.py BAG_DIR
"""

import json
import struct
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

# sensor_msgs/msg/PointField datatypes
FORMATS = {1: "b", 2: "B", 3: "h", 4: "H", 5: "i", 6: "I", 7: "f", 8: "d"}


def ns_of(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def cloud_points(msg):
    endian = ">" if msg.is_bigendian else "<"
    fields = {f.name: (f.offset, FORMATS[f.datatype]) for f in msg.fields}
    data = bytes(msg.data)
    xyz, flags = [], []
    for i in range(msg.width * msg.height):
        base = i * msg.point_step
        p = [struct.unpack_from(endian + fields[c][1], data, base + fields[c][0])[0] for c in "xyz"]
        xyz.append(p)
        if "contact" in fields:
            off, fmt = fields["contact"]
            flags.append(struct.unpack_from(endian + fmt, data, base + off)[0])
    return xyz, flags


def main():
    bag = Path(sys.argv[1])
    out = {"clock": [], "wrench": {}, "tf": {}, "tf_static": [], "nodes": [], "mesh": [], "joint_states": 0}
    with AnyReader([bag]) as reader:
        for conn, stamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            again = reader.typestore.serialize_cdr(msg, conn.msgtype, little_endian=True)
            if bytes(again) != bytes(raw):
                sys.exit(f"{conn.topic} at {stamp}: re-encoded bytes differ")
            t = conn.msgtype
            if t == "rosgraph_msgs/msg/Clock":
                out["clock"].append(ns_of(msg.clock))
            elif t == "geometry_msgs/msg/WrenchStamped":
                f, m = msg.wrench.force, msg.wrench.torque
                out["wrench"].setdefault(conn.topic, []).append(
                    [ns_of(msg.header.stamp), msg.header.frame_id, f.x, f.y, f.z, m.x, m.y, m.z]
                )
            elif t == "tf2_msgs/msg/TFMessage":
                for ts in msg.transforms:
                    tr, q = ts.transform.translation, ts.transform.rotation
                    row = [ts.header.frame_id, ts.child_frame_id, tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w]
                    if conn.topic == "/tf_static":
                        out["tf_static"].append(row)
                    else:
                        out["tf"].setdefault(ts.child_frame_id, []).append([ns_of(ts.header.stamp)] + row)
            elif t == "sensor_msgs/msg/PointCloud2":
                xyz, flags = cloud_points(msg)
                out["nodes"].append([ns_of(msg.header.stamp), msg.header.frame_id, xyz, flags])
            elif t == "visualization_msgs/msg/Marker":
                pts = [[p.x, p.y, p.z] for p in msg.points]
                out["mesh"].append([ns_of(msg.header.stamp), msg.header.frame_id, int(msg.type), pts])
            elif t == "sensor_msgs/msg/JointState":
                out["joint_states"] += 1
    # The tf rows carry the parent after the stamp: [ns, parent, child, ...];
    # drop the child (it is the key) to match the documented shape.
    out["tf"] = {k: [[r[0], r[1]] + r[3:] for r in v] for k, v in out["tf"].items()}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
