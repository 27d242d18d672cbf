//! The node's parts that need no DDS: config, ROS environment, command
//! validation, trajectory sampling, message conversion, the netns check and
//! the physics thread with the test double.

mod common_node;

use common_node::*;
use nalgebra::Vector3;
use rheograsp::node::config::{ClockMode, NodeConfig, NodeConfigError, ServiceMappingChoice};
use rheograsp::node::convert;
use rheograsp::node::env::{DiscoveryRange, RosEnvironment};
use rheograsp::node::physics::{spawn_physics, PhysicsInput, PhysicsOutput};
use rheograsp::node::sim::{JointCommand, JointTarget, NodeSimulation};
use rheograsp::node::trajectory::{Trajectory, TrajectoryPoint};
use rheograsp::node::validate::{
    joint_command_from_state, trajectory_from_msg, RawPoint, RejectKind, TrajectoryLimits,
};
use std::collections::HashMap;
use std::path::Path;

fn names() -> Vec<String> {
    vec!["left_finger_joint".into(), "right_finger_joint".into()]
}

#[test]
fn defaults_are_what_the_docs_and_the_shipped_file_say() {
    let d = NodeConfig::default();
    assert_eq!(d.ros.namespace, "/");
    assert_eq!(d.ros.frame_prefix, "");
    assert_eq!(d.ros.world_frame, "world");
    assert_eq!(d.ros.service_mapping, ServiceMappingChoice::Cyclone);
    assert_eq!(d.clock.mode, ClockMode::Realtime);
    assert_eq!(d.clock.physics_rate, 1000.0);
    assert_eq!(d.clock.publish_rate, 100.0);
    assert_eq!(d.clock.mesh_rate, 10.0);
    assert_eq!(d.clock.diagnostics_rate, 1.0);
    assert_eq!(d.channels.command_capacity, 256);
    assert_eq!(d.channels.snapshot_capacity, 8);
    assert_eq!(d.gripper.joints, vec!["left_finger_joint".to_string()]);
    assert_eq!(d.gripper.goal_tolerance, 0.001);
    assert_eq!(d.gripper.stall_velocity_threshold, 0.001);
    assert_eq!(d.gripper.stall_timeout, 1.0);
    assert!(!d.gripper.allow_stalling);
    assert_eq!(d.gripper.action_monitor_rate, 20.0);
    assert_eq!(d.trajectory.goal_tolerance, 0.01);
    assert_eq!(d.trajectory.goal_time_tolerance, 0.5);
    assert_eq!(d.trajectory.max_duration, 3600.0);
    assert_eq!(d.trajectory.max_points, 100_000);
    assert_eq!(d.scene.object.material, "sweets-1-dual");
    assert_eq!(d.scene.object.dimension, 2);
    assert_eq!(d.scene.object.radius, Some(0.02));
    assert_eq!(d.scene.hand, Path::new("../urdf/parallel_gripper.urdf"));
    assert!(d.shm.enabled);
    assert_eq!(d.shm.config, rheograsp::shm::ShmConfig::default());
    d.validate(Path::new("<default>")).unwrap();
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/node.toml");
    assert_eq!(NodeConfig::load(&shipped).unwrap(), d);
    // the empty file is the defaults too
    assert_eq!(NodeConfig::from_toml("", Path::new("x")).unwrap(), d);
}

