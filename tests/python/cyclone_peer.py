"""Test peer on Eclipse Cyclone DDS for tests/node_dds.rs.

Run by the Rust tests inside their network namespace. It only talks DDS and
reports what it received as one JSON object on the last line of stdout; the
Rust test compares that with the closed-form values of its test double.

Modes:
  topics   send a joint command and bad commands; record every topic
  gripper  GripperCommand goals (free close, close on the object) + reset
  flood    10,000 JointState commands per second (killed by the test)
  probe    one command, wait for /joint_states to follow it
  trajectory  FollowJointTrajectory goals, then the joint_trajectory topic
  lockstep    record /clock and /joint_states of a lockstep node
  enhanced    GripperCommand goal and reset with the "enhanced" service mapping
  diagnostics the last /diagnostics after SECONDS
"""

import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "launch_scripts"))
# inside the tests' network namespace lo is the only interface: let Cyclone
# use multicast on it (it treats loopback as unicast-only by default)
os.environ.setdefault(
    "CYCLONEDDS_URI",
    '<CycloneDDS><Domain><General><Interfaces><NetworkInterface name="lo" multicast="true"/>'
    "</Interfaces></General></Domain></CycloneDDS>",
)

import rheograsp_dds as r  # noqa: E402

JOINTS = ["left_finger_joint", "right_finger_joint"]


def out(obj):
    print(json.dumps(obj), flush=True)


def joint_cmd(names, pos, vel=(), eff=()):
    return r.JointState(name=list(names), position=list(pos), velocity=list(vel), effort=list(eff))


def wait_first(reader, timeout=20.0):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        got = reader.take(N=64)
        if got:
            return got[-1]
        time.sleep(0.01)
    raise TimeoutError(f"nothing on {reader.topic.name} within {timeout} s")


def diag_dict(msg):
    st = msg.status[0]
    return {kv.key: kv.value for kv in st.values} | {"_level": st.level, "_message": st.message}


