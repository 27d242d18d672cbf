#!/usr/bin/env python3
"""Send a joint-command sequence to rheograsp over iceoryx2 and print the contact forces.

Each command is sent on `<prefix>/command`; the script then waits for the first
state sample whose `command_seq` is that command's seq (the node applied it),
and prints the joints and contact forces for `--hold` seconds before the next.
Needs the PyPI package `iceoryx2==0.10.0` and a running `rheograsp node`.

    # close the parallel gripper in three steps (targets in m, one per joint)
    python3 launch_scripts/iceoryx2_commander.py --targets "0.04,0.04" "0.02,0.02" "0.01,0.01"
"""

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import iceoryx2 as iox2  # noqa: E402

from iceoryx2_layout import (  # noqa: E402
    COMMAND_MODE_POSITION,
    MAX_JOINTS,
    STATE_FLAG_CONTACT,
    CommandSample,
    make_node,
    open_command,
    open_state,
)


def parse_vector(text: str, what: str) -> list:
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        raise SystemExit(f"error: {what} {text!r}: expected comma-separated numbers")
    if not 1 <= len(v) <= MAX_JOINTS:
        raise SystemExit(f"error: {what} {text!r}: expected 1 to {MAX_JOINTS} values")
    return v


def send(publisher, seq: int, targets: list, efforts: list) -> None:
    c = CommandSample()
    c.stamp_ns = time.monotonic_ns()
    c.seq = seq
    c.n_joints = len(targets)
    c.mode = COMMAND_MODE_POSITION
    for j, t in enumerate(targets):
        c.joint_target[j] = t
        c.max_effort[j] = efforts[j] if efforts else math.nan
    publisher.send_copy(c)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="rheograsp", help="service-name prefix (default rheograsp)")
    ap.add_argument("--targets", nargs="+", required=True,
                    help="one comma-separated position vector (m or rad) per command, in /joint_states order")
    ap.add_argument("--max-effort", default=None,
                    help="comma-separated effort limits (N or N*m), default the URDF limits")
    ap.add_argument("--hold", type=float, default=1.0, help="seconds to watch each command (default 1)")
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the node (default 10)")
    args = ap.parse_args()

    sequence = [parse_vector(t, "--targets") for t in args.targets]
    efforts = parse_vector(args.max_effort, "--max-effort") if args.max_effort else []
    for v in sequence:
        if len(v) != len(sequence[0]) or (efforts and len(efforts) != len(v)):
            raise SystemExit("error: every --targets vector and --max-effort need the same length")

    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    node = make_node("rheograsp_py_commander")
    subscriber, listener = open_state(node, args.prefix, 16, args.timeout)
    service, publisher = open_command(node, args.prefix, args.timeout)
    deadline = time.monotonic() + args.timeout
    while service.dynamic_config.number_of_subscribers == 0:
        if time.monotonic() > deadline:
            raise SystemExit(f"error: nobody subscribes to {args.prefix}/command")
        time.sleep(0.01)

    # seq: strictly increasing per sender; start from the clock so a restarted
    # commander is never mistaken for a replay
    seq0 = time.time_ns() // 1_000_000
    for i, targets in enumerate(sequence):
        seq = seq0 + i
        send(publisher, seq, targets, efforts)
        applied = None
        watch_end = None
        last_print = 0.0
        give_up = time.monotonic() + args.timeout
        while True:
            listener.timed_wait(iox2.Duration.from_millis(100))
            now = time.monotonic()
            while True:
                sample = subscriber.receive()
                if sample is None:
                    break
                s = sample.payload().contents
                if applied is None and s.command_seq == seq:
                    applied = now
                    watch_end = now + args.hold
                    print(f"command {i + 1}/{len(sequence)} seq {seq} applied at step {s.seq}")
                if applied is not None and now - last_print >= 0.1:
                    last_print = now
                    q = " ".join(f"{s.joint_position[j]:+.5f}" for j in range(s.n_joints))
                    forces = " ".join(
                        f"{math.sqrt(sum(s.link_wrench[k][c] ** 2 for c in range(3))):7.3f}"
                        for k in range(s.n_links)
                    )
                    print(
                        f"  t {s.stamp_ns * 1e-9:8.3f} s q [{q}] "
                        f"contact {'yes' if s.flags & STATE_FLAG_CONTACT else 'no '} "
                        f"|F| per link [{forces}] N",
                        flush=True,
                    )
                del sample
            if applied is None and now > give_up:
                raise SystemExit(
                    f"error: command seq {seq} not applied within {args.timeout} s "
                    "(rejected? see the node's /diagnostics)"
                )
            if watch_end is not None and now >= watch_end:
                break
    return 0


if __name__ == "__main__":
    sys.exit(main())
