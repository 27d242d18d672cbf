//! Benchmark of `rheograsp node`, in a network namespace of its own:
//!
//! 1. iceoryx2: the shipped scene (GraspSim, 2D sweets disc, parallel
//!    gripper) at 1 kHz real time, every DDS topic published at 100 Hz; a
//!    Rust planner (`rheograsp::shm::CommandPublisher`) sends a command and
//!    waits for the first `rheograsp/state` sample whose `command_seq`
//!    reflects it. Also the physics rate held (steps per wall second).
//! 2. DDS on loopback: a Python Cyclone DDS peer sends a joint command and
//!    waits for the first `/joint_states` computed after it (each command
//!    reverses the fingers' direction): on the shipped scene in kinematic
//!    mode (the fingers follow the command from the next step, so the
//!    velocity's sign dates it), 1 kHz, published every step; and on the test
//!    double of tests/common_node.
//! 3. The physics rate held while the fingers squeeze the object (contact
//!    active), every DDS topic published at 100 Hz and the iceoryx2 state
//!    every step: the shipped 2D scene (`config/node.toml`, 1 kHz) and the
//!    3D block of 5,400 tetrahedra (`config/node-3d.toml`, 500 Hz); with the
//!    step's own compute time (the same scene stepped without the node).
//!
//!   cargo bench --bench node_dds        (release)

#[path = "../tests/common_netns/mod.rs"]
mod common_netns;
#[path = "../tests/common_node/mod.rs"]
mod common_node;

use rheograsp::node::{build_simulation, run_node, NodeConfig, RosEnvironment, RunOptions};
use rheograsp::shm::{CommandPublisher, CommandSample, StateSubscriber};
use std::path::PathBuf;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn quantiles(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let q = |f: f64| v[((f * v.len() as f64) as usize).min(v.len() - 1)];
    (q(0.5), q(0.99), v[v.len() - 1])
}

fn start(
    cfg: NodeConfig,
    sim: Box<dyn rheograsp::node::NodeSimulation>,
) -> (
    Arc<AtomicBool>,
    std::thread::JoinHandle<Result<(), rheograsp::node::NodeError>>,
) {
    let stop = Arc::new(AtomicBool::new(false));
    let opts = RunOptions {
        stop: Some(stop.clone()),
        ..Default::default()
    };
    let env = RosEnvironment::resolve(|_| None).expect("env");
    let h = std::thread::spawn(move || run_node(cfg, env, sim, opts));
    (stop, h)
}

fn bench_iceoryx2() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/node.toml");
    let mut cfg = NodeConfig::load(&file).expect("config/node.toml");
    cfg.shm.config.prefix = format!("rheograsp_bench_{}", std::process::id());
    let shm = cfg.shm.config.clone();
    let sim = build_simulation(&cfg, &file).expect("scene");
    let (stop, node) = start(cfg, sim);
    let sub = StateSubscriber::open(&shm, "bench_sub", 64, Duration::from_secs(20)).expect("state");
    let planner = CommandPublisher::open(&shm, "bench_cmd", Duration::from_secs(20)).expect("cmd");
    std::thread::sleep(Duration::from_secs(1));
    let mut lat = Vec::new();
    let (mut seq0, mut t_seq0) = (None, Instant::now());
    let mut last_seq = 0;
    for k in 1..=2010u64 {
        while sub.try_recv().expect("recv").is_some() {}
        let target = if k % 2 == 0 { 0.024 } else { 0.0235 };
        let t0 = Instant::now();
        planner
            .send(&CommandSample::position(k, 0, &[target, target]))
            .expect("send");
        'wait: loop {
            let _ = sub.wait_event(Duration::from_millis(100));
            while let Some(s) = sub.try_recv().expect("recv") {
                last_seq = s.seq;
                if s.command_seq >= k {
                    break 'wait;
                }
            }
            assert!(
                t0.elapsed() < Duration::from_secs(2),
                "no state reflects {k}"
            );
        }
        if k > 10 {
            lat.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        if k == 10 {
            (seq0, t_seq0) = (Some(last_seq), Instant::now());
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let rate = (last_seq - seq0.unwrap()) as f64 / t_seq0.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);
    node.join().expect("node thread").expect("node");
    let (m, p99, max) = quantiles(lat);
    println!(
        "iceoryx2 command -> first rheograsp/state reflecting it (shipped 2D scene, physics 1 kHz, \
         DDS topics at 100 Hz), 2000 samples: median {m:.3} ms, p99 {p99:.3} ms, max {max:.3} ms; \
         physics rate held: {rate:.1} Hz"
    );
}

fn bench_dds_double() {
    let mut cfg = NodeConfig::default();
    cfg.clock.publish_rate = cfg.clock.physics_rate;
    cfg.gripper.joints = vec!["left_finger_joint".into(), "right_finger_joint".into()];
    cfg.shm.enabled = false;
    let sim = Box::new(common_node::ToyGripper::new());
    dds_latency(cfg, sim, &[], "the test double");
}

fn bench_dds_real_scene() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config/node.toml");
    let mut cfg = NodeConfig::load(&file).expect("config/node.toml");
    cfg.clock.publish_rate = cfg.clock.physics_rate;
    cfg.shm.enabled = false;
    cfg.scene.mode = rheograsp::grasp::config::ModeConfig::Kinematic;
    let sim = build_simulation(&cfg, &file).expect("scene");
    dds_latency(
        cfg,
        sim,
        &["left_finger_joint", "0.024", "0.0235"],
        "the shipped 2D scene, kinematic hand",
    );
}