def mode_topics(args):
    left_target, left_effort, right_target, right_effort = (float(a) for a in args[:4])
    p = r.Peer()
    cmd_w = p.writer("rheograsp/joint_command", r.JointState)
    js = p.reader("joint_states", r.JointState, r.qos_default(1000))
    cl = p.reader("rheograsp/contact/left_finger", r.WrenchStamped)
    cr = p.reader("rheograsp/contact/right_finger", r.WrenchStamped)
    sup = p.reader("rheograsp/support_wrench", r.WrenchStamped)
    mesh = p.reader("rheograsp/mesh", r.Marker)
    nodes = p.reader("rheograsp/nodes", r.PointCloud2, r.qos_sensor())
    tf = p.reader("/tf", r.TFMessage)
    tfs = p.reader("/tf_static", r.TFMessage, r.qos_latched())
    desc = p.reader("robot_description", r.String, r.qos_latched())
    diag = p.reader("/diagnostics", r.DiagnosticArray)
    r.Peer.wait_matched([cmd_w, js, cl, cr, mesh, nodes, diag])
    wait_first(js)
    # count /joint_states over 2 s before commanding
    js.take(N=100000)
    t0 = time.monotonic()
    time.sleep(2.0)
    n_js = len(js.take(N=100000))
    js_rate = n_js / (time.monotonic() - t0)

    cmd_w.write(joint_cmd(JOINTS, [left_target, right_target], [], [left_effort, right_effort]))
    time.sleep(3.0)
    # bad input: 3 of each kind
    bad = [joint_cmd(["left_finger_joint", "elbow_joint"], [0.01, 0.01]),
           joint_cmd(JOINTS, [float("nan"), 0.01]),
           joint_cmd(JOINTS, [float("inf"), 0.01]),
           joint_cmd(JOINTS, [0.01]),
           joint_cmd(JOINTS, [0.01, 0.01], [0.0])]
    for _ in range(3):
        for m in bad:
            cmd_w.write(m)
            time.sleep(0.02)  # within the node's reader history (keep last 10)
    time.sleep(2.5)
    last_js = js.take(N=100000)[-1]
    res = {
        "joint_state_rate": js_rate,
        "joint_state": {"name": list(last_js.name), "position": list(last_js.position),
                        "velocity": list(last_js.velocity), "effort": list(last_js.effort),
                        "stamp_ns": r.stamp_ns(last_js.header.stamp)},
    }
    for key, rd in (("contact_left", cl), ("contact_right", cr), ("support", sup)):
        m = rd.take(N=1000)[-1]
        w = m.wrench
        res[key] = {"frame": m.header.frame_id, "force": [w.force.x, w.force.y, w.force.z],
                    "torque": [w.torque.x, w.torque.y, w.torque.z]}
    m = mesh.take(N=1000)[-1]
    res["mesh"] = {"type": m.type, "frame": m.header.frame_id, "n_points": len(m.points),
                   "points": [[q.x, q.y, q.z] for q in m.points], "n_colors": len(m.colors)}
    c = nodes.take(N=1000)[-1]
    res["cloud"] = {"frame": c.header.frame_id, "width": c.width, "height": c.height, "point_step": c.point_step,
                    "fields": [[f.name, f.offset, f.datatype, f.count] for f in c.fields],
                    "nodes": r.decode_cloud(c)}
    t = tf.take(N=1000)[-1]
    res["tf"] = [[x.header.frame_id, x.child_frame_id, [x.transform.translation.x, x.transform.translation.y,
                  x.transform.translation.z], [x.transform.rotation.x, x.transform.rotation.y,
                  x.transform.rotation.z, x.transform.rotation.w]] for x in t.transforms]
    ts = wait_first(tfs)
    res["tf_static"] = [[x.header.frame_id, x.child_frame_id] for x in ts.transforms]
    res["robot_description"] = wait_first(desc).data
    res["diagnostics"] = diag_dict(diag.take(N=100)[-1])
    out(res)


def mode_gripper(args):
    p = r.Peer()
    g = r.GripperClient(p)
    js = p.reader("joint_states", r.JointState)
    reset_w, reset_r, reset_req = p.trigger("rheograsp/reset")
    g.wait_ready()
    r.Peer.wait_matched([js, reset_w, reset_r])
    wait_first(js)
    res = {}
    free_target, object_target, object_effort = (float(a) for a in args[:3])
    for key, pos, eff in (("free", free_target, 0.0), ("object", object_target, object_effort)):
        accepted, status, result, feedback = g.run(pos, eff)
        res[key] = {"accepted": accepted, "status": status,
                    "result": None if result is None else {"position": result.position, "effort": result.effort,
                                                           "stalled": result.stalled,
                                                           "reached_goal": result.reached_goal},
                    "feedback_positions": [f.position for f in feedback],
                    "feedback_stalled": [f.stalled for f in feedback]}
    # a goal with NaN is rejected
    accepted, _, _, _ = g.run(float("nan"), 1.0)
    res["nan_goal_accepted"] = accepted
    rep = p.call(reset_w, reset_r, reset_req())
    time.sleep(0.5)
    js.take(N=10000)
    after = wait_first(js)
    res["reset"] = {"success": rep.success, "message": rep.message, "position": list(after.position)}
    out(res)


