//! The boundary between the ROS 2 node and the simulation it serves.
//!
//! The node never touches physics state directly: a [`NodeSimulation`] lives
//! on the physics thread (see [`crate::node::physics`]), receives validated
//! [`JointCommand`]s there and hands back one [`Snapshot`] per step. Anything
//! that can be stepped this way (the FE `World` with a URDF hand, or a test
//! double) can be served over ROS 2.
//!
//! Frames follow REP 103/105: SI units, right-handed, z up; poses are named
//! `X_AB` (pose of frame B in frame A), positions `p_AQ`.

use nalgebra::{Isometry3, Vector3};
use std::sync::Arc;

/// One joint's position target, by index into [`NodeSimulation::joint_names`].
#[derive(Clone, Debug, PartialEq)]
pub struct JointTarget {
    /// Index into [`NodeSimulation::joint_names`].
    pub joint: usize,
    /// Position target (m for prismatic, rad for revolute joints).
    pub position: f64,
    /// Effort limit for reaching it (N or N·m, > 0); `None` = the URDF limit.
    pub max_effort: Option<f64>,
}

/// A validated position command for some of the joints (the others keep
/// their targets).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct JointCommand {
    /// The targets; each joint at most once.
    pub targets: Vec<JointTarget>,
}

/// Why the simulation refused a command (e.g. a passive joint, a target
/// outside the joint's range when the simulation does not clamp).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{reason}")]
pub struct Rejected {
    /// Human-readable reason, naming the joint.
    pub reason: String,
}

/// Why a step failed (the physics thread stops stepping and reports it).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("simulation step failed: {reason}")]
pub struct StepFailed {
    /// Human-readable reason.
    pub reason: String,
}

/// A transform between two frames that the node broadcasts on `/tf`
/// (moving) or `/tf_static` (fixed), like robot_state_publisher does for
/// the joints of a URDF.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSpec {
    /// Parent frame (REP 105 name, without the node's `frame_prefix`).
    pub parent: String,
    /// Child frame.
    pub child: String,
    /// `Some(X_PC)` for a fixed transform (sent once on `/tf_static`),
    /// `None` for a moving one (sent with every snapshot on `/tf`).
    pub fixed: Option<Isometry3<f64>>,
}

/// Contact state of one link that can touch the object.
#[allow(non_snake_case)] // frame-named fields (X_WL, f_W)
#[derive(Clone, Debug, PartialEq)]
pub struct LinkContact {
    /// Pose of the link frame in the world frame.
    pub X_WL: Isometry3<f64>,
    /// Force on the link from the object, world frame (N).
    pub f_W: Vector3<f64>,
    /// Torque on the link from the object about the link origin, world
    /// frame (N·m).
    pub tau_W: Vector3<f64>,
    /// Whether the link touches the object.
    pub touching: bool,
}

/// Everything the node publishes about one physics step.
#[allow(non_snake_case)] // frame-named fields (support_force_W)
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Simulation time at the end of the step (s).
    pub time: f64,
    /// Number of steps since start or the last reset.
    pub step: u64,
    /// Joint positions, order of [`NodeSimulation::joint_names`] (m or rad).
    pub joint_position: Vec<f64>,
    /// Joint velocities (m/s or rad/s).
    pub joint_velocity: Vec<f64>,
    /// Joint efforts along the joint axes (N or N·m).
    pub joint_effort: Vec<f64>,
    /// The position target each joint is driven to now (m or rad).
    pub joint_target: Vec<f64>,
    /// Moving transforms `X_PC`, one per [`FrameSpec`] with `fixed: None`,
    /// in the order of [`NodeSimulation::frames`].
    pub moving_transforms: Vec<Isometry3<f64>>,
    /// One per [`NodeSimulation::contact_links`].
    pub contacts: Vec<LinkContact>,
    /// What a force plate under the object reads: force (N) and torque
    /// about the world origin (N·m), world frame, on the plate.
    pub support_force_W: Vector3<f64>,
    /// See `support_force_W`.
    pub support_torque_W: Vector3<f64>,
    /// Object node positions, world frame (m).
    pub node_positions: Vec<[f64; 3]>,
    /// Per node: touches a link.
    pub node_contact: Vec<bool>,
    /// Surface triangles of the object (node indices, counter-clockwise
    /// seen from outside); for a 2D object every triangle of the mesh.
    /// Shared: it only changes when the object is remeshed.
    pub surface_triangles: Arc<Vec<[u32; 3]>>,
}

/// A simulation the node can serve. It is moved to the physics thread
/// (hence `Send`) and owned there; nothing else touches it.
pub trait NodeSimulation: Send {
    /// Names of the joints, in the order of `/joint_states`.
    fn joint_names(&self) -> &[String];
    /// Names of the links that can touch the object (one
    /// `/rheograsp/contact/<link>` topic each), in the order of the URDF's
    /// links that have collisions.
    fn contact_links(&self) -> &[String];
    /// The frames broadcast on `/tf` and `/tf_static`.
    fn frames(&self) -> &[FrameSpec];
    /// The URDF published on `/robot_description`.
    fn urdf(&self) -> &str;
    /// Whether `joint` can be commanded (false for mimic joints, which
    /// follow their leader). Default: every joint.
    fn is_actuated(&self, _joint: usize) -> bool {
        true
    }
    /// Set position targets (and effort limits). Called on the physics
    /// thread between steps; takes effect in the next step.
    fn apply(&mut self, cmd: &JointCommand) -> Result<(), Rejected>;
    /// Advance by `h` seconds and report the new state.
    fn step(&mut self, h: f64) -> Result<Snapshot, StepFailed>;
    /// Back to the initial state (time 0, initial targets).
    fn reset(&mut self);
    /// The state now, without stepping (after construction or a reset).
    fn snapshot(&self) -> Snapshot;
}