#[test]
fn bad_config_values_name_the_file_and_field() {
    let cases = [
        ("[clock]\nphysics_rate = 0.0", "clock.physics_rate"),
        ("[clock]\npublish_rate = 2000.0", "clock.publish_rate"),
        ("[clock]\nmesh_rate = 200.0", "clock.mesh_rate"),
        ("[ros]\nnamespace = \"left\"", "ros.namespace"),
        ("[ros]\nnamespace = \"/a//b\"", "ros.namespace"),
        ("[ros]\nnamespace = \"/1abc\"", "ros.namespace"),
        ("[gripper]\njoints = []", "gripper.joints"),
        ("[gripper]\nstall_timeout = -1.0", "gripper.stall_timeout"),
        (
            "[channels]\ncommand_capacity = 0",
            "channels.command_capacity",
        ),
        ("[shm]\nstate_buffer = 0", "shm.state_buffer"),
        ("[trajectory]\nmax_points = 0", "trajectory.max_points"),
    ];
    for (text, field) in cases {
        match NodeConfig::from_toml(text, Path::new("my/node.toml")) {
            Err(NodeConfigError::Invalid { path, field: f, .. }) => {
                assert_eq!(f, field, "{text}");
                assert_eq!(path, Path::new("my/node.toml"));
            }
            other => panic!("{text}: expected invalid {field}, got {other:?}"),
        }
    }
    let e = NodeConfig::from_toml("[clock]\nspeed = 3", Path::new("n.toml")).unwrap_err();
    assert!(matches!(e, NodeConfigError::Parse { .. }));
    assert!(
        e.to_string().contains("n.toml") && e.to_string().contains("speed"),
        "{e}"
    );
    let e = NodeConfig::from_toml("[clock]\nmode = \"fast\"", Path::new("n.toml")).unwrap_err();
    assert!(e.to_string().contains("fast"), "{e}");
}

fn env_of(pairs: &[(&str, &str)]) -> Result<RosEnvironment, rheograsp::node::env::RosEnvError> {
    let m: HashMap<String, String> = pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    RosEnvironment::resolve(|k| m.get(k).cloned())
}

