//! TEST DOUBLE for the node tests: a kinematic parallel gripper closing on
//! an analytic elastic disc. It is *not* the rheograsp physics; it is small
//! enough that every number the node publishes can be predicted in closed
//! form by the tests:
//!
//! - two prismatic fingers; joint position `q` = distance of the finger face
//!   from the gripper's centre plane y = 0 (m), range [0, `Q_MAX`];
//! - each finger is servoed to its target with speed
//!   `min(V_MAX, KP·|target − q|)`;
//! - a disc of radius `R` at the origin pushes a finger whose face is inside
//!   it with `f = K·(R − q)` (N); a finger cannot push harder than its effort
//!   limit, so it stops at `q = R − limit/K`;
//! - joint effort = −f (the motor pushes towards −q), velocity = Δq/h;
//! - the contact acts at (0, ±q, 0), the finger link origin is `LINK_Z`
//!   above it, so the torque about the link origin is (LINK_Z·f, 0, 0) in
//!   the left link frame; the right link frame is turned by π about z;
//! - object nodes: the centre and `N_RING` ring nodes, flattened where a
//!   finger is inside the disc; surface = the `N_RING` fan triangles;
//! - the force plate reads the weight, (0, 0, −M·G), torque 0.
#![allow(dead_code, non_snake_case)]

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rheograsp::node::{
    FrameSpec, JointCommand, LinkContact, NodeSimulation, Rejected, Snapshot, StepFailed,
};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

pub const R: f64 = 0.02;
pub const K: f64 = 500.0;
pub const V_MAX: f64 = 0.05;
pub const KP: f64 = 20.0;
pub const Q_MAX: f64 = 0.05;
pub const Q0: f64 = 0.04;
pub const EFFORT_LIMIT: f64 = 20.0;
pub const LINK_Z: f64 = 0.01;
pub const N_RING: usize = 32;
pub const M: f64 = 0.01;
pub const G: f64 = 9.81;

pub const URDF: &str = r#"<?xml version="1.0"?>
<robot name="toy_parallel_gripper">
  <link name="base_link"/>
  <link name="left_finger"><collision><geometry><box size="0.01 0.004 0.02"/></geometry></collision></link>
  <link name="right_finger"><collision><geometry><box size="0.01 0.004 0.02"/></geometry></collision></link>
  <joint name="left_finger_joint" type="prismatic">
    <parent link="base_link"/><child link="left_finger"/><origin xyz="0 0 0.01"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.05" effort="20" velocity="0.05"/>
  </joint>
  <joint name="right_finger_joint" type="prismatic">
    <parent link="base_link"/><child link="right_finger"/><origin xyz="0 0 0.01" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.05" effort="20" velocity="0.05"/>
  </joint>
</robot>
"#;

pub struct ToyGripper {
    names: Vec<String>,
    links: Vec<String>,
    frames: Vec<FrameSpec>,
    q: [f64; 2],
    v: [f64; 2],
    target: [f64; 2],
    limit: [f64; 2],
    time: f64,
    step: u64,
    tris: Arc<Vec<[u32; 3]>>,
    /// Sleep this long in every step (to emulate a heavy step).
    pub step_cost: std::time::Duration,
    /// Steps taken since construction (shared with the test; not reset).
    pub steps_taken: Arc<AtomicU64>,
}

impl Default for ToyGripper {
    fn default() -> Self {
        Self::new()
    }
}

/// Contact force magnitude on a finger at `q` (N).
pub fn force_at(q: f64) -> f64 {
    K * (R - q).max(0.0)
}

/// Where a finger stops against the disc with effort limit `limit`.
pub fn stall_position(limit: f64) -> f64 {
    R - limit / K
}

