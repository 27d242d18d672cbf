//! Benchmark: a joint command over DDS on loopback → the first
//! `/joint_states` that reflects it, median and p99, measured by a Python
//! Cyclone DDS peer, in a network namespace of its own. The node serves the
//! test double of tests/common_node (the DDS path is what is measured; the
//! double's step costs microseconds) at 1 kHz, publishing every step.
//!
//!   cargo bench --bench node_dds        (release)
//!   cargo test --bench node_dds         (dev profile; dependencies at -O3)

#[path = "../tests/common_netns/mod.rs"]
mod common_netns;
#[path = "../tests/common_node/mod.rs"]
mod common_node;

use rheograsp::node::{run_node, NodeConfig, RosEnvironment, RunOptions};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn main() {
    if !common_netns::have_cyclonedds() || !common_netns::enter("node_dds") {
        return;
    }
    let mut cfg = NodeConfig::default();
    cfg.gripper.joints = vec!["left_finger_joint".into(), "right_finger_joint".into()];
    cfg.shm.enabled = false;
    cfg.clock.publish_rate = cfg.clock.physics_rate;
    let stop = Arc::new(AtomicBool::new(false));
    let opts = RunOptions {
        stop: Some(stop.clone()),
        ..Default::default()
    };
    let env = RosEnvironment::resolve(|_| None).expect("env");
    let sim = common_node::ToyGripper::new();
    let node = std::thread::spawn(move || run_node(cfg, env, Box::new(sim), opts));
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
        "DDS command -> first reflecting /joint_states (physics 1 kHz, published every step), \
         {} samples: median {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        v["n"],
        v["median_ms"].as_f64().unwrap(),
        v["p99_ms"].as_f64().unwrap(),
        v["max_ms"].as_f64().unwrap()
    );
}
