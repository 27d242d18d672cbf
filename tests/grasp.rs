//! Grasp trials: a URDF hand on a free FE object on a table (GraspSim),
//! the scripted runner and its metrics, the CLI's errors, bags, batches.
//!
//! Independent checks: the joint effort against the contact forces the
//! World reports (the hand computes it by its own Jacobian), Newton's law
//! for the object (support + finger forces + weight = 0 at a quasi-static
//! hold), the dent of the coupled run against a plain World driven along
//! the pad path computed by hand from the gripper's geometry and velocity
//! limit, the Coulomb estimate 2 μ F_grip against the weight, and the bag
//! read back with the `mcap` crate.

use rheograsp::grasp::batch::{load_sweep, run_sweep, set_path};
use rheograsp::grasp::output::BagObserver;
use rheograsp::grasp::script::{resolve_trial, run_grasp, GraspTrial};
use rheograsp::grasp::{GraspSim, GraspTrialConfig};
use std::path::{Path, PathBuf};

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config/grasp")
        .join(name)
}

/// A shipped trial with some values replaced (dotted paths).
fn trial_with(name: &str, changes: &[(&str, toml::Value)]) -> GraspTrial {
    let path = shipped(name);
    let mut v: toml::Value = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for (p, x) in changes {
        set_path(&mut v, p, x.clone()).unwrap();
    }
    let cfg: GraspTrialConfig = v.try_into().unwrap();
    resolve_trial(cfg, &path.display().to_string(), path.parent().unwrap()).unwrap()
}