def mode_real(args):
    """The real scene: weight on the plate, a free close, a close on the
    object with a force limit, the contact wrenches, marker and cloud."""
    free_target, effort = float(args[0]), float(args[1])
    p = r.Peer()
    g = r.GripperClient(p)
    cl = p.reader("rheograsp/contact/left_finger", r.WrenchStamped)
    cr = p.reader("rheograsp/contact/right_finger", r.WrenchStamped)
    sup = p.reader("rheograsp/support_wrench", r.WrenchStamped)
    mesh = p.reader("rheograsp/mesh", r.Marker)
    nodes = p.reader("rheograsp/nodes", r.PointCloud2, r.qos_sensor())
    g.wait_ready()
    r.Peer.wait_matched([cl, cr, sup, mesh, nodes])
    time.sleep(1.0)

    def wrench(rd):
        m = wait_first(rd)
        w = m.wrench
        return {"frame": m.header.frame_id, "force": [w.force.x, w.force.y, w.force.z],
                "torque": [w.torque.x, w.torque.y, w.torque.z]}

    res = {"support_before": wrench(sup)}
    for key, pos, eff in (("free", free_target, 0.0), ("object", 0.0, effort)):
        accepted, status, result, feedback = g.run(pos, eff)
        res[key] = {"accepted": accepted, "status": status,
                    "result": None if result is None else {"position": result.position, "effort": result.effort,
                                                           "stalled": result.stalled,
                                                           "reached_goal": result.reached_goal},
                    "n_feedback": len(feedback)}
        cl.take(N=1000)
        cr.take(N=1000)
        res[key]["contact_left"] = wrench(cl)
        res[key]["contact_right"] = wrench(cr)
    mesh.take(N=100)
    nodes.take(N=100)
    m = wait_first(mesh)
    res["mesh"] = {"type": m.type, "n_points": len(m.points)}
    c = wait_first(nodes)
    res["cloud"] = {"width": c.width, "nodes": r.decode_cloud(c)}
    out(res)


def mode_record(args):
    """Command the gripper closed (5 N) after 2 s and record every
    /joint_states for SECONDS."""
    seconds = float(args[0])
    p = r.Peer()
    cmd_w = p.writer("rheograsp/joint_command", r.JointState)
    js = p.reader("joint_states", r.JointState, r.qos_default(100000))
    r.Peer.wait_matched([cmd_w, js])
    got = []
    t0 = time.monotonic()
    sent = False
    while time.monotonic() - t0 < seconds:
        if not sent and time.monotonic() - t0 > 2.0:
            cmd_w.write(joint_cmd(["left_finger_joint"], [0.0], [], [5.0]))
            sent = True
        for m in js.take(N=1000):
            got.append({"position": list(m.position), "velocity": list(m.velocity), "effort": list(m.effort)})
        time.sleep(0.01)
    out({"joint_states": got})


def mode_flood(args):
    rate, seconds = float(args[0]), float(args[1])
    p = r.Peer()
    cmd_w = p.writer("rheograsp/joint_command", r.JointState)
    r.Peer.wait_matched([cmd_w])
    print("FLOOD START", flush=True)
    n = 0
    t0 = time.monotonic()
    period = 1.0 / rate
    while time.monotonic() - t0 < seconds:
        q = 0.025 + 0.01 * math.sin(n * 0.001)
        cmd_w.write(joint_cmd(JOINTS, [q, q]))
        n += 1
        # keep the average rate; no sleeping below 1 ms granularity
        ahead = n * period - (time.monotonic() - t0)
        if ahead > 0.002:
            time.sleep(ahead)
    out({"sent": n, "seconds": time.monotonic() - t0})


def mode_probe(args):
    target = float(args[0])
    p = r.Peer()
    cmd_w = p.writer("rheograsp/joint_command", r.JointState)
    js = p.reader("joint_states", r.JointState)
    r.Peer.wait_matched([cmd_w, js])
    wait_first(js)
    cmd_w.write(joint_cmd(JOINTS, [target, target]))
    t_end = time.monotonic() + 10
    last = None
    while time.monotonic() < t_end:
        for m in js.take(N=100):
            last = list(m.position)
        if last and all(abs(x - target) < 1e-6 for x in last):
            break
        time.sleep(0.01)
    out({"position": last})