#[test]
fn ros_environment_is_resolved_as_jazzy_does() {
    let e = env_of(&[]).unwrap();
    assert_eq!((e.domain_id, e.range), (0, DiscoveryRange::Subnet));
    assert_eq!(e.only_networks(), None);
    assert_eq!(env_of(&[("ROS_DOMAIN_ID", "42")]).unwrap().domain_id, 42);
    assert_eq!(env_of(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
    assert!(env_of(&[("ROS_DOMAIN_ID", "233")]).is_err());
    assert!(env_of(&[("ROS_DOMAIN_ID", "x")]).is_err());
    let l = env_of(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap();
    assert_eq!(l.range, DiscoveryRange::Localhost);
    assert_eq!(
        l.only_networks(),
        Some(vec![std::net::IpAddr::from([127, 0, 0, 1])])
    );
    // the newer variable wins over the deprecated one
    let s = env_of(&[
        ("ROS_LOCALHOST_ONLY", "1"),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
    ])
    .unwrap();
    assert_eq!(s.range, DiscoveryRange::Subnet);
    let off = env_of(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]).unwrap();
    assert_eq!(off.only_networks(), Some(vec![]));
    assert!(!off.same_host_loopback());
    let e = env_of(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]).unwrap_err();
    assert_eq!(e.variable, "ROS_AUTOMATIC_DISCOVERY_RANGE");
    assert!(env_of(&[("ROS_LOCALHOST_ONLY", "yes")]).is_err());
}

#[test]
fn joint_commands_are_validated_whole() {
    let k = names();
    let n = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let ok = joint_command_from_state(&k, &n(&["right_finger_joint"]), &[0.01], &[], &[f64::NAN])
        .unwrap();
    assert_eq!(
        ok.targets,
        vec![JointTarget {
            joint: 1,
            position: 0.01,
            max_effort: None
        }]
    );
    let with_effort =
        joint_command_from_state(&k, &n(&["left_finger_joint"]), &[0.01], &[0.0], &[4.0]).unwrap();
    assert_eq!(with_effort.targets[0].max_effort, Some(4.0));
    let kind = |r: Result<JointCommand, rheograsp::node::validate::Rejection>| r.unwrap_err().kind;
    assert_eq!(
        kind(joint_command_from_state(
            &k,
            &n(&["elbow"]),
            &[0.0],
            &[],
            &[]
        )),
        RejectKind::UnknownJoint
    );
    assert_eq!(
        kind(joint_command_from_state(
            &k,
            &n(&["left_finger_joint"]),
            &[f64::INFINITY],
            &[],
            &[]
        )),
        RejectKind::NonFinite
    );
    assert_eq!(
        kind(joint_command_from_state(&k, &k, &[0.0], &[], &[])),
        RejectKind::LengthMismatch
    );
    assert_eq!(
        kind(joint_command_from_state(&k, &k, &[0.0, 0.0], &[0.0], &[])),
        RejectKind::LengthMismatch
    );
    assert_eq!(
        kind(joint_command_from_state(
            &k,
            &n(&["left_finger_joint", "left_finger_joint"]),
            &[0.0, 0.0],
            &[],
            &[]
        )),
        RejectKind::DuplicateJoint
    );
    assert_eq!(
        kind(joint_command_from_state(
            &k,
            &n(&["left_finger_joint"]),
            &[0.0],
            &[],
            &[-1.0]
        )),
        RejectKind::BadEffort
    );
    assert_eq!(
        kind(joint_command_from_state(&k, &[], &[], &[], &[])),
        RejectKind::Empty
    );
    let e = joint_command_from_state(&k, &n(&["elbow"]), &[0.0], &[], &[]).unwrap_err();
    assert!(e.message.contains("elbow"), "{}", e.message);
}

#[test]
fn trajectories_are_validated_and_sampled_like_joint_trajectory_controller() {
    let k = names();
    let lim = TrajectoryLimits {
        max_duration: 10.0,
        max_points: 10,
    };
    let pt = |p: &'static [f64], t: f64| RawPoint {
        positions: p,
        time_from_start: t,
        ..Default::default()
    };
    let bad_time = trajectory_from_msg(&k, &k, &[pt(&[0.0, 0.0], 1.0), pt(&[0.0, 0.0], 1.0)], lim);
    assert_eq!(bad_time.unwrap_err().kind, RejectKind::BadTiming);
    let too_long = trajectory_from_msg(&k, &k, &[pt(&[0.0, 0.0], 11.0)], lim);
    assert_eq!(too_long.unwrap_err().kind, RejectKind::BadTiming);
    let nan = trajectory_from_msg(&k, &k, &[pt(&[f64::NAN, 0.0], 1.0)], lim);
    assert_eq!(nan.unwrap_err().kind, RejectKind::NonFinite);
    assert_eq!(
        trajectory_from_msg(&k, &k, &[], lim).unwrap_err().kind,
        RejectKind::Empty
    );

    // linear from the activation state to the first point, then between
    let t = trajectory_from_msg(
        &k,
        &k,
        &[pt(&[0.02, 0.03], 1.0), pt(&[0.04, 0.01], 3.0)],
        lim,
    )
    .unwrap();
    let mut out = [0.0; 2];
    let q0 = [0.0, 0.05];
    t.sample(&q0, 0.5, &mut out);
    assert!((out[0] - 0.01).abs() < 1e-15 && (out[1] - 0.04).abs() < 1e-15);
    t.sample(&q0, 2.0, &mut out);
    assert!((out[0] - 0.03).abs() < 1e-15 && (out[1] - 0.02).abs() < 1e-15);
    t.sample(&q0, 5.0, &mut out);
    assert_eq!(out, [0.04, 0.01]);

    // cubic Hermite with velocities reproduces a cubic exactly:
    // q(t) = t³ − t on [1, 2] has q(1) = 0, q'(1) = 2, q(2) = 6, q'(2) = 11
    let h = Trajectory {
        joints: vec![0],
        points: vec![
            TrajectoryPoint {
                time: 1.0,
                positions: vec![0.0],
                velocities: Some(vec![2.0]),
            },
            TrajectoryPoint {
                time: 2.0,
                positions: vec![6.0],
                velocities: Some(vec![11.0]),
            },
        ],
    };
    for s in [1.1, 1.25, 1.5, 1.9] {
        let mut o = [0.0];
        h.sample(&[0.0], s, &mut o);
        let exact: f64 = s * s * s - s;
        assert!((o[0] - exact).abs() < 1e-12, "t={s}: {} vs {exact}", o[0]);
    }
}