fn f(x: f64) -> toml::Value {
    toml::Value::Float(x)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rheograsp-grasp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn closing_on_nothing_reaches_the_target_with_zero_effort() {
    // the disc 0.2 m away along the closing axis: the fingers close on air
    let trial = trial_with(
        "default.toml",
        &[(
            "scene.object.position",
            toml::Value::Array(vec![f(0.0), f(0.2), f(0.0)]),
        )],
    );
    let mut sim = GraspSim::new(&trial.scene).unwrap();
    let j = sim
        .joint_names()
        .iter()
        .position(|n| n == "left_finger_joint")
        .unwrap();
    let mimic = sim
        .joint_names()
        .iter()
        .position(|n| n == "right_finger_joint")
        .unwrap();
    assert!(sim.is_actuated(j) && !sim.is_actuated(mimic));
    assert!(sim.set_target(mimic, 0.01, None).is_err());
    sim.set_target(j, 0.005, Some(20.0)).unwrap();
    // 20 mm at the URDF's 0.1 m/s: 0.2 s; run 0.3 s
    for _ in 0..60 {
        sim.step(0.005).unwrap();
    }
    let q = sim.joint_positions();
    assert!((q[j] - 0.005).abs() < 1e-12, "{q:?}");
    assert!((q[mimic] - 0.005).abs() < 1e-12, "mimic follows: {q:?}");
    assert_eq!(
        sim.joint_efforts()[j],
        0.0,
        "no load along a horizontal axis"
    );
    assert!(sim.link_wrenches().iter().all(|w| !w.2));
    assert!(sim.node_contact().iter().all(|c| !c));
}

#[test]
fn kinematic_grip_effort_and_newton_balance() {
    let trial = trial_with("default.toml", &[]);
    let run = run_grasp(&trial, &mut (), |_| {}).unwrap();
    let links = &run.contact_links;
    let il = links.iter().position(|l| l == "left_finger").unwrap();
    let ir = links.iter().position(|l| l == "right_finger").unwrap();
    let jl = run
        .joint_names
        .iter()
        .position(|n| n == "left_finger_joint")
        .unwrap();
    let weight = run.object_mass * 9.81;
    let mut checked = 0;
    for w in run.samples.windows(2) {
        let (prev, s) = (&w[0], &w[1]);
        if !(s.t > 0.6 && s.t < 1.4) {
            continue;
        }
        // Effort: the hand's generalized force on q from the wrenches of
        // the step before (the coupling lags one step); the closing axes
        // are world -y (left, at y = -q) and +y (right): F_on_left·(-y) +
        // F_on_right·(+y) = -effort.
        let f_prev = &prev.link_forces;
        let gen = -f_prev[il][1] + f_prev[ir][1];
        let rel = (s.joint_efforts[jl] + gen).abs() / gen.abs();
        assert!(
            rel < 0.02,
            "t = {}: effort {} vs {}",
            s.t,
            s.joint_efforts[jl],
            -gen
        );
        // Newton for the object at a quasi-static hold
        let mut sum = nalgebra::Vector3::from(s.support_force);
        for lf in &s.link_forces {
            sum += nalgebra::Vector3::from(*lf);
        }
        sum.z += weight;
        assert!(
            sum.norm() < 2e-3 * weight.max(s.grip_force),
            "t = {}: support + fingers + weight = {sum:?}",
            s.t
        );
        // the two pads squeeze about equally and oppositely (the disc's
        // unstructured mesh is not exactly symmetric; the table takes the rest)
        assert!((s.link_forces[il][1] + s.link_forces[ir][1]).abs() < 1e-2 * s.grip_force);
        checked += 1;
    }
    assert!(checked > 50);
    assert!(run.peak_grip_force > 0.5, "{}", run.peak_grip_force);
    let c = &run.contacts[il];
    assert!(c.onset.is_some() && c.loss.is_some());
    assert!(c.loss.unwrap() > 1.4 && c.loss.unwrap() < 1.5, "{c:?}");
    assert!(run.residual_dent > 1e-4, "{}", run.residual_dent);
}

/// The dent left by the coupled grasp equals that of a plain World whose
/// pad instruments follow the path computed here from the URDF: pads at
/// world y = ∓q(t), q falling from 25 to 17 mm at 0.1 m/s, held, rising
/// back at 1.4 s.
#[test]
fn residual_dent_matches_a_plain_world_along_the_hand_computed_pad_path() {
    use rheograsp::contact::instrument::{InstrumentPath, Waypoint};
    use rheograsp::world::{ContactSettings, StepInputs, World};
    use std::sync::Arc;
    let trial = trial_with("default.toml", &[]);
    let run = run_grasp(&trial, &mut (), |_| {}).unwrap();
    let sim = GraspSim::new(&trial.scene).unwrap();
    let w0 = sim.world_2d().unwrap();
    let fe = w0.model().clone();
    let dt = trial.scene.dt;
    let (q0, q1, v) = (0.025, 0.017, 0.1);
    let t_close = (q0 - q1) / v;
    let q_at = |t: f64| {
        if t <= t_close {
            q0 - v * t
        } else if t <= 1.4 {
            q1
        } else {
            (q1 + v * (t - 1.4)).min(q0)
        }
    };
    let times = [0.0, t_close, 1.4, 1.4 + t_close, trial.duration + 1.0];
    let mut insts = Vec::new();
    for inst in w0.instruments() {
        let mut i = inst.clone();
        let left = i.name.starts_with("left_finger");
        let right = i.name.starts_with("right_finger");
        if left || right {
            // finger link origin: base (0, 0, 0.13) rotated by pi about x,
            // joint origin z = 0.07: world (0, -+q, 0.06); plane (u = y, z)
            let sign = if left { -1.0 } else { 1.0 };
            let wps = times
                .iter()
                .map(|&t| Waypoint {
                    t,
                    x: sign * q_at(t),
                    y: 0.06,
                    angle: 0.0,
                })
                .collect();
            i.path = Arc::new(InstrumentPath::new(&i.name, wps).unwrap());
        }
        insts.push(i);
    }
    let mut world = World::new(fe, false, Vec::new(), insts, ContactSettings::default());
    let n_steps = (trial.duration / dt).round() as usize;
    let mut touched = vec![false; world.model().mesh.n_nodes()];
    let table = world.instruments().len() - 1;
    let mut peak: f64 = 0.0;
    let mut at_hold = 0.0;
    let k_hold = (1.0 / dt).round() as usize;
    for k in 0..n_steps {
        let out = world.step(dt, &StepInputs::default()).unwrap();
        for c in world.contacts() {
            if c.instrument != table {
                touched[c.node] = true;
            }
        }
        let left: f64 = world
            .instruments()
            .iter()
            .zip(&out.wrenches)
            .filter(|(i, _)| i.name.starts_with("left_finger"))
            .map(|(_, w)| w.force.norm())
            .sum();
        peak = peak.max(left);
        if k + 1 == k_hold {
            at_hold = left;
        }
    }
    let nodes: Vec<usize> = (0..touched.len()).filter(|&i| touched[i]).collect();
    assert_eq!(nodes, run.touched_nodes, "the same nodes touched");
    let mesh = &world.model().mesh;
    let facets = rheograsp::grasp::surface::boundary_facets(mesh);
    let normals = rheograsp::grasp::surface::node_normals(mesh, &facets);
    let dent = rheograsp::grasp::surface::dents(&mesh.nodes, &world.positions(), &normals, &nodes)
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max);
    // The servo's set-point is acceleration limited (v_max ω = 15.7 m/s²,
    // full speed after 6.4 ms, about one step) where this path is linear:
    // 2e-3 covers that; a wrong pose map would be off by whole millimetres.
    assert!(
        (dent - run.residual_dent).abs() < 2e-3 * dent.abs(),
        "plain world {dent} m, grasp {} m",
        run.residual_dent
    );
    // the pad force in the hold (t = 1 s); the peaks differ by a few per
    // cent because the servo brakes onto its target where this path does not
    let il = run
        .contact_links
        .iter()
        .position(|l| l == "left_finger")
        .unwrap();
    let s1 = run
        .samples
        .iter()
        .find(|s| (s.t - 1.0).abs() < 1e-9)
        .unwrap();
    let f1 = nalgebra::Vector3::from(s1.link_forces[il]).norm();
    assert!((at_hold - f1).abs() < 2e-3 * f1, "{at_hold} vs {f1}");
    assert!(peak >= run.contacts[il].peak_force * 0.9);
}