def mode_latency(args):
    """Command -> first /joint_states that reflects it: each command reverses
    the fingers' direction, so the first state whose velocity has the new
    sign is the first one computed after the command was applied."""
    n = int(args[0])
    # optional: comma-separated joints to command, and the two targets
    joints = args[1].split(",") if len(args) > 1 else JOINTS
    t_a, t_b = (float(args[2]), float(args[3])) if len(args) > 3 else (0.045, 0.035)
    p = r.Peer()
    cmd_w = p.writer("rheograsp/joint_command", r.JointState)
    js = p.reader("joint_states", r.JointState, r.qos_default(100))
    r.Peer.wait_matched([cmd_w, js])
    wait_first(js)
    time.sleep(1.0)
    lat = []
    for i in range(n + 10):
        target = t_a if i % 2 == 0 else t_b
        js.take(N=10000)
        last = None
        while last is None:
            got = js.take(N=100)
            last = got[-1] if got else None
        direction = 1.0 if target > last.position[0] else -1.0
        t0 = time.perf_counter()
        cmd_w.write(joint_cmd(joints, [target] * len(joints)))
        done = False
        while not done and time.perf_counter() - t0 < 1.0:
            for m in js.take(N=100):
                if m.velocity[0] * direction > 0:
                    done = True
                    break
        t1 = time.perf_counter()
        if done and i >= 10:  # the first 10 warm up
            lat.append(t1 - t0)
        time.sleep(0.03)
    lat.sort()
    q = lambda f: lat[min(len(lat) - 1, int(f * len(lat)))]
    out({"n": len(lat), "median_ms": 1e3 * q(0.5), "p99_ms": 1e3 * q(0.99), "max_ms": 1e3 * lat[-1]})


def js_record(reader, into):
    for m in reader.take(N=100000):
        into.append({"stamp_ns": r.stamp_ns(m.header.stamp), "position": list(m.position),
                     "velocity": list(m.velocity)})


def trajectory_result(status, result, feedback):
    return {"status": status,
            "error_code": None if result is None else result.error_code,
            "error_string": None if result is None else result.error_string,
            "feedback": [{"stamp_ns": r.stamp_ns(f.header.stamp), "joint_names": list(f.joint_names),
                          "desired": list(f.desired.positions), "actual": list(f.actual.positions),
                          "error": list(f.error.positions)} for f in feedback]}


def mode_trajectory(args):
    """FollowJointTrajectory: one point (Q_FINAL at T s) starting at a given
    wall-clock stamp (now + 0.5 s) with a goal tolerance, recording every
    /joint_states; the same goal with a tolerance it cannot meet in the goal
    time tolerance; a goal with non-increasing times. Then a two-point
    trajectory with velocities on the joint_trajectory topic."""
    q_final, duration, tol = float(args[0]), float(args[1]), float(args[2])
    p = r.Peer()
    fjt = r.TrajectoryClient(p)
    js = p.reader("joint_states", r.JointState, r.qos_default(100000))
    topic_w = p.writer("rheograsp/joint_trajectory", r.JointTrajectory)
    fjt.wait_ready()
    r.Peer.wait_matched([js, topic_w])
    wait_first(js)
    time.sleep(0.5)
    res = {}
    states = []

    def goal(points, start_ns, tolerance, time_tolerance):
        return r.FollowJointTrajectory_Goal(
            trajectory=r.trajectory(JOINTS, points, start_ns),
            goal_tolerance=[r.JointTolerance(name=j, position=tolerance) for j in JOINTS],
            goal_time_tolerance=r.duration_of(time_tolerance))

    js.take(N=100000)
    start = time.time_ns() + 500_000_000
    accepted, status, result, feedback = fjt.run(goal([(duration, [q_final, q_final])], start, tol, 0.5))
    time.sleep(0.3)
    js_record(js, states)
    res["goal"] = {"accepted": accepted, "start_ns": start, **trajectory_result(status, result, feedback),
                   "joint_states": states}

    # back to the start, then a tolerance that cannot be met in 50 ms
    q_start = states[0]["position"][0]
    accepted, status, result, feedback = fjt.run(goal([(duration, [q_start, q_start])], 0, tol, 0.5))
    res["back"] = {"accepted": accepted, "status": status}
    accepted, status, result, feedback = fjt.run(goal([(duration, [q_final, q_final])], 0, 1e-9, 0.05))
    res["tight"] = {"accepted": accepted, **trajectory_result(status, result, [])}
    accepted, _, _, _ = fjt.run(goal([(0.5, [q_final, q_final]), (0.5, [q_start, q_start])], 0, tol, 0.5))
    res["bad_times_accepted"] = accepted

    # the topic: Hermite through two points with velocities
    time.sleep(0.5)
    js.take(N=100000)
    start = time.time_ns() + 300_000_000
    pts = [(0.4, [0.035, 0.035], [0.01, 0.01]), (0.8, [0.038, 0.038], [0.0, 0.0])]
    topic_w.write(r.trajectory(JOINTS, pts, start))
    time.sleep(0.3 + 0.8 + 0.5)
    states = []
    js_record(js, states)
    res["topic"] = {"start_ns": start, "points": pts, "joint_states": states}
    out(res)


