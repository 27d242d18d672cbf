//! Interoperability of the node with Eclipse Cyclone DDS (PyPI
//! `cyclonedds`, a DDS implementation no one here wrote). Every test runs in
//! a network namespace of its own (tests/common_netns), with the node
//! in-process on the test double of tests/common_node and a Python peer
//! (tests/python/cyclone_peer.py) as a subprocess. Expected values come from
//! the double's closed forms, not from the node's code.

mod common_netns;
mod common_node;

use common_node::*;
use rheograsp::node::{run_node, NodeConfig, RosEnvironment, RunOptions};
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The node's defaults for the test double: both fingers are independent
/// joints there, and no iceoryx2 (tests run in parallel; shared memory is
/// not namespaced).
fn toy_config() -> NodeConfig {
    let mut cfg = NodeConfig::default();
    cfg.gripper.joints = vec!["left_finger_joint".into(), "right_finger_joint".into()];
    cfg.shm.enabled = false;
    cfg
}

fn peer_script() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python/cyclone_peer.py")
}

struct RunningNode {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<(), String>>>,
}

impl RunningNode {
    fn start(cfg: NodeConfig, sim: ToyGripper) -> Self {
        Self::start_sim(cfg, Box::new(sim))
    }
    fn start_sim(cfg: NodeConfig, sim: Box<dyn rheograsp::node::NodeSimulation>) -> Self {
        init_test_log();
        let stop = Arc::new(AtomicBool::new(false));
        let opts = RunOptions {
            stop: Some(stop.clone()),
            run_for: Some(Duration::from_secs(300)),
            ..Default::default()
        };
        let env = RosEnvironment::resolve(|_| None).unwrap();
        let thread =
            std::thread::spawn(move || run_node(cfg, env, sim, opts).map_err(|e| e.to_string()));
        Self {
            stop,
            thread: Some(thread),
        }
    }
    fn alive(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }
    fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let r = self.thread.take().unwrap().join().expect("node thread");
        r.expect("node returned an error");
    }
}

fn run_peer(args: &[&str]) -> Value {
    let out = Command::new("python3")
        .arg(peer_script())
        .args(args)
        .stderr(Stdio::inherit())
        .output()
        .expect("python3");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "peer {args:?} failed ({}):\n{stdout}",
        out.status
    );
    let last = stdout.lines().last().expect("peer printed nothing");
    serde_json::from_str(last).unwrap_or_else(|e| panic!("peer output not JSON ({e}): {last}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn vec3(v: &Value) -> [f64; 3] {
    [f(&v[0]), f(&v[1]), f(&v[2])]
}

fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, expected {want} ± {tol}"
    );
}