#[test]
fn no_chatter_at_the_shipped_step() {
    let trial = trial_with("default.toml", &[]);
    let run = run_grasp(&trial, &mut (), |_| {}).unwrap();
    // During the hold the grip relaxes smoothly: it decreases every sample
    // and its second differences stay far below its level.
    let hold: Vec<f64> = run
        .samples
        .iter()
        .filter(|s| s.t > 0.5 && s.t < 1.39)
        .map(|s| s.grip_force)
        .collect();
    assert!(hold.len() > 50);
    for w in hold.windows(2) {
        assert!(w[1] <= w[0] + 1e-12, "grip rises during the hold: {w:?}");
    }
    for w in hold.windows(3) {
        let d2 = (w[2] - 2.0 * w[1] + w[0]).abs();
        assert!(d2 < 1e-3 * w[1], "grip oscillates: {w:?}");
    }
}

fn lift_check(trial: &GraspTrial) -> (f64, f64, bool, f64) {
    let run = run_grasp(trial, &mut (), |_| {}).unwrap();
    let mu = trial.scene.finger_mu[1].1.unwrap();
    let (a, _) = run.lift.unwrap();
    // the grip the fingers have when the lift starts
    let grip = run
        .samples
        .iter()
        .rfind(|s| s.t <= a + 1e-9)
        .unwrap()
        .grip_force;
    (
        2.0 * mu * grip,
        run.object_mass * 9.81,
        run.held,
        run.max_slip,
    )
}

#[test]
fn lift_holds_above_the_coulomb_limit_and_slips_below_2d() {
    let (cap, weight, held, slip) = lift_check(&trial_with("lift-firm.toml", &[]));
    assert!(
        cap > 1.5 * weight,
        "firm: 2 mu F = {cap} N, weight {weight} N"
    );
    assert!(held && slip < 2e-3, "firm: held {held}, slip {slip} m");
    let (cap, weight, held, slip) = lift_check(&trial_with("lift-weak.toml", &[]));
    assert!(
        cap < 0.7 * weight,
        "weak: 2 mu F = {cap} N, weight {weight} N"
    );
    assert!(!held && slip > 0.01, "weak: held {held}, slip {slip} m");
}

#[test]
fn lift_holds_above_the_coulomb_limit_and_slips_below_3d() {
    let solid = |pos: f64| {
        trial_with(
            "lift-firm.toml",
            &[
                ("scene.object.dimension", toml::Value::Integer(3)),
                ("scene.object.shape", toml::Value::String("box".into())),
                (
                    "scene.object.size",
                    toml::Value::Array(vec![f(0.02), f(0.04), f(0.03)]),
                ),
                (
                    "scene.object.cells",
                    toml::Value::Array(vec![
                        toml::Value::Integer(2),
                        toml::Value::Integer(4),
                        toml::Value::Integer(3),
                    ]),
                ),
                ("script[0].gripper.position", f(pos)),
            ],
        )
    };
    let (cap, weight, held, slip) = lift_check(&solid(0.018));
    assert!(
        cap > 1.5 * weight,
        "firm: 2 mu F = {cap} N, weight {weight} N"
    );
    assert!(held && slip < 2e-3, "firm: held {held}, slip {slip} m");
    let (cap, weight, held, slip) = lift_check(&solid(0.0199));
    assert!(
        cap < 0.7 * weight,
        "weak: 2 mu F = {cap} N, weight {weight} N"
    );
    assert!(!held && slip > 0.01, "weak: held {held}, slip {slip} m");
}