pub fn X_WL(side: usize, q: f64) -> Isometry3<f64> {
    if side == 0 {
        Isometry3::from_parts(
            Translation3::new(0.0, q, LINK_Z),
            UnitQuaternion::identity(),
        )
    } else {
        Isometry3::from_parts(
            Translation3::new(0.0, -q, LINK_Z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
        )
    }
}

impl ToyGripper {
    pub fn new() -> Self {
        let tris = (0..N_RING)
            .map(|i| [0, 1 + i as u32, 1 + ((i + 1) % N_RING) as u32])
            .collect();
        Self {
            names: vec!["left_finger_joint".into(), "right_finger_joint".into()],
            links: vec!["left_finger".into(), "right_finger".into()],
            frames: vec![
                FrameSpec {
                    parent: "world".into(),
                    child: "base_link".into(),
                    fixed: Some(Isometry3::identity()),
                },
                FrameSpec {
                    parent: "base_link".into(),
                    child: "left_finger".into(),
                    fixed: None,
                },
                FrameSpec {
                    parent: "base_link".into(),
                    child: "right_finger".into(),
                    fixed: None,
                },
            ],
            q: [Q0; 2],
            v: [0.0; 2],
            target: [Q0; 2],
            limit: [EFFORT_LIMIT; 2],
            time: 0.0,
            step: 0,
            tris: Arc::new(tris),
            step_cost: std::time::Duration::ZERO,
            steps_taken: Arc::new(AtomicU64::new(0)),
        }
    }

    pub fn nodes(&self) -> (Vec<[f64; 3]>, Vec<bool>) {
        let mut pos = vec![[0.0, 0.0, 0.0]];
        let mut contact = vec![false];
        for i in 0..N_RING {
            let a = 2.0 * std::f64::consts::PI * i as f64 / N_RING as f64;
            let (x, mut y) = (R * a.cos(), R * a.sin());
            let mut c = false;
            if y >= self.q[0] {
                y = self.q[0];
                c = true;
            }
            if y <= -self.q[1] {
                y = -self.q[1];
                c = true;
            }
            pos.push([x, y, 0.0]);
            contact.push(c);
        }
        (pos, contact)
    }
}

impl NodeSimulation for ToyGripper {
    fn joint_names(&self) -> &[String] {
        &self.names
    }
    fn contact_links(&self) -> &[String] {
        &self.links
    }
    fn frames(&self) -> &[FrameSpec] {
        &self.frames
    }
    fn urdf(&self) -> &str {
        URDF
    }
    fn apply(&mut self, cmd: &JointCommand) -> Result<(), Rejected> {
        for t in &cmd.targets {
            if !(0.0..=Q_MAX).contains(&t.position) {
                return Err(Rejected {
                    reason: format!(
                        "target {} of {} outside [0, {Q_MAX}] m",
                        t.position, self.names[t.joint]
                    ),
                });
            }
        }
        for t in &cmd.targets {
            self.target[t.joint] = t.position;
            self.limit[t.joint] = t.max_effort.unwrap_or(EFFORT_LIMIT).min(EFFORT_LIMIT);
        }
        Ok(())
    }
    fn step(&mut self, h: f64) -> Result<Snapshot, StepFailed> {
        if !self.step_cost.is_zero() {
            std::thread::sleep(self.step_cost);
        }
        for i in 0..2 {
            let err = self.target[i] - self.q[i];
            let speed = (KP * err.abs()).min(V_MAX);
            let q_free = self.q[i] + err.signum() * speed * h;
            let q_new = q_free.max(stall_position(self.limit[i])).clamp(0.0, Q_MAX);
            self.v[i] = (q_new - self.q[i]) / h;
            self.q[i] = q_new;
        }
        self.time += h;
        self.step += 1;
        self.steps_taken.fetch_add(1, Ordering::Relaxed);
        Ok(self.snapshot())
    }
    fn reset(&mut self) {
        let (cost, counter) = (self.step_cost, self.steps_taken.clone());
        *self = Self::new();
        self.step_cost = cost;
        self.steps_taken = counter;
    }
    fn snapshot(&self) -> Snapshot {
        let f = [force_at(self.q[0]), force_at(self.q[1])];
        let (node_positions, node_contact) = self.nodes();
        let contacts = (0..2)
            .map(|i| {
                let sign = if i == 0 { 1.0 } else { -1.0 };
                let f_W = Vector3::new(0.0, sign * f[i], 0.0);
                let r = Vector3::new(0.0, 0.0, -LINK_Z); // contact point − link origin
                LinkContact {
                    X_WL: X_WL(i, self.q[i]),
                    f_W,
                    tau_W: r.cross(&f_W),
                    touching: f[i] > 0.0,
                }
            })
            .collect();
        Snapshot {
            time: self.time,
            step: self.step,
            joint_position: self.q.to_vec(),
            joint_velocity: self.v.to_vec(),
            joint_effort: vec![-f[0], -f[1]],
            joint_target: self.target.to_vec(),
            moving_transforms: vec![X_WL(0, self.q[0]), X_WL(1, self.q[1])],
            contacts,
            support_force_W: Vector3::new(0.0, 0.0, -M * G),
            support_torque_W: Vector3::zeros(),
            node_positions,
            node_contact,
            surface_triangles: self.tris.clone(),
        }
    }
}

/// Log to stderr at `RHEOGRASP_TEST_LOG` (error..trace; unset: off), for
/// debugging the DDS tests.
pub fn init_test_log() {
    struct L(log::LevelFilter);
    impl log::Log for L {
        fn enabled(&self, m: &log::Metadata) -> bool {
            m.level() <= self.0
        }
        fn log(&self, r: &log::Record) {
            if self.enabled(r.metadata()) {
                eprintln!("[{} {}] {}", r.level(), r.target(), r.args());
            }
        }
        fn flush(&self) {}
    }
    if let Some(level) = std::env::var("RHEOGRASP_TEST_LOG")
        .ok()
        .and_then(|v| v.parse::<log::LevelFilter>().ok())
    {
        if log::set_logger(Box::leak(Box::new(L(level)))).is_ok() {
            log::set_max_level(level);
        }
    }
}