fn dds_latency(
    cfg: NodeConfig,
    sim: Box<dyn rheograsp::node::NodeSimulation>,
    peer_args: &[&str],
    what: &str,
) {
    let (stop, node) = start(cfg, sim);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/cyclone_peer.py");
    let out = Command::new("python3")
        .args([script, "latency", "500"])
        .args(peer_args)
        .output()
        .expect("python3");
    stop.store(true, Ordering::Relaxed);
    node.join().expect("node thread").expect("node");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "peer failed: {text}");
    let v: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    println!(
        "DDS command -> first reflecting /joint_states ({what}; Cyclone DDS peer, loopback, physics \
         1 kHz published every step), {} samples: median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        v["n"],
        v["median_ms"].as_f64().unwrap(),
        v["p99_ms"].as_f64().unwrap(),
        v["max_ms"].as_f64().unwrap()
    );
}

fn main() {
    // `cargo test --benches` passes --bench-less args; run only under `cargo bench`
    if !std::env::args().any(|a| a == "--bench") {
        return;
    }
    if !common_netns::have_cyclonedds() || !common_netns::enter_bench() {
        return;
    }
    bench_iceoryx2();
    bench_dds_real_scene();
    bench_dds_double();
    // 2D: close to 0 with a 5 N limit (stalls on the 40 mm disc);
    // 3D: 3 mm into each side of the 40 mm block, URDF effort limit
    bench_rate("config/node.toml", 0.0, 5.0, 10.0);
    bench_rate("config/node-3d.toml", 0.017, f64::NAN, 10.0);
}

/// Mean and p99 of the step compute time (ms) of the scene of `file`
/// stepped alone (no node), `n` steps after `warm` steps with the fingers
/// commanded to `target`.
fn step_cost(
    file: &std::path::Path,
    target: f64,
    max_effort: f64,
    warm: usize,
    n: usize,
) -> (f64, f64) {
    use rheograsp::node::{JointCommand, JointTarget};
    let cfg = NodeConfig::load(file).expect("config");
    let mut sim = build_simulation(&cfg, file).expect("scene");
    let h = 1.0 / cfg.clock.physics_rate;
    let cmd = JointCommand {
        targets: vec![JointTarget {
            joint: 0,
            position: target,
            max_effort: (!max_effort.is_nan()).then_some(max_effort),
        }],
    };
    sim.apply(&cmd).expect("command");
    for _ in 0..warm {
        sim.step(h).expect("step");
    }
    let mut t = Vec::with_capacity(n);
    for _ in 0..n {
        let t0 = Instant::now();
        sim.step(h).expect("step");
        t.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let mean = t.iter().sum::<f64>() / n as f64;
    let (_, p99, _) = quantiles(t);
    (mean, p99)
}

/// The node serving the scene of `config` (relative to the package) with
/// every DDS topic at 100 Hz and iceoryx2 every step, the fingers squeezing
/// the object: physics steps per wall second over `seconds`, missed steps,
/// and the fraction of steps in contact.
fn bench_rate(config: &str, target: f64, max_effort: f64, seconds: f64) {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(config);
    let mut cfg = NodeConfig::load(&file).expect("config");
    let rate_goal = cfg.clock.physics_rate;
    cfg.shm.config.prefix = format!("rheograsp_rate_{}", std::process::id());
    let shm = cfg.shm.config.clone();
    let sim = build_simulation(&cfg, &file).expect("scene");
    let n_nodes = {
        let s = sim.snapshot();
        s.node_positions.len()
    };
    let (stop, node) = start(cfg, sim);
    let sub = StateSubscriber::open(&shm, "rate_sub", 64, Duration::from_secs(30)).expect("state");
    let planner = CommandPublisher::open(&shm, "rate_cmd", Duration::from_secs(30)).expect("cmd");
    let mut c = CommandSample::position(1, 0, &[target, target]);
    c.max_effort[0] = max_effort;
    planner.send(&c).expect("send");
    // let the fingers reach the object
    let settle = Instant::now() + Duration::from_secs(2);
    while Instant::now() < settle {
        let _ = sub.wait_event(Duration::from_millis(50));
        while sub.try_recv().expect("recv").is_some() {}
    }
    let (mut first, mut last, mut n, mut contact) = (None, 0u64, 0u64, 0u64);
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        let _ = sub.wait_event(Duration::from_millis(50));
        while let Some(s) = sub.try_recv().expect("recv") {
            first.get_or_insert(s.seq);
            last = s.seq;
            n += 1;
            contact += u64::from(s.flags & rheograsp::shm::STATE_FLAG_CONTACT != 0);
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    stop.store(true, Ordering::Relaxed);
    node.join().expect("node thread").expect("node");
    let steps = last - first.unwrap_or(last);
    let (mean, p99) = step_cost(&file, target, max_effort, 1000, 2000);
    println!(
        "physics rate, {config} ({n_nodes} nodes; goal {rate_goal:.0} Hz; fingers squeezing, {:.0} % \
         of steps in contact; DDS topics at 100 Hz, iceoryx2 every step): {:.1} Hz over {wall:.1} s, \
         {} of {steps} steps not received; step alone: mean {mean:.3} ms, p99 {p99:.3} ms \
         (budget {:.3} ms)",
        100.0 * contact as f64 / n.max(1) as f64,
        steps as f64 / wall,
        (steps + 1).saturating_sub(n),
        1e3 / rate_goal
    );
}