fn rheograsp(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_rheograsp"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn bad_trial_files_name_file_and_field() {
    let dir = tmp("bad");
    let good = std::fs::read_to_string(shipped("default.toml"))
        .unwrap()
        .replace(
            "../../urdf/",
            &format!("{}/urdf/", env!("CARGO_MANIFEST_DIR")),
        );
    let cases: Vec<(&str, String, &str)> = vec![
        ("dt", good.replace("dt = 0.005", "dt = -1.0"), "scene.dt"),
        (
            "unknown",
            good.replace("mode = \"kinematic\"", "mode = \"kinematic\"\nspeed = 3"),
            "unknown field",
        ),
        (
            "material",
            good.replace("\"sweets-1-dual\"", "\"marzipan\""),
            "scene.object.material",
        ),
        (
            "joint",
            good.replace("gripper = { position = 0.017 }", "joints = { thumb = 0.1 }"),
            "script[0].joints.thumb",
        ),
        (
            "plane",
            good.replace("u = [0.0, 1.0, 0.0]", "u = [0.0, -1.0, 0.0]"),
            "scene.object.plane.u",
        ),
        (
            "hand",
            good.replace("parallel_gripper.urdf", "missing.urdf"),
            "scene.hand",
        ),
        (
            "mu",
            good.replace(
                "top = 0.0                       # m",
                "top = 0.0\n[scene.friction]\nfingers = -0.2",
            ),
            "scene.friction.fingers",
        ),
        (
            "effort",
            good.replace(
                "{ position = 0.017 }",
                "{ position = 0.017, max_effort = 0.0 }",
            ),
            "script[0].gripper.max_effort",
        ),
    ];
    for (name, text, want) in cases {
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        let out = rheograsp(&[
            "grasp",
            p.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
            "--quiet",
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}: should fail");
        assert!(
            err.contains(p.to_str().unwrap()),
            "{name}: names the file: {err}"
        );
        assert!(err.contains(want), "{name}: names '{want}': {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(
            !dir.join("o").join("summary.json").exists(),
            "{name}: no output"
        );
    }
}

#[test]
fn grasp_bag_reads_back() {
    use rheograsp::ros::decode_cdr;
    use rheograsp::ros::msg::geometry_msgs::WrenchStamped;
    use rheograsp::ros::msg::sensor_msgs::JointState;
    let trial = trial_with("default.toml", &[("output.recovery", f(0.0))]);
    let dir = tmp("bag");
    let bag_dir = dir.join("bag");
    let mut obs = BagObserver::create(&bag_dir).unwrap();
    let run = run_grasp(&trial, &mut obs, |_| {}).unwrap();
    obs.finish().unwrap();
    let mcap_file = std::fs::read_dir(&bag_dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "mcap"))
        .unwrap();
    assert!(bag_dir.join("metadata.yaml").exists());
    let bytes = std::fs::read(&mcap_file).unwrap();
    let mut joint_states = Vec::new();
    let mut left = Vec::new();
    let mut topics = std::collections::BTreeSet::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        topics.insert(m.channel.topic.clone());
        match m.channel.topic.as_str() {
            "/joint_states" => joint_states.push(decode_cdr::<JointState>(&m.data).unwrap()),
            "/rheograsp/contact/left_finger" => {
                left.push(decode_cdr::<WrenchStamped>(&m.data).unwrap())
            }
            _ => {}
        }
    }
    for t in [
        "/clock",
        "/tf",
        "/tf_static",
        "/rheograsp/mesh",
        "/rheograsp/nodes",
        "/rheograsp/support_wrench",
        "/rheograsp/contact/right_finger",
    ] {
        assert!(topics.contains(t), "{t} missing: {topics:?}");
    }
    assert_eq!(joint_states.len(), run.samples.len());
    for (js, s) in joint_states.iter().zip(&run.samples) {
        assert_eq!(js.name, run.joint_names);
        assert_eq!(js.position, s.joint_positions);
        assert_eq!(js.effort, s.joint_efforts);
        let ns = js.header.stamp.sec as i64 * 1_000_000_000 + js.header.stamp.nanosec as i64;
        assert_eq!(ns, (s.t * 1e9).round() as i64);
    }
    // the left finger's wrench, in its own frame (rotated by pi about x):
    // the world y component changes sign, the norm is kept
    let il = run
        .contact_links
        .iter()
        .position(|l| l == "left_finger")
        .unwrap();
    for (w, s) in left.iter().zip(&run.samples) {
        let fw = s.link_forces[il];
        assert_eq!(w.header.frame_id, "left_finger");
        assert!((w.wrench.force.y + fw[1]).abs() <= 1e-12 * (1.0 + fw[1].abs()));
        let n =
            (w.wrench.force.x.powi(2) + w.wrench.force.y.powi(2) + w.wrench.force.z.powi(2)).sqrt();
        let nw = (fw[0].powi(2) + fw[1].powi(2) + fw[2].powi(2)).sqrt();
        assert!((n - nw).abs() <= 1e-12 * (1.0 + nw));
    }
    check_grasp_bag_with_rosbags(&bag_dir, &bytes, &run);
}

