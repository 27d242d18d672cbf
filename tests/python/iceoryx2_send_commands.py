"""Sends the command sequence tests/shm_python.rs expects (good and bad ones),
then waits until the Rust side's state shows the last good command applied.

Usage: iceoryx2_send_commands.py PREFIX
"""

import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "launch_scripts"))

import iceoryx2 as iox2  # noqa: E402

import iceoryx2_layout as L  # noqa: E402

prefix = sys.argv[1]
iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
node = L.make_node("rheograsp_py_send_commands")
subscriber, listener = L.open_state(node, prefix, 16, 10.0)
service, publisher = L.open_command(node, prefix, 10.0)
deadline = time.monotonic() + 10.0
while service.dynamic_config.number_of_subscribers == 0:
    if time.monotonic() > deadline:
        sys.exit("nobody subscribes to the command service")
    time.sleep(0.01)


def command(seq, targets, efforts=None, n_joints=None, mode=0):
    c = L.CommandSample()
    c.stamp_ns = 1000 + seq
    c.seq = seq
    c.n_joints = len(targets) if n_joints is None else n_joints
    c.mode = mode
    for j, t in enumerate(targets):
        c.joint_target[j] = t
        c.max_effort[j] = math.nan if efforts is None else efforts[j]
    return c


# (command, what the Rust side must decide); keep in step with tests/shm_python.rs
sequence = [
    command(1, [0.01, 0.02, -0.03], [math.nan, 5.0, 10.0]),   # accepted
    command(2, [math.nan, 0.0, 0.0]),                         # NaN target
    command(3, [0.0, math.inf, 0.0]),                         # infinite target
    command(4, [0.0, 0.0]),                                   # 2 joints, node has 3
    command(5, [0.0, 0.0, 0.0], n_joints=40),                 # beyond capacity
    command(6, [0.0, 0.0, 0.0], mode=7),                      # unknown mode
    command(7, [0.0, 0.0, 0.0], [1.0, -1.0, 1.0]),            # negative effort
    command(1, [0.5, 0.5, 0.5]),                              # seq replayed
    command(8, [0.04, -0.05, 0.06], [2.5, math.nan, 0.0]),    # accepted
]
for c in sequence:
    publisher.send_copy(c)

# wait for the state sample that carries seq 8 as its command_seq
deadline = time.monotonic() + 10.0
while time.monotonic() < deadline:
    listener.timed_wait(iox2.Duration.from_millis(100))
    while True:
        sample = subscriber.receive()
        if sample is None:
            break
        if sample.payload().contents.command_seq == 8:
            print("acknowledged", file=sys.stderr, flush=True)
            sys.exit(0)
sys.exit("state never carried command_seq 8")
