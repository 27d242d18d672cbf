#!/usr/bin/env python3
"""Scripted grasp over DDS: open, close on the object with a force limit,
hold, open again, printing the contact forces the node publishes.

Talks to `rheograsp node` through Eclipse Cyclone DDS (pip install cyclonedds),
no ROS 2 install needed. Uses the GripperCommand action
<ns>/rheograsp/gripper_cmd and reads <ns>/rheograsp/contact/<link> and
<ns>/joint_states. Run it where the node's DDS traffic is (e.g. in the same
network namespace, see launch_scripts/node_in_netns.sh).

  python3 launch_scripts/grasp_client.py --close-to 0.0 --max-effort 3 --open-to 0.04
"""

import argparse
import os
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rheograsp_dds as r  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--namespace", default="/", help="node namespace (default /)")
    ap.add_argument("--links", default="left_finger,right_finger", help="contact links, comma separated")
    ap.add_argument("--open-to", type=float, default=0.04, help="open position (m)")
    ap.add_argument("--close-to", type=float, default=0.0, help="closing target (m)")
    ap.add_argument("--max-effort", type=float, default=3.0, help="effort limit while closing (N)")
    ap.add_argument("--hold", type=float, default=1.0, help="hold time after closing (s)")
    ap.add_argument("--print-rate", type=float, default=10.0, help="contact force lines per second")
    args = ap.parse_args()

    peer = r.Peer(ns=args.namespace)
    grip = r.GripperClient(peer)
    links = [l for l in args.links.split(",") if l]
    contact = {l: peer.reader(f"rheograsp/contact/{l}", r.WrenchStamped) for l in links}
    js = peer.reader("joint_states", r.JointState)
    print(f"waiting for the node in namespace {args.namespace} ...", flush=True)
    grip.wait_ready()
    r.Peer.wait_matched([js, *contact.values()])

    stop = threading.Event()

    def printer():
        last = {l: None for l in links}
        while not stop.is_set():
            for l, rd in contact.items():
                got = rd.take(N=1000)
                if got:
                    last[l] = got[-1].wrench.force
            q = js.take(N=1000)
            pos = list(q[-1].position) if q else None
            parts = [f"{l}: F=({f.x:+.3f}, {f.y:+.3f}, {f.z:+.3f}) N" for l, f in last.items() if f is not None]
            if pos is not None:
                parts.insert(0, "q=[" + ", ".join(f"{x:.4f}" for x in pos) + "] m")
            if parts:
                print("  " + "  ".join(parts), flush=True)
            time.sleep(1.0 / args.print_rate)

    th = threading.Thread(target=printer, daemon=True)
    th.start()
    ok = True
    for label, pos, eff in (("open", args.open_to, 0.0), ("close", args.close_to, args.max_effort)):
        print(f"{label}: position {pos} m, max_effort {eff} N", flush=True)
        accepted, status, result, feedback = grip.run(pos, eff)
        if not accepted:
            print(f"{label}: goal rejected", flush=True)
            ok = False
            continue
        print(f"{label}: {status}: position {result.position:.4f} m, effort {result.effort:+.3f} N, "
              f"stalled={result.stalled}, reached_goal={result.reached_goal} ({len(feedback)} feedback)", flush=True)
    time.sleep(args.hold)
    accepted, status, result, _ = grip.run(args.open_to, 0.0)
    print(f"release: {status}: position {result.position:.4f} m", flush=True)
    stop.set()
    th.join()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