#[test]
fn cyclone_peer_commands_joints_and_receives_every_topic() {
    if !common_netns::have_cyclonedds()
        || !common_netns::enter("cyclone_peer_commands_joints_and_receives_every_topic")
    {
        return;
    }
    let cfg = toy_config();
    let node = RunningNode::start(cfg.clone(), ToyGripper::new());
    // left closes on the disc with a 5 N limit, right with 2 N
    let (lt, le, rt, re) = (0.0, 5.0, 0.0, 2.0);
    let res = run_peer(&[
        "topics",
        &lt.to_string(),
        &le.to_string(),
        &rt.to_string(),
        &re.to_string(),
    ]);
    assert!(node.alive(), "node stopped during the test");
    node.stop();

    // /joint_states at the configured rate
    assert_close(
        "joint_states rate (Hz)",
        f(&res["joint_state_rate"]),
        cfg.clock.publish_rate,
        0.1 * cfg.clock.publish_rate,
    );
    // fingers stop where the disc's force equals the effort limit
    let js = &res["joint_state"];
    assert_eq!(
        js["name"],
        serde_json::json!(["left_finger_joint", "right_finger_joint"])
    );
    let (ql, qr) = (f(&js["position"][0]), f(&js["position"][1]));
    assert_close("left finger (m)", ql, R - le / K, 1e-9);
    assert_close("right finger (m)", qr, R - re / K, 1e-9);
    assert_close("left effort (N)", f(&js["effort"][0]), -le, 1e-6);
    assert_close("right effort (N)", f(&js["effort"][1]), -re, 1e-6);
    assert_close("left velocity", f(&js["velocity"][0]), 0.0, 1e-9);

    // contact wrenches in the link frames: the disc pushes each finger
    // outwards, i.e. along +y of its own link frame, acting LINK_Z below
    // the link origin
    for (key, limit, frame) in [
        ("contact_left", le, "left_finger"),
        ("contact_right", re, "right_finger"),
    ] {
        let w = &res[key];
        assert_eq!(w["frame"], frame);
        let fo = vec3(&w["force"]);
        let to = vec3(&w["torque"]);
        for (i, want) in [0.0, limit, 0.0].iter().enumerate() {
            assert_close(&format!("{key} force[{i}]"), fo[i], *want, 1e-6);
        }
        for (i, want) in [LINK_Z * limit, 0.0, 0.0].iter().enumerate() {
            assert_close(&format!("{key} torque[{i}]"), to[i], *want, 1e-6);
        }
    }
    let sup = vec3(&res["support"]["force"]);
    assert_close("support force z", sup[2], -M * G, 1e-9);
    assert_eq!(res["support"]["frame"], "world");

    // the point cloud: centre + ring, flattened and flagged where a finger is
    let cloud = &res["cloud"];
    assert_eq!(cloud["frame"], "world");
    assert_eq!(cloud["width"].as_u64(), Some(N_RING as u64 + 1));
    assert_eq!(
        cloud["fields"],
        serde_json::json!([
            ["x", 0, 7, 1],
            ["y", 4, 7, 1],
            ["z", 8, 7, 1],
            ["contact", 12, 2, 1]
        ])
    );
    let nodes = cloud["nodes"].as_array().unwrap();
    let mut touching = 0;
    for (i, n) in nodes.iter().enumerate().skip(1) {
        let a = 2.0 * std::f64::consts::PI * (i - 1) as f64 / N_RING as f64;
        let (x, y) = (R * a.cos(), R * a.sin());
        let want_contact = y >= ql || y <= -qr;
        let want_y = y.clamp(-qr, ql);
        assert_close(&format!("node {i} x"), f(&n[0]), x, 1e-6);
        assert_close(&format!("node {i} y"), f(&n[1]), want_y, 1e-6);
        assert_eq!(
            n[3].as_u64() == Some(1),
            want_contact,
            "contact flag of node {i}"
        );
        touching += usize::from(want_contact);
    }
    assert!(touching > 0, "the fingers must flatten some ring nodes");

    // the mesh marker: a TRIANGLE_LIST with one triangle per surface
    // triangle, its vertices at the cloud's node positions
    let mesh = &res["mesh"];
    assert_eq!(mesh["type"].as_i64(), Some(11));
    assert_eq!(mesh["n_points"].as_u64(), Some(3 * N_RING as u64));
    assert_eq!(mesh["n_colors"].as_u64(), Some(3 * N_RING as u64));
    let pts = mesh["points"].as_array().unwrap();
    for (k, p) in pts.iter().enumerate() {
        let node = match k % 3 {
            0 => 0,
            1 => 1 + k / 3,
            _ => 1 + (k / 3 + 1) % N_RING,
        };
        for d in 0..3 {
            assert_close("marker vertex", f(&p[d]), f(&nodes[node][d]), 1e-6);
        }
    }

    // tf: moving finger frames; tf_static: world → base_link
    let tf = res["tf"].as_array().unwrap();
    assert_eq!(tf.len(), 2);
    assert_eq!(tf[0][0], "base_link");
    assert_eq!(tf[0][1], "left_finger");
    assert_close("tf left y", f(&tf[0][2][1]), ql, 1e-9);
    assert_close("tf right y", f(&tf[1][2][1]), -qr, 1e-9);
    assert_close("tf right rotation z", f(&tf[1][3][2]).abs(), 1.0, 1e-9);
    assert_eq!(
        res["tf_static"],
        serde_json::json!([["world", "base_link"]])
    );
    assert_eq!(res["robot_description"], URDF);

    // bad input: 3 unknown-joint, 6 non-finite, 6 length-mismatch messages,
    // each counted; the physics kept its rate
    let d = &res["diagnostics"];
    let count = |k: &str| -> u64 {
        d[k].as_str()
            .unwrap_or_else(|| panic!("diagnostics lack {k:?}: {d}"))
            .parse()
            .unwrap()
    };
    assert_eq!(count("rejected unknown joint"), 3);
    assert_eq!(count("rejected non-finite value"), 6);
    assert_eq!(count("rejected array length mismatch"), 6);
    let rate: f64 = d["physics rate (Hz)"].as_str().unwrap().parse().unwrap();
    assert_close(
        "physics rate (Hz)",
        rate,
        cfg.clock.physics_rate,
        0.05 * cfg.clock.physics_rate,
    );
}

#[test]
fn cyclone_gripper_action_reaches_free_goal_and_stalls_on_the_object() {
    if !common_netns::have_cyclonedds()
        || !common_netns::enter("cyclone_gripper_action_reaches_free_goal_and_stalls_on_the_object")
    {
        return;
    }
    let mut cfg = toy_config();
    cfg.gripper.goal_tolerance = 0.001;
    let node = RunningNode::start(cfg.clone(), ToyGripper::new());
    // close to 0.025 m (outside the disc of radius 0.02: nothing touched),
    // then to 0 with a 3 N limit: it stops on the disc at R − 3/K
    let (free, effort) = (0.025, 3.0);
    let res = run_peer(&["gripper", &free.to_string(), "0.0", &effort.to_string()]);
    assert!(node.alive());
    node.stop();

    let g = &res["free"];
    assert_eq!(g["accepted"], true);
    assert_eq!(g["status"], "SUCCEEDED");
    assert_eq!(g["result"]["reached_goal"], true);
    assert_eq!(g["result"]["stalled"], false);
    assert_close(
        "free result position",
        f(&g["result"]["position"]),
        free,
        cfg.gripper.goal_tolerance,
    );
    assert_close("free effort", f(&g["result"]["effort"]), 0.0, 1e-9);
    let fb: Vec<f64> = g["feedback_positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(f)
        .collect();
    // closing 15 mm at 50 mm/s takes ≈ 0.3 s: feedback at 20 Hz while closing
    assert!(fb.len() >= 4, "feedback while closing: {fb:?}");
    assert!(
        fb.windows(2).all(|w| w[1] <= w[0] + 1e-12),
        "feedback not closing: {fb:?}"
    );

    let o = &res["object"];
    assert_eq!(o["accepted"], true);
    // allow_stalling = false (the default): a stall aborts, with stalled set
    assert_eq!(o["status"], "ABORTED");
    assert_eq!(o["result"]["stalled"], true);
    assert_eq!(o["result"]["reached_goal"], false);
    assert_close(
        "stall position",
        f(&o["result"]["position"]),
        stall_position(effort),
        1e-9,
    );
    assert_close("stall effort", f(&o["result"]["effort"]), -effort, 1e-6);
    let stalled: Vec<bool> = o["feedback_stalled"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_bool().unwrap())
        .collect();
    assert!(
        stalled.len() >= 10,
        "feedback during 1 s of stall: {stalled:?}"
    );
    assert!(!stalled[0] && *stalled.last().unwrap());

    assert_eq!(res["nan_goal_accepted"], false);
    assert_eq!(res["reset"]["success"], true);
    assert_eq!(res["reset"]["position"], serde_json::json!([Q0, Q0]));
}

fn rss_kib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap();
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap()
}