#[test]
fn netns_check_accepts_only_a_lone_loopback_up_with_multicast() {
    use rheograsp::node::netns::{check_interfaces, interfaces, NetnsError};
    let l = |flags: u32| vec![("lo".to_string(), flags)];
    assert_eq!(check_interfaces(&l(0x1009)), Ok(())); // UP | LOOPBACK | MULTICAST
    assert!(matches!(
        check_interfaces(&l(0x9)),
        Err(NetnsError::LoopbackNotReady(_))
    ));
    assert!(matches!(
        check_interfaces(&l(0x1008)),
        Err(NetnsError::LoopbackNotReady(_))
    ));
    let mut two = l(0x1009);
    two.push(("eth0".into(), 0x1003));
    assert!(
        matches!(check_interfaces(&two), Err(NetnsError::OtherInterfaces(s)) if s.contains("eth0"))
    );
    // the real list of this process: it always has lo
    let here = interfaces().unwrap();
    assert!(here.iter().any(|(n, _)| n == "lo"), "{here:?}");
}

#[test]
fn messages_carry_the_snapshot_in_ros_conventions() {
    let mut sim = ToyGripper::new();
    sim.apply(&JointCommand {
        targets: vec![
            JointTarget {
                joint: 0,
                position: 0.0,
                max_effort: Some(4.0),
            },
            JointTarget {
                joint: 1,
                position: 0.0,
                max_effort: Some(1.0),
            },
        ],
    })
    .unwrap();
    let mut snap = sim.snapshot();
    for _ in 0..2000 {
        snap = sim.step(1e-3).unwrap();
    }
    // right link frame is turned by π about z: a world force (0, −f, 0)
    // reads (0, f, 0) in it; torque about the link origin likewise
    let c = convert::contact_wrench(&snap.contacts[1], "right_finger", 7);
    let f = 1.0;
    assert!((c.wrench.force.y - f).abs() < 1e-9 && c.wrench.force.x.abs() < 1e-12);
    assert!((c.wrench.torque.x - LINK_Z * f).abs() < 1e-9);
    assert_eq!(c.header.frame_id, "right_finger");
    assert_eq!((c.header.stamp.sec, c.header.stamp.nanosec), (0, 7));
    // the same wrench rotated back to the world frame by the quaternion of
    // /tf gives the world force
    let tf = convert::tf_moving(&snap, sim.frames(), "p/", 0);
    assert_eq!(tf.transforms[1].header.frame_id, "p/base_link");
    assert_eq!(tf.transforms[1].child_frame_id, "p/right_finger");
    let q = &tf.transforms[1].transform.rotation;
    let rot =
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
    let f_w = rot * Vector3::new(c.wrench.force.x, c.wrench.force.y, c.wrench.force.z);
    assert!((f_w - Vector3::new(0.0, -f, 0.0)).norm() < 1e-9);

    let cloud = convert::node_cloud(&snap, "world", 0);
    assert_eq!(cloud.width as usize, N_RING + 1);
    assert_eq!(cloud.row_step as usize, cloud.data.len());
    let (pos, contact) = sim.nodes();
    for (k, (p, c)) in pos.iter().zip(&contact).enumerate() {
        let o = k * cloud.point_step as usize;
        let y = f32::from_le_bytes(cloud.data[o + 4..o + 8].try_into().unwrap());
        assert_eq!(y, p[1] as f32);
        assert_eq!(cloud.data[o + 12], u8::from(*c));
    }
    let m = convert::mesh_marker(&snap, "world", 0);
    assert_eq!(m.points.len(), 3 * N_RING);
    assert_eq!(m.type_, 11);
}