/// The grasp bag read by an implementation no one here wrote: the PyPI
/// `rosbags` package opens the bag folder (metadata.yaml + MCAP), decodes
/// every message with the ros2msg definitions stored in the bag, re-encodes
/// each to the stored bytes exactly, and returns the /joint_states
/// positions and the left finger's wrench force, which must equal the run's
/// samples. Outside CI a missing `rosbags` skips with a note; under CI=true
/// it fails (`.ci/run` installs it).
fn check_grasp_bag_with_rosbags(
    bag_dir: &std::path::Path,
    mcap_bytes: &[u8],
    run: &rheograsp::grasp::script::GraspRun,
) {
    use std::process::Command;
    let in_ci = std::env::var("CI").map(|v| v == "true").unwrap_or(false);
    let probe = Command::new("python3")
        .args(["-c", "import rosbags.highlevel"])
        .output();
    if !matches!(&probe, Ok(o) if o.status.success()) {
        assert!(!in_ci, "CI=true but the PyPI package `rosbags` is missing");
        eprintln!("skipping the rosbags check (pip install rosbags)");
        return;
    }
    const SCRIPT: &str = r#"
import json, sys
from pathlib import Path
from rosbags.highlevel import AnyReader
out = {"count": 0, "types": [], "positions": [], "left_force": []}
types = set()
with AnyReader([Path(sys.argv[1])]) as reader:
    for conn, stamp, raw in reader.messages():
        msg = reader.deserialize(raw, conn.msgtype)
        again = reader.typestore.serialize_cdr(msg, conn.msgtype, little_endian=True)
        if bytes(again) != bytes(raw):
            sys.exit(f"{conn.topic} at {stamp}: re-encoded bytes differ")
        out["count"] += 1
        types.add(conn.msgtype)
        if conn.topic == "/joint_states":
            out["positions"].append([float(x) for x in msg.position])
        if conn.topic == "/rheograsp/contact/left_finger":
            f = msg.wrench.force
            out["left_force"].append([f.x, f.y, f.z])
out["types"] = sorted(types)
print(json.dumps(out))
"#;
    let o = Command::new("python3")
        .arg("-c")
        .arg(SCRIPT)
        .arg(bag_dir)
        .output()
        .expect("python3 runs");
    assert!(
        o.status.success(),
        "rosbags: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let got: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let n_mcap = mcap::MessageStream::new(mcap_bytes).unwrap().count();
    assert_eq!(got["count"].as_u64().unwrap() as usize, n_mcap);
    let types: Vec<&str> = got["types"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    for t in [
        "sensor_msgs/msg/JointState",
        "geometry_msgs/msg/WrenchStamped",
        "visualization_msgs/msg/Marker",
        "sensor_msgs/msg/PointCloud2",
        "tf2_msgs/msg/TFMessage",
        "rosgraph_msgs/msg/Clock",
    ] {
        assert!(types.contains(&t), "{t} not in {types:?}");
    }
    let pos = got["positions"].as_array().unwrap();
    assert_eq!(pos.len(), run.samples.len());
    for (p, s) in pos.iter().zip(&run.samples) {
        let p: Vec<f64> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        // equal to the last bit but for serde_json's float parsing, which is
        // not correctly rounded (an ulp off at most)
        assert_eq!(p.len(), s.joint_positions.len());
        for (a, b) in p.iter().zip(&s.joint_positions) {
            assert!((a - b).abs() <= 4.0 * f64::EPSILON * b.abs(), "{a} vs {b}");
        }
    }
    // the left finger frame is the world frame turned by π about x (the
    // gripper points down): |F| is the world one
    let il = run
        .contact_links
        .iter()
        .position(|l| l == "left_finger")
        .unwrap();
    let lf = got["left_force"].as_array().unwrap();
    assert_eq!(lf.len(), run.samples.len());
    for (f, s) in lf.iter().zip(&run.samples) {
        let n = f
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap().powi(2))
            .sum::<f64>()
            .sqrt();
        let fw = s.link_forces[il];
        let nw = (fw[0].powi(2) + fw[1].powi(2) + fw[2].powi(2)).sqrt();
        assert!((n - nw).abs() <= 1e-12 * (1.0 + nw), "{n} vs {nw}");
    }
    eprintln!(
        "rosbags read {} messages of {} types back",
        got["count"],
        types.len()
    );
}

#[test]
fn batch_is_the_cartesian_product_and_shards_partition_it() {
    let dir = tmp("batch");
    let trial = std::fs::read_to_string(shipped("default.toml"))
        .unwrap()
        .replace(
            "../../urdf/",
            &format!("{}/urdf/", env!("CARGO_MANIFEST_DIR")),
        )
        .replace("duration = 1.0\n", "duration = 0.1\n")
        .replace("recovery = 1.0", "recovery = 0.0");
    std::fs::write(dir.join("t.toml"), trial).unwrap();
    std::fs::write(
        dir.join("sweep.toml"),
        "trial = \"t.toml\"\n[parameters]\n\"scene.object.material\" = [\"sweets-1-dual\", \"sweets-3-dual\"]\n\"script[0].gripper.position\" = [0.018, 0.017, 0.016]\n",
    )
    .unwrap();
    let sweep = load_sweep(&dir.join("sweep.toml")).unwrap();
    assert_eq!(sweep.len(), 6);
    let all = run_sweep(&sweep, 2, (0, 1));
    assert_eq!(
        all.iter().map(|r| r.index).collect::<Vec<_>>(),
        (0..6).collect::<Vec<_>>()
    );
    let mut union: Vec<usize> = (0..3)
        .flat_map(|i| run_sweep(&sweep, 1, (i, 3)).into_iter().map(|r| r.index))
        .collect();
    union.sort();
    assert_eq!(union, (0..6).collect::<Vec<_>>());
    // deeper squeeze, larger grip; each material in its rows
    let grip = |r: &rheograsp::grasp::batch::BatchRow| r.result.as_ref().unwrap().0;
    for m in 0..2 {
        let g: Vec<f64> = all[3 * m..3 * m + 3].iter().map(grip).collect();
        assert!(g[0] < g[1] && g[1] < g[2], "{g:?}");
        assert_eq!(
            all[3 * m].values[0].as_str(),
            Some(["sweets-1-dual", "sweets-3-dual"][m])
        );
    }
    // a bad value is an error naming it
    std::fs::write(
        dir.join("bad.toml"),
        "trial = \"t.toml\"\n[parameters]\n\"scene.dt\" = [0.005, -1.0]\n",
    )
    .unwrap();
    let e = load_sweep(&dir.join("bad.toml")).unwrap_err().to_string();
    assert!(e.contains("parameters.\"scene.dt\"[1]"), "{e}");
}

#[test]
fn dynamic_closing_on_nothing_reaches_the_target() {
    let trial = trial_with(
        "effort-limited.toml",
        &[(
            "scene.object.position",
            toml::Value::Array(vec![f(0.0), f(0.2), f(0.0)]),
        )],
    );
    let mut sim = GraspSim::new(&trial.scene).unwrap();
    sim.set_target(0, 0.005, Some(2.0)).unwrap();
    for _ in 0..200 {
        sim.step(trial.scene.dt).unwrap();
    }
    let q = sim.joint_positions();
    assert!((q[0] - 0.005).abs() < 1e-4, "{q:?}");
    assert!((q[1] - q[0]).abs() < 1e-6, "mimic follows: {q:?}");
    assert!(sim.joint_velocities()[0].abs() < 1e-3);
}

#[test]
fn dynamic_closing_on_the_object_stalls_at_the_effort_limit_without_chatter() {
    let trial = trial_with("effort-limited.toml", &[]);
    let run = run_grasp(&trial, &mut (), |_| {}).unwrap();
    let il = run
        .contact_links
        .iter()
        .position(|l| l == "left_finger")
        .unwrap();
    let ir = run
        .contact_links
        .iter()
        .position(|l| l == "right_finger")
        .unwrap();
    // the leader's limit 2 N is a generalized force on q; the mimic gears
    // the right finger 1:1, so each pad pushes 1 N
    let hold: Vec<_> = run
        .samples
        .iter()
        .filter(|s| s.t > 0.3 && s.t < 1.39)
        .collect();
    assert!(hold.len() > 50);
    for s in &hold {
        for i in [il, ir] {
            let fy = s.link_forces[i][1].abs();
            assert!((fy - 1.0).abs() < 0.05, "t = {}: pad force {fy} N", s.t);
        }
        // stalled: well short of the 10 mm target
        assert!(s.joint_positions[0] > 0.015, "{:?}", s.joint_positions);
    }
    // no chatter: the finger creeps inwards monotonically (the object
    // flows under the constant force) and the force stays flat
    for w in hold.windows(2) {
        assert!(w[1].joint_positions[0] <= w[0].joint_positions[0] + 1e-9);
        assert!((w[1].grip_force - w[0].grip_force).abs() < 2e-3);
    }
}

/// The contact stiffness estimate the hand gets (`K_L = k n̂ n̂ᵀ`, the
/// secant of the normal force over the finger's last normal travel) against
/// a finite difference of the world's contact force with respect to the
/// finger position: two identical simulations, closing on the object, take
/// one last step to set-points `δ` apart (kinematic mode: the finger is
/// where it is commanded); `k_fd = ΔF·n̂ / Δp·(−n̂)` at the same time and
/// history.
///
/// The coupling needs the stiffness's order of magnitude, not its value: an
/// estimate well below the true tangent leaves the explicit part of the
/// staggered coupling unstable, one above it only over-damps the finger.
/// Found (default.toml, fingers closing at 0.1 m/s = 0.5 mm per 5 ms step):
/// `k_fd` ≈ 936 N/m at 2 and 3 contact steps, the secant 5082 and 1520 N/m
/// (the onsets within the step and the force's rate dependence enter the
/// secant). Asserted: rank one along the normal, and within 0.5–2× of
/// `k_fd` after 3 contact steps (measured 1.6×). A tangent estimate is
/// future work (README, grasp section).
#[test]
fn contact_stiffness_estimate_matches_a_finite_difference_of_the_contact_force() {
    let trial = trial_with("default.toml", &[]);
    let scene = &trial.scene;
    let h = scene.dt;
    let mut a = GraspSim::new(scene).unwrap();
    let mut b = GraspSim::new(scene).unwrap();
    let j = a
        .joint_names()
        .iter()
        .position(|n| n == "left_finger_joint")
        .unwrap();
    let model_link = a.hand_model().link_index("left_finger").unwrap();
    let contact_link = a
        .contact_links()
        .iter()
        .position(|l| l == "left_finger")
        .unwrap();
    for s in [&mut a, &mut b] {
        s.set_target(j, 0.017, None).unwrap();
    }
    // close until the estimate has been updated over 3 contact steps
    let mut contact_steps = 0;
    let mut q_before = a.joint_positions()[j];
    while contact_steps < 3 {
        q_before = a.joint_positions()[j];
        a.step(h).unwrap();
        b.step(h).unwrap();
        if a.contact_stiffness()[model_link].is_some() {
            contact_steps += 1;
        }
        assert!(a.time() < 0.4, "no contact while closing");
    }
    let q = a.joint_positions()[j];
    // the last travel, to command a smaller one the servo lands on
    let q_prev_step = q - q_before;
    assert!(q_prev_step < 0.0, "still closing ({q_prev_step})");
    // a keeps closing at its pace (the secant is then the slope of the
    // loading curve); b stops a little short of where a gets to
    a.step(h).unwrap();
    let travel_a = a.joint_positions()[j] - q;
    assert!(
        (travel_a - q_prev_step).abs() < 0.05 * q_prev_step.abs(),
        "a closes at constant speed: {travel_a} vs {q_prev_step}"
    );
    b.set_target(j, q + 0.95 * travel_a, None).unwrap();
    b.step(h).unwrap();
    assert!((b.joint_positions()[j] - (q + 0.95 * travel_a)).abs() < 1e-12);
    let fa = a.link_wrenches()[contact_link].0;
    let fb = b.link_wrenches()[contact_link].0;
    let n = fa / fa.norm(); // direction of the force on the link
    let pa = a.link_poses()[model_link].1.translation.vector;
    let pb = b.link_poses()[model_link].1.translation.vector;
    let dp_in = (pa - pb).dot(&-n); // a is further into the object
    assert!(dp_in > 0.0);
    let k_fd = (fa - fb).dot(&n) / dp_in;
    let k_est = a.contact_stiffness()[model_link].expect("in contact");
    // K = k n̂ n̂ᵀ: the quadratic form along n̂ is k
    let k = (n.transpose() * k_est * n)[0];
    // and it is rank one along n̂
    let off = k_est * nalgebra::Vector3::new(n.y, -n.x, 0.0).normalize();
    assert!(off.norm() < 1e-9 * k.abs().max(1.0), "{off:?}");
    eprintln!(
        "contact stiffness: estimate {k:.1} N/m, finite difference {k_fd:.1} N/m (|F| = {:.3} N)",
        fa.norm()
    );
    assert!(k_fd > 0.0);
    assert!(
        (0.5 * k_fd..=2.0 * k_fd).contains(&k),
        "estimate {k} vs finite difference {k_fd}"
    );
}

/// A .vtu read back with `vtkio`'s reader: reference points and the
/// `displacement` point data.
fn read_vtu_points(path: &Path) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, usize) {
    use vtkio::model::{Attribute, DataSet, Piece};
    let vtk = vtkio::Vtk::import(path).unwrap_or_else(|e| panic!("vtkio: {e}"));
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("not an UnstructuredGrid")
    };
    let Piece::Inline(piece) = pieces.into_iter().next().unwrap() else {
        panic!("piece not inline")
    };
    let pts: Vec<f64> = piece.points.cast_into::<f64>().unwrap();
    let mut disp = Vec::new();
    for a in piece.data.point {
        if let Attribute::DataArray(d) = a {
            if d.name == "displacement" {
                disp = d.data.cast_into::<f64>().unwrap();
            }
        }
    }
    let three = |v: &[f64]| v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect::<Vec<_>>();
    (three(&pts), three(&disp), piece.cells.types.len())
}