#[test]
fn cyclone_flood_and_dying_peer_do_not_stop_the_node() {
    if !common_netns::have_cyclonedds()
        || !common_netns::enter("cyclone_flood_and_dying_peer_do_not_stop_the_node")
    {
        return;
    }
    let cfg = toy_config();
    let sim = ToyGripper::new();
    let steps = sim.steps_taken.clone();
    let node = RunningNode::start(cfg.clone(), sim);
    // 10,000 commands/s for 10 s
    let mut flood = Command::new("python3")
        .arg(peer_script())
        .args(["flood", "10000", "10"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = flood.stdout.take().unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(stdout));
    loop {
        let l = lines.next().expect("flood peer ended early").unwrap();
        if l.contains("FLOOD START") {
            break;
        }
    }
    std::thread::sleep(Duration::from_secs(2)); // warm-up: buffers reach their size
    let rss0 = rss_kib();
    let t0 = std::time::Instant::now();
    let steps0 = steps.load(Ordering::Relaxed);
    std::thread::sleep(Duration::from_secs(7));
    let rss1 = rss_kib();
    let steps1 = steps.load(Ordering::Relaxed);
    let dt = t0.elapsed().as_secs_f64();
    let summary: Value =
        serde_json::from_str(&lines.next().expect("flood summary").unwrap()).unwrap();
    flood.wait().unwrap();
    let sent = f(&summary["sent"]);
    eprintln!(
        "flood: {sent} commands in {:.1} s; RSS {rss0} → {rss1} KiB; physics {:.0} Hz",
        f(&summary["seconds"]),
        (steps1 - steps0) as f64 / dt
    );
    assert!(sent >= 90_000.0, "the peer sent only {sent} commands");
    assert!(
        rss1 < rss0 + 16 * 1024,
        "RSS grew from {rss0} to {rss1} KiB during the flood"
    );
    let rate = (steps1 - steps0) as f64 / dt;
    assert_close(
        "physics rate during the flood",
        rate,
        cfg.clock.physics_rate,
        0.05 * cfg.clock.physics_rate,
    );

    // a peer killed mid-flood
    let mut victim = Command::new("python3")
        .arg(peer_script())
        .args(["flood", "10000", "30"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(4));
    victim.kill().unwrap(); // SIGKILL
    victim.wait().unwrap();
    std::thread::sleep(Duration::from_secs(1));
    assert!(node.alive(), "the node stopped when its peer was killed");
    // and a new peer is served
    let res = run_peer(&["probe", "0.03"]);
    for i in 0..2 {
        assert_close("probe position", f(&res["position"][i]), 0.03, 1e-6);
    }
    node.stop();
}

/// The shipped scene (GraspSim: the URDF parallel gripper, a 40 mm disc of
/// sweets material 1, 2D, dynamic hand) served over DDS: the plate carries
/// the disc's weight, a free close reaches its goal without contact, a close
/// on the disc with a 5 N limit stalls with the fingers pressing 5 N on it.
#[test]
fn cyclone_real_scene_fingers_close_and_contact_force_appears() {
    if !common_netns::have_cyclonedds()
        || !common_netns::enter("cyclone_real_scene_fingers_close_and_contact_force_appears")
    {
        return;
    }
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/node.toml");
    let mut cfg = NodeConfig::load(&file).unwrap();
    cfg.shm.enabled = false;
    let sim = rheograsp::node::build_simulation(&cfg, &file).unwrap();
    // independent figures: the object's weight from its scene values, the
    // surface triangle count from the mesh GraspSim built
    let scene = &cfg.scene.object;
    let (rho, r, t) = (scene.density, scene.radius.unwrap(), scene.thickness);
    let weight = rho * std::f64::consts::PI * r * r * t * scene.gravity;
    let probe = rheograsp::node::GraspNodeSim::from_config(&cfg, &file).unwrap();
    let n_tris = probe.grasp_sim().surface_triangles().len();
    let n_nodes = probe.grasp_sim().node_positions().len();
    drop(probe);
    let node = RunningNode::start_sim(cfg.clone(), sim);
    let (free, limit) = (0.0235, 5.0);
    let res = run_peer(&["real", &free.to_string(), &limit.to_string()]);
    assert!(node.alive());
    node.stop();

    // resting on the plate: the plate reads the weight, downwards
    let sup = vec3(&res["support_before"]["force"]);
    assert_close("plate force z (N)", sup[2], -weight, 0.05 * weight);
    assert_close("plate force y (N)", sup[1], 0.0, 0.05 * weight);

    let g = &res["free"];
    assert_eq!(g["status"], "SUCCEEDED", "{g}");
    assert_eq!(g["result"]["reached_goal"], true);
    assert_close(
        "free position (m)",
        f(&g["result"]["position"]),
        free,
        cfg.gripper.goal_tolerance,
    );
    for k in ["contact_left", "contact_right"] {
        let fo = vec3(&g[k]["force"]);
        assert_eq!(fo, [0.0; 3], "{k} before touching: {fo:?}");
    }

    let o = &res["object"];
    assert_eq!(o["status"], "ABORTED", "{o}");
    assert_eq!(o["result"]["stalled"], true);
    assert_eq!(o["result"]["reached_goal"], false);
    let q = f(&o["result"]["position"]);
    assert!(
        q > 0.0 && q < free,
        "stalled at {q} m, expected on the disc"
    );
    assert_close("stall effort (N)", f(&o["result"]["effort"]), -limit, 1e-6);
    // stalled = (nearly) static. One motor drives both fingers (the right
    // finger mimics the left with multiplier 1), so by virtual work the
    // limited motor force balances the sum of the two contact forces along
    // the closing axis
    let mut sum = 0.0;
    for k in ["contact_left", "contact_right"] {
        let fo = vec3(&o[k]["force"]);
        let norm = (fo[0] * fo[0] + fo[1] * fo[1] + fo[2] * fo[2]).sqrt();
        eprintln!("{k}: force {fo:?} N in its link frame");
        assert!(norm > 0.5, "{k}: no contact force ({norm} N)");
        sum += norm;
        assert_eq!(
            o[k]["frame"],
            k.replace("contact_", "").to_string() + "_finger"
        );
    }
    assert_close("sum of finger forces (N)", sum, limit, 0.1 * limit);
    // the marker: 3 vertices per surface triangle; the cloud: every node,
    // some touching
    assert_eq!(res["mesh"]["type"].as_i64(), Some(11));
    assert_eq!(res["mesh"]["n_points"].as_u64(), Some(3 * n_tris as u64));
    assert_eq!(res["cloud"]["width"].as_u64(), Some(n_nodes as u64));
    let touching = res["cloud"]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n[3].as_u64() == Some(1))
        .count();
    assert!(touching >= 2, "{touching} nodes touch the fingers");
}

/// iceoryx2 and DDS side by side on the real scene: a Python iceoryx2
/// subscriber (PyPI iceoryx2 0.10.0) receives every physics step of a 10 s
/// run (seq without gaps, at 1 kHz), and every /joint_states a Cyclone DDS
/// peer receives is one of those samples, value for value.
#[test]
fn cyclone_and_iceoryx2_see_the_same_states() {
    if !common_netns::have_cyclonedds()
        || !common_netns::enter("cyclone_and_iceoryx2_see_the_same_states")
    {
        return;
    }
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/node.toml");
    let mut cfg = NodeConfig::load(&file).unwrap();
    cfg.shm.config.prefix = format!("rheograsp_nodetest_{}", std::process::id());
    let sim = rheograsp::node::build_simulation(&cfg, &file).unwrap();
    let node = RunningNode::start_sim(cfg.clone(), sim);
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/python/node_shm_record.py");
    let mut shm = Command::new("python3")
        .arg(script)
        .args([cfg.shm.config.prefix.as_str(), "10"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(shm.stdout.take().unwrap()));
    assert_eq!(lines.next().unwrap().unwrap(), "ready");
    let dds = run_peer(&["record", "9"]);
    let rec: Value = serde_json::from_str(&lines.next().expect("shm record").unwrap()).unwrap();
    assert!(shm.wait().unwrap().success());
    assert!(node.alive());
    node.stop();

    let seq: Vec<u64> = rec["seq"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert!(seq.len() >= 9_500, "{} samples in 10 s", seq.len());
    assert!(
        seq.windows(2).all(|w| w[1] == w[0] + 1),
        "iceoryx2 samples with gaps"
    );
    let stamps: Vec<u64> = rec["stamp_ns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    for (k, s) in seq.iter().zip(&stamps) {
        assert_eq!(*s, k * 1_000_000, "stamp of step {k} = sim time");
    }
    let key =
        |v: &Value| -> String { format!("{}|{}|{}", v["position"], v["velocity"], v["effort"]) };
    let positions = rec["position"].as_array().unwrap();
    let mut index = std::collections::HashMap::new();
    for i in 0..seq.len() {
        let v = serde_json::json!({
            "position": positions[i],
            "velocity": rec["velocity"][i],
            "effort": rec["effort"][i],
        });
        let e = index.entry(key(&v)).or_insert((seq[i], 0usize));
        e.1 += 1;
    }
    let js = dds["joint_states"].as_array().unwrap();
    assert!(js.len() >= 500, "{} joint_states", js.len());
    let mut matched = 0;
    let mut moving = 0;
    let mut unique = 0;
    for m in js {
        if let Some(&(k, count)) = index.get(&key(m)) {
            matched += 1;
            // a state seen at one step only (the fingers moving) dates the
            // publication: it must be a publish step (every 10th at 100 Hz)
            if count == 1 {
                unique += 1;
                assert_eq!(k % 10, 0, "joint_states at step {k}: not a publish step");
            }
        }
        moving += usize::from(f(&m["velocity"][0]) != 0.0);
    }
    assert!(moving > 10, "the fingers must move during the run");
    assert!(unique > 10, "{unique} joint_states dated to one step");
    // joint_states published before the iceoryx2 subscriber connected or
    // after it left have no partner; every other one must match
    assert!(
        matched as f64 >= 0.95 * js.len() as f64,
        "{matched} of {} joint_states found among the iceoryx2 samples",
        js.len()
    );
    let cmd: Vec<u64> = rec["command_seq"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert!(cmd.iter().all(|&c| c == 0), "no iceoryx2 command was sent");
}

/// iceoryx2 nodes of process `pid` that are dead (left behind).
fn dead_nodes_of(pid: u32) -> usize {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    let mut n = 0;
    Node::<ipc::Service>::list(iceoryx2::config::Config::global_config(), |state| {
        if let NodeState::Dead(view) = &state {
            if view
                .details()
                .as_ref()
                .is_some_and(|d| d.process_id().value() as u32 == pid)
            {
                n += 1;
            }
        }
        CallbackProgression::Continue
    })
    .unwrap();
    n
}

fn wait_for_line(lines: &mut impl Iterator<Item = std::io::Result<String>>, needle: &str) {
    for l in lines.by_ref() {
        let l = l.expect("node stderr");
        eprintln!("node: {l}");
        if l.contains(needle) {
            return;
        }
    }
    panic!("the node exited before printing {needle:?}");
}

/// `rheograsp node` killed with SIGKILL leaves its iceoryx2 services behind;
/// started again it cleans them up, serves again, and stops cleanly on
/// SIGTERM.
#[test]
fn node_binary_restarts_after_kill_9() {
    if !common_netns::have_cyclonedds() || !common_netns::enter("node_binary_restarts_after_kill_9")
    {
        return;
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let prefix = format!("rheograsp_restart_{}", std::process::id());
    let text = std::fs::read_to_string(root.join("config/node.toml"))
        .unwrap()
        .replace("\"../urdf/", &format!("\"{}/urdf/", root.display()))
        .replace("prefix = \"rheograsp\"", &format!("prefix = \"{prefix}\""));
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("node.toml");
    std::fs::write(&cfg, text).unwrap();
    let start = || {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rheograsp"))
            .args([
                "node",
                "--require-loopback-only",
                "--run-for",
                "60",
                "--config",
            ])
            .arg(&cfg)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let lines = std::io::BufRead::lines(std::io::BufReader::new(child.stderr.take().unwrap()));
        (child, lines)
    };
    let (mut first, mut lines) = start();
    wait_for_line(&mut lines, "iceoryx2: publishing");
    std::thread::sleep(Duration::from_millis(500));
    let pid1 = first.id();
    first.kill().unwrap(); // SIGKILL
    first.wait().unwrap();
    let t = std::time::Instant::now();
    while dead_nodes_of(pid1) == 0 {
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "killed node not seen as dead"
        );
        std::thread::sleep(Duration::from_millis(20));
    }

    let (mut second, mut lines) = start();
    wait_for_line(&mut lines, "iceoryx2: publishing");
    assert_eq!(
        dead_nodes_of(pid1),
        0,
        "the killed node's resources were not cleaned"
    );
    // it serves: a subscriber gets its steps
    let out = Command::new("python3")
        .arg(root.join("tests/python/node_shm_record.py"))
        .args([prefix.as_str(), "2"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let rec: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    let n = rec["seq"].as_array().unwrap().len();
    assert!(n >= 1500, "{n} samples in 2 s from the restarted node");
    let pid = second.id().to_string();
    assert!(Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .unwrap()
        .success());
    let drain = std::thread::spawn(move || lines.for_each(drop));
    let status = second.wait().unwrap();
    drain.join().unwrap();
    assert!(status.success(), "SIGTERM: {status}");
}

/// The toy servo (tests/common_node) following a target r(t): dq/dt =
/// sat(KP·(r − q), V_MAX), integrated with the node's step `h` the way the
/// double steps (explicit Euler). An independent model of what the
/// positions must be, given the target the trajectory defines.
fn servo_response(q0: f64, h: f64, t_end: f64, r: impl Fn(f64) -> f64) -> Vec<f64> {
    let mut q = q0;
    let n = (t_end / h).ceil() as usize;
    let mut out = Vec::with_capacity(n + 1);
    out.push(q);
    for k in 0..n {
        let e = r(k as f64 * h) - q;
        q += e.signum() * (KP * e.abs()).min(V_MAX) * h;
        out.push(q);
    }
    out
}

/// (stamp s relative to `start_ns`, left position) of recorded /joint_states.
fn stamped_positions(states: &Value, start_ns: i64) -> Vec<(f64, f64)> {
    states
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let t = (m["stamp_ns"].as_i64().unwrap() - start_ns) as f64 * 1e-9;
            (t, f(&m["position"][0]))
        })
        .collect()
}

/// FollowJointTrajectory (what MoveIt drives) and the joint_trajectory
/// topic, on the test double in real time. A single point q_f at T from
/// the state at activation is a ramp of slope v = (q_f − q0)/T; the
/// double's first-order servo (gain KP, not saturated as KP·|v|/KP < V_MAX)
/// follows a ramp with the closed-form lag q(t) = r(t) − (v/KP)(1 − e^(−KP t)),
/// so at the trajectory's time T it is |v|/KP (1 − e^(−KP T)) = 0.5 mm short
/// of q_f: that is the tolerance at T. Each /joint_states is compared with
/// the closed form at its own stamp within |v|·10 ms = 0.1 mm: in real time
/// the trajectory is sampled at wall-clock time while the servo advances by
/// whole 1 ms steps, so a late wake-up of the physics thread (caught up
/// within `MAX_CATCH_UP`) shows as a lag of that many ms; on this loaded
/// 2-core machine up to 5.6 ms was seen.
#[test]
fn cyclone_follow_joint_trajectory_and_trajectory_topic() {
    if !common_netns::have_cyclonedds()
        || !common_netns::enter("cyclone_follow_joint_trajectory_and_trajectory_topic")
    {
        return;
    }
    let cfg = toy_config();
    let h = 1.0 / cfg.clock.physics_rate;
    let node = RunningNode::start(cfg.clone(), ToyGripper::new());
    let (q_f, big_t, tol) = (0.03, 1.0, 2e-4);
    let res = run_peer(&[
        "trajectory",
        &q_f.to_string(),
        &big_t.to_string(),
        &tol.to_string(),
    ]);
    assert!(node.alive());
    node.stop();

    let g = &res["goal"];
    assert_eq!(g["accepted"], true);
    assert_eq!(g["status"], "SUCCEEDED", "{}", g["error_string"]);
    assert_eq!(g["error_code"].as_i64(), Some(0));
    let v = (q_f - Q0) / big_t;
    let lag = v.abs() / KP;
    assert!(
        KP * lag < V_MAX,
        "the servo must not saturate for this test"
    );
    let closed_form = |t: f64| -> f64 {
        if t <= 0.0 {
            Q0
        } else if t <= big_t {
            Q0 + v * t - v / KP * (1.0 - (-KP * t).exp())
        } else {
            let e_t = -v / KP * (1.0 - (-KP * big_t).exp());
            q_f + e_t * (-KP * (t - big_t)).exp()
        }
    };
    let start = g["start_ns"].as_i64().unwrap();
    let states = stamped_positions(&g["joint_states"], start);
    assert!(states.len() > 100, "{} joint_states", states.len());
    let track_tol = v.abs() * 0.010;
    let mut worst: f64 = 0.0;
    for &(t, q) in &states {
        worst = worst.max((q - closed_form(t)).abs());
        assert_close(&format!("q at t = {t:.3} s"), q, closed_form(t), track_tol);
    }
    eprintln!("trajectory: worst deviation from the closed form {worst:.2e} m");
    // at the trajectory's time: within the servo lag of the final point
    let (t_end, q_end) = states
        .iter()
        .copied()
        .min_by(|a, b| (a.0 - big_t).abs().total_cmp(&(b.0 - big_t).abs()))
        .unwrap();
    assert!((t_end - big_t).abs() <= 0.006, "no state near T: {t_end}");
    assert_close("q at T", q_end, q_f, lag + track_tol);
    // the fingers did not move before the start stamp
    for &(t, q) in states.iter().filter(|s| s.0 < -0.01) {
        assert_close(&format!("q before the start ({t:.3} s)"), q, Q0, 1e-12);
    }
    // feedback at the monitor rate (half of it at least: on a loaded machine
    // the action task sees every other snapshot), desired = the ramp at the
    // feedback's stamp, error =
    // desired − actual, both joints named
    let fb = g["feedback"].as_array().unwrap();
    let during: Vec<&Value> = fb
        .iter()
        .filter(|m| {
            let t = (m["stamp_ns"].as_i64().unwrap() - start) as f64 * 1e-9;
            t > 0.05 && t < big_t
        })
        .collect();
    let monitor_rate = cfg.gripper.action_monitor_rate;
    assert!(
        during.len() as f64 >= 0.5 * big_t * monitor_rate,
        "{} feedback messages while following",
        during.len()
    );
    for m in during {
        assert_eq!(
            m["joint_names"],
            serde_json::json!(["left_finger_joint", "right_finger_joint"])
        );
        let t = (m["stamp_ns"].as_i64().unwrap() - start) as f64 * 1e-9;
        let (d, a, e) = (f(&m["desired"][0]), f(&m["actual"][0]), f(&m["error"][0]));
        assert_close("feedback desired", d, Q0 + v * t, track_tol);
        assert_close("feedback error", e, d - a, 1e-12);
        assert!(e.abs() <= lag + track_tol, "feedback error {e}");
    }
    assert_eq!(res["back"]["status"], "SUCCEEDED");
    // 50 ms after T the closed form is still (lag·e^(−KP·0.05)) = 0.18 mm
    // off, far above a 1e-9 m tolerance: GOAL_TOLERANCE_VIOLATED
    let tight = &res["tight"];
    assert_eq!(tight["accepted"], true);
    assert_eq!(tight["status"], "ABORTED");
    assert_eq!(tight["error_code"].as_i64(), Some(-5));
    assert_eq!(res["bad_times_accepted"], false);

    // the topic: cubic Hermite from the state at activation (zero velocity)
    // to point 1, then between points 1 and 2 with their velocities; the
    // servo response to it integrated independently here
    let tp = &res["topic"];
    let start = tp["start_ns"].as_i64().unwrap();
    let states = stamped_positions(&tp["joint_states"], start);
    let q_act = states
        .iter()
        .rev()
        .find(|s| s.0 < 0.0)
        .map(|s| s.1)
        .expect("states before the start");
    let hermite = |qa: f64, va: f64, qb: f64, vb: f64, dt: f64, s: f64| {
        let (s2, s3) = (s * s, s * s * s);
        (2.0 * s3 - 3.0 * s2 + 1.0) * qa
            + (s3 - 2.0 * s2 + s) * dt * va
            + (-2.0 * s3 + 3.0 * s2) * qb
            + (s3 - s2) * dt * vb
    };
    let pts: Vec<(f64, f64, f64)> = tp["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (f(&p[0]), f(&p[1][0]), f(&p[2][0])))
        .collect();
    let target = |t: f64| -> f64 {
        let (t1, q1, v1) = pts[0];
        let (t2, q2, v2) = pts[1];
        if t < t1 {
            hermite(q_act, 0.0, q1, v1, t1, t / t1)
        } else if t < t2 {
            hermite(q1, v1, q2, v2, t2 - t1, (t - t1) / (t2 - t1))
        } else {
            q2
        }
    };
    let t_max = states.last().unwrap().0;
    let q = servo_response(q_act, h, t_max + h, target);
    let peak_speed = 0.02; // |dr/dt| ≤ 20 mm/s on these two segments
    let mut n = 0;
    for &(t, got) in states.iter().filter(|s| s.0 >= 0.0) {
        let want = q[(t / h).round() as usize];
        assert_close(
            &format!("topic q at t = {t:.3} s"),
            got,
            want,
            peak_speed * 0.010,
        );
        n += 1;
    }
    assert!(n > 100, "{n} joint_states after the start");
    let (t_last, q_last) = *states.last().unwrap();
    assert!(t_last > pts[1].0 + 0.3);
    // 0.3 s after the end the lag has decayed by e^(−6)
    assert_close("topic final position", q_last, pts[1].1, 1e-5);
}

/// Lockstep: `/clock` is published and advances by the physics step, every
/// stamp is simulation time, and the simulation runs as fast as it can.
/// The double moves its fingers at exactly V_MAX while saturated, so two
/// /joint_states stamped t1, t2 must be V_MAX·(t2 − t1) apart: only
/// simulation-time stamps satisfy that to 1e-9 m.
#[test]
fn cyclone_lockstep_clock_and_sim_time_stamps() {
    if !common_netns::have_cyclonedds()
        || !common_netns::enter("cyclone_lockstep_clock_and_sim_time_stamps")
    {
        return;
    }
    let mut cfg = toy_config();
    cfg.clock.mode = rheograsp::node::ClockMode::Lockstep;
    cfg.clock.publish_rate = cfg.clock.physics_rate;
    let h_ns = (1e9 / cfg.clock.physics_rate).round() as i64;
    let node = RunningNode::start(cfg.clone(), ToyGripper::new());
    let res = run_peer(&["lockstep", "4"]);
    assert!(node.alive());
    node.stop();

    let clock: Vec<i64> = res["clock_ns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_i64().unwrap())
        .collect();
    assert!(clock.len() > 100, "{} /clock messages", clock.len());
    assert!(clock[0] >= 0 && clock[0] < 3_600_000_000_000, "sim time");
    let mut unit = 0;
    for w in clock.windows(2) {
        let d = w[1] - w[0];
        assert!(d > 0 && d % h_ns == 0, "/clock advanced by {d} ns");
        unit += usize::from(d == h_ns);
    }
    assert!(unit > 0, "no two consecutive steps on /clock");
    let wall = f(&res["wall_s"]);
    let sim = (clock[clock.len() - 1] - clock[0]) as f64 * 1e-9;
    eprintln!(
        "lockstep: {} /clock messages ({unit} one step apart), {sim:.2} s simulated in {wall:.2} s wall",
        clock.len()
    );
    assert!(
        sim > wall,
        "lockstep ran slower than real time: {sim} s in {wall} s"
    );

    let js = res["joint_states"].as_array().unwrap();
    let mut saturated = Vec::new();
    for m in js {
        let t = m["stamp_ns"].as_i64().unwrap();
        assert_eq!(t % h_ns, 0, "joint_states stamp {t} not a step time");
        assert!(t < 3_600_000_000_000, "wall-clock stamp {t} in lockstep");
        if (f(&m["velocity"][0]) + V_MAX).abs() < 1e-9 {
            saturated.push((t as f64 * 1e-9, f(&m["position"][0])));
        }
    }
    assert!(saturated.len() > 20, "{} saturated states", saturated.len());
    let (t0, q0) = saturated[0];
    for &(t, q) in &saturated {
        assert_close(
            &format!("q at sim time {t}"),
            q,
            q0 - V_MAX * (t - t0),
            1e-9,
        );
    }
}

/// The "enhanced" service mapping (rmw_fastrtps_cpp's): requests and replies
/// without the rmw_cyclonedds header, the request id out of band. A
/// GripperCommand goal and the reset service work through it.
#[test]
fn cyclone_enhanced_service_mapping() {
    if !common_netns::have_cyclonedds() || !common_netns::enter("cyclone_enhanced_service_mapping")
    {
        return;
    }
    let mut cfg = toy_config();
    cfg.ros.service_mapping = rheograsp::node::config::ServiceMappingChoice::Enhanced;
    let node = RunningNode::start(cfg.clone(), ToyGripper::new());
    let target = 0.03;
    let res = run_peer(&["enhanced", &target.to_string()]);
    assert!(node.alive());
    node.stop();
    assert_eq!(res["accepted"], true);
    assert_eq!(res["status"], "SUCCEEDED");
    assert_eq!(res["result"]["reached_goal"], true);
    assert_close(
        "position",
        f(&res["result"]["position"]),
        target,
        cfg.gripper.goal_tolerance,
    );
    assert!(res["n_feedback"].as_u64().unwrap() >= 2);
    assert_eq!(res["reset"]["success"], true);
    assert_eq!(res["reset"]["position"], serde_json::json!([Q0, Q0]));
}

/// iceoryx2 commands the node refuses are counted in /diagnostics by
/// reason, as DDS ones are, and in "rejected total"; the node keeps 1 kHz.
#[test]
fn cyclone_diagnostics_count_iceoryx2_rejections() {
    if !common_netns::have_cyclonedds()
        || !common_netns::enter("cyclone_diagnostics_count_iceoryx2_rejections")
    {
        return;
    }
    use rheograsp::shm::{CommandPublisher, CommandSample, StateSubscriber};
    let mut cfg = toy_config();
    cfg.shm.enabled = true;
    cfg.shm.config.prefix = format!("rheograsp_diagtest_{}", std::process::id());
    let shm = cfg.shm.config.clone();
    let node = RunningNode::start(cfg.clone(), ToyGripper::new());
    let mut peer = Command::new("python3")
        .arg(peer_script())
        .args(["diagnostics", "4"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufRead::lines(std::io::BufReader::new(peer.stdout.take().unwrap()));
    assert_eq!(lines.next().unwrap().unwrap(), "DIAG READY");
    let planner = CommandPublisher::open(&shm, "diagtest_cmd", Duration::from_secs(20)).unwrap();
    let states = StateSubscriber::open(&shm, "diagtest_sub", 64, Duration::from_secs(20)).unwrap();
    let good = |seq| CommandSample::position(seq, 0, &[0.03, 0.03]);
    let with = |seq, f: &dyn Fn(&mut CommandSample)| {
        let mut c = good(seq);
        f(&mut c);
        c
    };
    let bad = [
        with(2, &|c| c.joint_target[0] = f64::NAN),
        with(3, &|c| c.joint_target[1] = f64::INFINITY),
        with(4, &|c| c.n_joints = 3),
        with(5, &|c| c.n_joints = 40),
        with(6, &|c| c.n_joints = 1),
        with(7, &|c| c.mode = 7),
        with(8, &|c| c.mode = 1),
        with(9, &|c| c.max_effort[0] = -1.0),
        good(1), // after 10: seq not increasing
    ];
    planner.send(&good(10)).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    for c in &bad {
        planner.send(c).unwrap();
    }
    planner.send(&good(11)).unwrap();
    // the last good one applied
    let t = std::time::Instant::now();
    'wait: loop {
        let _ = states.wait_event(Duration::from_millis(100));
        while let Some(s) = states.try_recv().unwrap() {
            if s.command_seq == 11 {
                break 'wait;
            }
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "seq 11 never applied"
        );
    }
    let d: Value = serde_json::from_str(&lines.next().expect("diagnostics").unwrap()).unwrap();
    assert!(peer.wait().unwrap().success());
    drop((planner, states));
    assert!(node.alive());
    node.stop();
    let count = |k: &str| -> u64 {
        d[k].as_str()
            .unwrap_or_else(|| panic!("diagnostics lack {k:?}: {d}"))
            .parse()
            .unwrap()
    };
    assert_eq!(count("iceoryx2 rejected non-finite target"), 2);
    assert_eq!(count("iceoryx2 rejected joint count"), 3);
    assert_eq!(count("iceoryx2 rejected mode"), 2);
    assert_eq!(count("iceoryx2 rejected bad effort"), 1);
    assert_eq!(count("iceoryx2 rejected seq not increasing"), 1);
    assert_eq!(count("iceoryx2 receive errors"), 0);
    assert_eq!(count("rejected non-finite value"), 0, "no DDS command sent");
    assert_eq!(count("rejected total"), 9);
    let rate: f64 = d["physics rate (Hz)"].as_str().unwrap().parse().unwrap();
    assert_close(
        "physics rate (Hz)",
        rate,
        cfg.clock.physics_rate,
        0.05 * cfg.clock.physics_rate,
    );
}