def mode_lockstep(args):
    """Record /clock and /joint_states of a lockstep node for SECONDS, with a
    command closing both fingers fully sent after 1 s."""
    seconds = float(args[0])
    p = r.Peer()
    clock = p.reader("/clock", r.Clock, r.qos_default(100000))
    js = p.reader("joint_states", r.JointState, r.qos_default(100000))
    cmd_w = p.writer("rheograsp/joint_command", r.JointState)
    r.Peer.wait_matched([clock, js, cmd_w])
    clocks, states = [], []
    t0 = time.monotonic()
    sent = False
    while time.monotonic() - t0 < seconds:
        if not sent and time.monotonic() - t0 > 1.0:
            cmd_w.write(joint_cmd(JOINTS, [0.0, 0.0]))
            sent = True
        clocks.extend(r.stamp_ns(m.clock) for m in clock.take(N=100000))
        js_record(js, states)
        time.sleep(0.002)
    out({"wall_s": time.monotonic() - t0, "clock_ns": clocks, "joint_states": states})


def mode_enhanced(args):
    """The enhanced (rmw_fastrtps) service mapping: headerless requests and
    replies for the GripperCommand action and the reset service."""
    target = float(args[0])
    p = r.Peer(mapping="enhanced")
    g = r.GripperClient(p)
    js = p.reader("joint_states", r.JointState)
    reset_w, reset_r, reset_req = p.trigger("rheograsp/reset")
    g.wait_ready()
    r.Peer.wait_matched([js, reset_w, reset_r])
    wait_first(js)
    accepted, status, result, feedback = g.run(target, 0.0)
    res = {"accepted": accepted, "status": status,
           "result": None if result is None else {"position": result.position, "reached_goal": result.reached_goal},
           "n_feedback": len(feedback)}
    rep = p.call(reset_w, reset_r, reset_req())
    time.sleep(0.5)
    js.take(N=10000)
    res["reset"] = {"success": rep.success, "message": rep.message, "position": list(wait_first(js).position)}
    out(res)


def mode_diagnostics(args):
    seconds = float(args[0])
    p = r.Peer()
    diag = p.reader("/diagnostics", r.DiagnosticArray)
    r.Peer.wait_matched([diag])
    print("DIAG READY", flush=True)
    time.sleep(seconds)
    diag.take(N=100)
    out(diag_dict(wait_first(diag)))


if __name__ == "__main__":
    {"topics": mode_topics, "gripper": mode_gripper, "flood": mode_flood, "probe": mode_probe, "real": mode_real,
     "record": mode_record, "latency": mode_latency, "trajectory": mode_trajectory, "lockstep": mode_lockstep,
     "enhanced": mode_enhanced, "diagnostics": mode_diagnostics}[sys.argv[1]](sys.argv[2:])
