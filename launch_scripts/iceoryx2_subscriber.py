#!/usr/bin/env python3
"""Print rheograsp's state samples as they arrive over iceoryx2 shared memory.

Waits on the `<prefix>/state/event` event, then drains `<prefix>/state`.
Needs the PyPI package `iceoryx2==0.10.0` (the release rheograsp is built with)
and a running `rheograsp node` on the same host.

    python3 launch_scripts/iceoryx2_subscriber.py                # every sample
    python3 launch_scripts/iceoryx2_subscriber.py --every 100    # 10 lines/s at 1 kHz
"""

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import iceoryx2 as iox2  # noqa: E402

from iceoryx2_layout import STATE_FLAG_CONTACT, make_node, open_state  # noqa: E402


def contact_force(s) -> float:
    """Sum over links of |force| (N) the object exerts on the hand."""
    return sum(
        math.sqrt(sum(s.link_wrench[link][k] ** 2 for k in range(3)))
        for link in range(s.n_links)
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="rheograsp", help="service-name prefix (default rheograsp)")
    ap.add_argument("--count", type=int, default=0, help="stop after N samples (0: run until Ctrl-C)")
    ap.add_argument("--every", type=int, default=1, help="print every K-th sample (default 1)")
    ap.add_argument("--buffer", type=int, default=16,
                    help="samples queued for this subscriber, at most the node's state_buffer (default 16)")
    ap.add_argument("--timeout", type=float, default=10.0,
                    help="seconds to wait for the node's services (default 10)")
    args = ap.parse_args()
    if args.every < 1 or args.buffer < 1 or args.count < 0:
        ap.error("--every and --buffer must be >= 1, --count >= 0")

    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    node = make_node("rheograsp_py_subscriber")
    subscriber, listener = open_state(node, args.prefix, args.buffer, args.timeout)
    print(f"subscribed to {args.prefix}/state", flush=True)

    received = 0
    last_seq = None
    gaps = 0
    try:
        while args.count == 0 or received < args.count:
            listener.timed_wait(iox2.Duration.from_millis(500))
            while args.count == 0 or received < args.count:
                sample = subscriber.receive()
                if sample is None:
                    break
                s = sample.payload().contents
                if last_seq is not None and s.seq != last_seq + 1:
                    gaps += s.seq - last_seq - 1
                last_seq = s.seq
                received += 1
                if received % args.every == 0:
                    q = " ".join(f"{s.joint_position[j]:+.5f}" for j in range(s.n_joints))
                    print(
                        f"seq {s.seq:8d} t {s.stamp_ns * 1e-9:9.4f} s cmd {s.command_seq:6d} "
                        f"q [{q}] contact {'yes' if s.flags & STATE_FLAG_CONTACT else 'no '} "
                        f"|F| {contact_force(s):8.3f} N support Fz {s.support_wrench[2]:+8.3f} N "
                        f"nodes {s.n_nodes}",
                        flush=True,
                    )
                del sample
    except KeyboardInterrupt:
        pass
    print(f"received {received} samples, {gaps} missed (slow subscriber: oldest overwritten)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
