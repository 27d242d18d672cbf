"""Records every rheograsp/state sample of a running node over iceoryx2
(PyPI iceoryx2 0.10.0, ctypes layout of launch_scripts/iceoryx2_layout.py)
for tests/node_dds.rs. Usage: node_shm_record.py PREFIX SECONDS
Prints "ready" once subscribed, then one JSON line:
{"seq": [...], "position": [[...]...], "velocity": ..., "effort": ..., "command_seq": [...]}
"""

import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "launch_scripts"))

import iceoryx2 as iox2  # noqa: E402

import iceoryx2_layout as L  # noqa: E402

prefix, seconds = sys.argv[1], float(sys.argv[2])
iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
node = L.make_node("rheograsp_py_node_record")
subscriber, listener = L.open_state(node, prefix, 64, 20.0)
print("ready", flush=True)
rec = {"seq": [], "stamp_ns": [], "command_seq": [], "position": [], "velocity": [], "effort": []}
t_end = time.monotonic() + seconds
while time.monotonic() < t_end:
    listener.timed_wait(iox2.Duration.from_millis(100))
    while True:
        sample = subscriber.receive()
        if sample is None:
            break
        s = sample.payload().contents
        n = s.n_joints
        rec["seq"].append(s.seq)
        rec["stamp_ns"].append(s.stamp_ns)
        rec["command_seq"].append(s.command_seq)
        rec["position"].append([s.joint_position[j] for j in range(n)])
        rec["velocity"].append([s.joint_velocity[j] for j in range(n)])
        rec["effort"].append([s.joint_effort[j] for j in range(n)])
        del sample
print(json.dumps(rec), flush=True)
