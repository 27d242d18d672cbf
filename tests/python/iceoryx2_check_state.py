"""Receives every state sample of a run and checks each against the values
tests/shm_python.rs publishes for step k (computed here independently).

Usage: iceoryx2_check_state.py PREFIX COUNT BUFFER
Prints "ready" once subscribed, then one JSON line with the findings.
"""

import ctypes
import json
import math
import os
import struct
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "launch_scripts"))

import iceoryx2 as iox2  # noqa: E402

import iceoryx2_layout as L  # noqa: E402

prefix, count, buffer = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
node = L.make_node("rheograsp_py_check_state")
subscriber, listener = L.open_state(node, prefix, buffer, 10.0)
print("ready", flush=True)

OFF_POS = L.StateSample.node_position.offset
OFF_CONTACT = L.StateSample.node_contact.offset


def check(s, addr) -> list:
    """Differences between sample s (at address addr) and the expected step-k values."""
    k = s.seq
    bad = []

    def expect(name, got, want, tol=0.0):
        if not (got == want or abs(got - want) <= tol):
            bad.append(f"seq {k}: {name} = {got!r}, expected {want!r}")

    expect("stamp_ns", s.stamp_ns, k * 1_000_000)
    expect("command_seq", s.command_seq, k // 7)
    expect("n_joints", s.n_joints, 3)
    expect("n_links", s.n_links, 2)
    n = 100 + k % 50
    expect("n_nodes", s.n_nodes, n)
    expect("flags", s.flags, k % 2)
    for j in range(L.MAX_JOINTS):
        used = j < 3
        expect(f"joint_position[{j}]", s.joint_position[j], math.sin(1e-3 * k + j) if used else 0.0, 1e-15)
        expect(f"joint_velocity[{j}]", s.joint_velocity[j], math.cos(1e-3 * k + j) if used else 0.0, 1e-15)
        expect(f"joint_effort[{j}]", s.joint_effort[j], 0.5 * k + j if used else 0.0)
    for link in range(L.MAX_LINKS):
        for c in range(6):
            want = 10.0 * link + c + 1e-3 * k if link < 2 else 0.0
            expect(f"link_wrench[{link}][{c}]", s.link_wrench[link][c], want)
    for c in range(6):
        expect(f"support_wrench[{c}]", s.support_wrench[c], -0.01 * k if c == 2 else 0.0)
    pos = struct.unpack(f"<{3 * n}f", ctypes.string_at(addr + OFF_POS, 12 * n))
    f32 = lambda x: struct.unpack("<f", struct.pack("<f", x))[0]  # noqa: E731
    for i in range(n):
        want = (f32(1e-3 * i), f32(1e-4 * k), f32(-1e-3 * i))
        if pos[3 * i: 3 * i + 3] != want:
            bad.append(f"seq {k}: node_position[{i}] = {pos[3 * i: 3 * i + 3]}, expected {want}")
            break
    tail = ctypes.string_at(addr + OFF_POS + 12 * n, 12 * (L.MAX_NODES - n))
    if tail.count(0) != len(tail):
        bad.append(f"seq {k}: node_position past n_nodes not zero")
    contact = ctypes.string_at(addr + OFF_CONTACT, L.MAX_NODES)
    want_contact = bytes(1 if (i + k) % 3 == 0 else 0 for i in range(n))
    if contact[:n] != want_contact:
        bad.append(f"seq {k}: node_contact[..n_nodes] differs")
    if contact[n:].count(0) != L.MAX_NODES - n:
        bad.append(f"seq {k}: node_contact past n_nodes not zero")
    return bad


seqs = []
mismatches = []
events = 0
idle = 0
while len(seqs) < count and idle < 50:
    got = listener.timed_wait(iox2.Duration.from_millis(100))
    events += len(got)
    idle = 0 if got else idle + 1
    while len(seqs) < count:
        sample = subscriber.receive()
        if sample is None:
            break
        s = sample.payload().contents
        seqs.append(s.seq)
        if len(mismatches) < 20:
            mismatches += check(s, ctypes.addressof(s))
        del s, sample

print(json.dumps({
    "received": len(seqs),
    "first": seqs[0] if seqs else None,
    "last": seqs[-1] if seqs else None,
    "consecutive": all(b == a + 1 for a, b in zip(seqs, seqs[1:])),
    "events": events,
    "mismatches": mismatches[:20],
}), flush=True)