#[test]
fn physics_thread_applies_commands_counts_and_resets() {
    let mut cfg = NodeConfig::default();
    cfg.clock.mode = ClockMode::Lockstep;
    cfg.clock.publish_rate = 1000.0;
    cfg.clock.mesh_rate = 100.0;
    let (tx, mut rx) = tokio::sync::mpsc::channel(4);
    let h = spawn_physics(Box::new(ToyGripper::new()), &cfg, tx, vec![]).unwrap();
    let next = |rx: &mut tokio::sync::mpsc::Receiver<PhysicsOutput>| match rx.blocking_recv() {
        Some(PhysicsOutput::Snapshot(p)) => p,
        other => panic!("{other:?}"),
    };
    let first = next(&mut rx);
    assert_eq!(first.command_seq, 0);
    assert_eq!(first.snapshot.joint_position, vec![Q0, Q0]);
    h.input
        .try_send(PhysicsInput::Command {
            seq: 7,
            cmd: JointCommand {
                targets: vec![JointTarget {
                    joint: 0,
                    position: 0.03,
                    max_effort: None,
                }],
            },
        })
        .unwrap();
    // lockstep: every step published; the command shows within a few steps
    let mut p = next(&mut rx);
    let mut n = 0;
    while p.command_seq != 7 {
        p = next(&mut rx);
        n += 1;
        assert!(n < 20, "command not applied");
    }
    // from then on the left finger closes at V_MAX per second of sim time
    let (t1, q1) = (p.snapshot.time, p.snapshot.joint_position[0]);
    for _ in 0..50 {
        p = next(&mut rx);
    }
    let speed = (q1 - p.snapshot.joint_position[0]) / (p.snapshot.time - t1);
    assert!((speed - V_MAX).abs() < 1e-9, "closing speed {speed}");
    assert_eq!(
        p.stamp_ns,
        (p.snapshot.time * 1e9).round() as i64,
        "lockstep stamps are sim time"
    );
    // out-of-range target: refused by the simulation, counted
    h.input
        .try_send(PhysicsInput::Command {
            seq: 8,
            cmd: JointCommand {
                targets: vec![JointTarget {
                    joint: 0,
                    position: 1.0,
                    max_effort: None,
                }],
            },
        })
        .unwrap();
    let (rtx, rrx) = tokio::sync::oneshot::channel();
    h.input
        .try_send(PhysicsInput::Reset { reply: rtx })
        .unwrap();
    let mut p = next(&mut rx);
    while p.snapshot.time > 0.0 {
        p = next(&mut rx);
    }
    rrx.blocking_recv().unwrap();
    assert_eq!(p.snapshot.joint_position, vec![Q0, Q0]);
    assert_eq!(
        h.stats
            .commands_rejected
            .load(std::sync::atomic::Ordering::Relaxed),
        1
    );
    assert_eq!(h.stats.resets.load(std::sync::atomic::Ordering::Relaxed), 1);
    h.stop.store(true, std::sync::atomic::Ordering::Relaxed);
    drop(rx);
    h.thread.join().unwrap();
}

/// Lockstep stamps stay on the step grid over a long run although the
/// simulation sums its time (`t += h`, as the toy and the hand do): after
/// 200 000 steps of 1 ms that sum has drifted far enough that rounding it
/// to nanoseconds misses k·h (checked here, so the test can fail), and
/// every published stamp must still be exactly k·1 000 000 ns with k the
/// step count.
#[test]
fn lockstep_stamps_stay_on_the_step_grid_over_a_long_run() {
    let mut cfg = NodeConfig::default();
    cfg.clock.mode = ClockMode::Lockstep;
    cfg.clock.physics_rate = 1000.0;
    cfg.clock.publish_rate = 1.0;
    cfg.clock.mesh_rate = 1.0;
    let h = cfg.step();
    let h_ns = 1_000_000;
    let n_pub = 200;
    // the naive sum, as the simulation keeps it
    let (mut t, mut off_grid) = (0.0_f64, 0);
    for k in 1..=1000 * n_pub {
        t += h;
        if k % 1000 == 0 && (t * 1e9).round() as i64 != k as i64 * h_ns {
            off_grid += 1;
        }
    }
    assert!(
        off_grid > 0,
        "the summed time never left the grid: the test cannot fail"
    );

    let (tx, mut rx) = tokio::sync::mpsc::channel(4);
    let ph = spawn_physics(Box::new(ToyGripper::new()), &cfg, tx, vec![]).unwrap();
    let mut seen = 0;
    while seen <= n_pub {
        match rx.blocking_recv() {
            Some(PhysicsOutput::Snapshot(p)) => {
                let k = p.snapshot.step as i64;
                assert_eq!(p.stamp_ns, k * h_ns, "stamp of step {k}");
                assert_eq!(p.snapshot.time, k as f64 * h, "time of step {k}");
                seen += 1;
            }
            other => panic!("{other:?}"),
        }
    }
    ph.stop.store(true, std::sync::atomic::Ordering::Relaxed);
    drop(rx);
    ph.thread.join().unwrap();
    eprintln!("{off_grid} of {n_pub} summed times rounded off the grid; every stamp on it");
}

