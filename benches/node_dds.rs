//! Benchmark of `rheograsp node`, in a network namespace of its own:
//!
//! 1. iceoryx2: the shipped scene (GraspSim, 2D sweets disc, parallel
//!    gripper) at 1 kHz real time, every DDS topic published at 100 Hz; a
//!    Rust planner (`rheograsp::shm::CommandPublisher`) sends a command and
//!    waits for the first `rheograsp/state` sample whose `command_seq`
//!    reflects it. Also the physics rate held (steps per wall second).
//! 2. DDS on loopback: a Python Cyclone DDS peer sends a joint command and
//!    waits for the first `/joint_states` computed after it (the test double
//!    of tests/common_node reverses direction; 1 kHz, published every step).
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

fn bench_dds() {
    let mut cfg = NodeConfig::default();
    cfg.clock.publish_rate = cfg.clock.physics_rate;
    cfg.gripper.joints = vec!["left_finger_joint".into(), "right_finger_joint".into()];
    cfg.shm.enabled = false;
    let (stop, node) = start(cfg, Box::new(common_node::ToyGripper::new()));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/cyclone_peer.py");
    let out = Command::new("python3")
        .args([script, "latency", "500"])
        .output()
        .expect("python3");
    stop.store(true, Ordering::Relaxed);
    node.join().expect("node thread").expect("node");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "peer failed: {text}");
    let v: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    println!(
        "DDS command -> first reflecting /joint_states (Cyclone DDS peer, loopback, physics 1 kHz \
         published every step), {} samples: median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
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
    bench_dds();
}