/// `rheograsp grasp` writes the object's VTK series (shapes.pvd +
/// shapes/*.vtu) like trials and scenes: one file per snapshot at its time,
/// whose reference points plus displacement, taken from the plane's (u, z)
/// back to the world, are the snapshot's world positions; shapes.svg labels
/// its axes with the plane's coordinates.
#[test]
fn grasp_writes_a_vtk_series_and_labels_the_plane_axes() {
    use rheograsp::grasp::output::write_grasp_outputs;
    let trial = trial_with("default.toml", &[("output.recovery", f(0.0))]);
    let run = run_grasp(&trial, &mut (), |_| {}).unwrap();
    let dir = tmp("vtk");
    write_grasp_outputs(&dir, &trial, &run, None).unwrap();
    let pvd = std::fs::read_to_string(dir.join("shapes.pvd")).unwrap();
    let files: Vec<&str> = pvd
        .split("file=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap())
        .collect();
    assert_eq!(files.len(), run.snapshots.len());
    let plane = trial.scene.object_plane().unwrap();
    let mut snaps: Vec<_> = run.snapshots.iter().collect();
    snaps.sort_by(|a, b| a.t.total_cmp(&b.t));
    let times: Vec<f64> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap().parse().unwrap())
        .collect();
    for ((file, snap), t) in files.iter().zip(&snaps).zip(&times) {
        assert_eq!(*t, snap.t, "{file}");
        let (pts, disp, cells) = read_vtu_points(&dir.join(file));
        assert_eq!(pts.len(), snap.positions.len());
        assert_eq!(cells, run.n_elements);
        for ((p, u), want) in pts.iter().zip(&disp).zip(&snap.positions) {
            assert_eq!(p[2], 0.0);
            let x = plane.point_to_world(&nalgebra::Point2::new(p[0] + u[0], p[1] + u[1]));
            for k in 0..3 {
                assert!((x[k] - want[k]).abs() < 1e-12, "{file}: {x:?} vs {want:?}");
            }
        }
    }
    let svg = std::fs::read_to_string(dir.join("shapes.svg")).unwrap();
    assert!(
        svg.contains("u (m)") && svg.contains("z (m)"),
        "axis labels"
    );
    assert!(!svg.contains("x (m)") && !svg.contains("y (m)"));
}