#[test]
fn names_resolve_to_absolute_dds_topics_as_rcl_does() {
    use rheograsp::node::ros::resolve_name;
    use ros2_client::NodeName;
    let node = NodeName::new("/", "rheograsp").unwrap();
    let dds = |ns: &str, n: &str| resolve_name(ns, n).unwrap().to_dds_name("rt", &node, "");
    assert_eq!(dds("/", "joint_states"), "rt/joint_states");
    assert_eq!(
        dds("/", "rheograsp/contact/left_finger"),
        "rt/rheograsp/contact/left_finger"
    );
    assert_eq!(dds("/left", "joint_states"), "rt/left/joint_states");
    assert_eq!(
        dds("/robot/left", "rheograsp/mesh"),
        "rt/robot/left/rheograsp/mesh"
    );
    assert_eq!(dds("/left", "/tf"), "rt/tf");
    assert!(resolve_name("/", "bad name").is_err());
}

/// `rheograsp node` with a bad config exits non-zero with an error naming
/// the file and what is wrong, before any DDS socket is opened.
#[test]
fn node_cli_rejects_bad_configs_by_name() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shipped = std::fs::read_to_string(root.join("config/node.toml")).unwrap();
    let d = tempfile::tempdir().unwrap();
    let run = |name: &str, text: &str, extra: &[&str]| {
        let p = d.path().join(name);
        std::fs::write(&p, text).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_rheograsp"))
            .args(["node", "--no-shm", "--config"])
            .arg(&p)
            .args(extra)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
            p.display().to_string(),
        )
    };
    let (code, err, p) = run(
        "missing_urdf.toml",
        &shipped.replace("../urdf/parallel_gripper.urdf", "no_such_hand.urdf"),
        &[],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&p) && err.contains("no_such_hand.urdf"),
        "{err}"
    );
    let (code, err, p) = run(
        "bad_rate.toml",
        &shipped.replace("physics_rate = 1000.0", "physics_rate = -5.0"),
        &[],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&p) && err.contains("clock.physics_rate"),
        "{err}"
    );
    let (code, err, _) = run("ok.toml", &shipped, &["--run-for=-1"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("--run-for"), "{err}");
}

/// `config/node-3d.toml`: the shipped node config of the 3D speed goal (a
/// 3D object of at least 5,000 tetrahedra at 500 Hz) loads, validates and
/// builds a GraspSim with that many tetrahedra, whose step is 1/500 s.
#[test]
fn shipped_3d_node_config_builds_a_5000_tetrahedra_scene_at_500_hz() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/node-3d.toml");
    let cfg = NodeConfig::load(&file).unwrap();
    assert_eq!(cfg.clock.physics_rate, 500.0);
    assert_eq!(cfg.scene.object.dimension, 3);
    let sim = rheograsp::node::GraspNodeSim::from_config(&cfg, &file).unwrap();
    let scene = sim.grasp_sim().scene();
    assert_eq!(scene.object.dimension(), 3);
    // 10 x 10 x 9 cells of 6 tetrahedra, counted from the config
    let cells: usize = cfg.scene.object.cells.clone().unwrap().iter().product();
    assert_eq!(scene.object.n_elements(), 6 * cells);
    assert!(scene.object.n_elements() >= 5000);
    assert!((scene.dt - 1.0 / 500.0).abs() < 1e-15);
    // the rest is the 2D default's
    let d = NodeConfig::default();
    assert_eq!(cfg.ros, d.ros);
    assert_eq!(cfg.shm, d.shm);
    assert_eq!(cfg.gripper, d.gripper);
}
