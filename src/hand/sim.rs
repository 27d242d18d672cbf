//! Grasp dynamics of a hand: a rapier3d-f64 multibody driven by joint
//! servos, or ideal position control ([`SimMode`]).
//!
//! # The multibody
//! Every URDF link is a rapier rigid body with the URDF mass and inertia
//! (links without `<inertial>` get [`HandSimOptions::min_link_mass`]);
//! every joint is a reduced-coordinate `MultibodyJointSet` joint, inserted
//! parent before child (fixed, revolute about the URDF axis, continuous =
//! revolute without limits, prismatic along the axis) with the URDF
//! position limits and damping; a `<mimic>` joint is coupled to its leader
//! by rapier's `MultibodyDofCoupling` (`q = multiplier · q_leader +
//! offset`, a velocity-level equality with position-drift correction; it
//! holds to rounding, 1e-9 m or better in the tests) and gets no limits of
//! its own. The hand has no rapier colliders: contact is the FE world's
//! business.
//!
//! The root link is a rapier *fixed* body that is moved to
//! [`HandInputs::base_pose`] (the scripted base: lift, carry) at the start
//! of each step; the links move with it and rapier integrates the joints
//! in the base frame. Two facts of rapier 0.36 decide this: a multibody's
//! root velocity is always zeroed (`Multibody::update_velocities`), so a
//! moving root adds no inertial effect by itself; and a *kinematic* root
//! that sits in the active island makes the solver list the multibody
//! twice (`staged_island_solver/helpers.rs`: once for link 0, once for
//! link 1 of a non-dynamic root), which integrates every joint twice per
//! step (`Δq = 2 v h`: the finger overshoots, the servo chatters and
//! diverges). The base frame is not inertial: the step adds to every link
//! the inertial forces `−m (a_B + α_B × r + ω_B × (ω_B × r) + 2 ω_B × v_rel)`
//! at its centre of mass (`r` from the base origin) and the torque
//! `−I α_B`, with the base twist and its rate from finite differences of
//! the scripted poses (the gyroscopic torques that involve the base's spin
//! `ω_B` are left out: second order in the slow scripted rotations).
//! Reported link velocities are world ones: the base's plus rapier's
//! relative ones.
//!
//! # Integration
//! One rapier step per call with `num_solver_iterations = 1` (rapier's
//! substeps): semi-implicit Euler, `v⁺ = v + h M⁻¹ (τ + Jᵀ w + …)`,
//! `q⁺ = q + h v⁺`, with the joint damping and springs implicit (rapier adds
//! `h d + h² k` to the mass matrix diagonal) and 4 PGS iterations for the
//! limits and mimic couplings. rapier's mass properties are only set up by
//! a step, so the constructor runs one step of length 0 before reading
//! `dof_inverse_inertia` (before it, rapier's mass matrix is 1 on every dof).
//!
//! # The servos
//! Each actuated joint (not fixed, not mimic) has a position servo like a
//! ros2_control PID on an effort interface. The set-point `s` follows a
//! trapezoidal profile to the target: rate ≤ the URDF velocity limit
//! `v_max`, acceleration ≤ `v_max ω`, braking to land on the target. With
//! `s, ṡ` the set-point at the start of the step and `s̈` the change of
//! its rate over the step,
//!
//! `τ = clamp(k_p (s − q) + k_d (ṡ − q̇) + k_i ∫(s − q) dt + m s̈ + b ṡ⁺, ±τ_max)`,
//!
//! `k_p = m ω²`, `k_d = 2 ζ m ω`, `k_i = k_p ω / 10`, with `m` the joint's
//! apparent inertia (`1 / diag(M⁻¹)` from rapier's `dof_inverse_inertia`,
//! with the geared mimics added), `ω = 2π`
//! [`HandSimOptions::servo_bandwidth`] (lowered to `0.5 / h` for long
//! steps), `ζ` [`HandSimOptions::servo_damping_ratio`], `b` the drive
//! damping below and `ṡ⁺` the set-point rate over the step (the last two
//! terms are the feed-forward that makes an unloaded finger track the
//! profile exactly). The integral only runs while the servo is not
//! saturated (anti-windup). `τ_max` is [`HandInputs::max_effort`] of the
//! step or, where that is `None`, the URDF effort (never an earlier step's
//! limit). A stalled servo's set-point runs ahead of the joint into the
//! object; a new target on the other side of the joint (an "open" after a
//! stalled "close") restarts the profile from the measured position and
//! rate with a fresh integral, so the joint moves towards it at once
//! instead of pushing the old way until the set-point has come back. `τ` is applied as equal and opposite forces
//! (prismatic) or torques (revolute) on the child and parent links, so it
//! is exactly the effort reported in [`HandState::joint_efforts`]; a mimic
//! joint is passive (its load reaches the leader's servo through the
//! coupling), its effort is reported as 0. Each dof also has a viscous
//! transmission damping `b = 2 ζ_d m ω` ([`HandSimOptions::drive_damping_ratio`],
//! default 0.1) on top of the URDF damping: a servo saturated against an
//! elastic contact supplies a constant force and no damping, and without
//! the transmission's the stalled finger would ring at `sqrt(k/m)`
//! forever. It vanishes at rest, so a stalled finger presses with exactly
//! `τ_max`.
//!
//! # Coupling with the FE object (staggered)
//! One coupled step of length `h`, world time `t → t + h`:
//! 1. the FE world is stepped with the finger shapes at the link poses
//!    `X_WL(t)` of the last [`HandState`] (it moves its instruments to
//!    them over the step);
//! 2. the contact wrench it finds on each link (world frame, about the link
//!    origin) and, where it can, the contact stiffness `K_L = −∂f/∂p_L`
//!    go into [`HandInputs::external_wrenches`] and
//!    [`HandInputs::contact_stiffness`] of the next rapier step
//!    `t → t + h`, whose poses go to the next FE step.
//!
//! The contact force is thus evaluated at the configuration at the start
//! of the step, as in symplectic Euler: a finger of apparent mass `m` on an
//! elastic contact of stiffness `k` is stable while `ω_c h < 2`,
//! `ω_c = sqrt(k/m)` (tested: 2·10⁴ N/m on a 50 g finger at h = 1 ms,
//! `ω_c h = 0.63`, settles to < 1 µm peak to peak), and flies off beyond
//! (10⁶ N/m: `ω_c h = 4.5`). The remedy is the stiffness estimate:
//! projected on each joint, `k_q = Σ_L J_Lᵀ K_L J_L` (`J_L` the velocity
//! of link L's origin per unit joint rate), it becomes a rapier joint
//! spring of stiffness `k_q` whose rest is the joint's value at the start
//! of the step. rapier integrates joint springs implicitly, so the step
//! sees `f(q_{n+1}) ≈ f_n − k_q (q_{n+1} − q_n)`: a linearly implicit
//! coupling, stable for any `k` (tested for 10⁶ N/m at 1 ms: settles to
//! < 0.1 µm peak to peak where the plain scheme diverges).
//!
//! # Kinematic mode
//! [`SimMode::Kinematic`]: ideal position control, no rapier. Each joint's
//! set-point follows the same profile to its target and the joint is
//! there; links are posed by forward kinematics on the base pose;
//! velocities are finite differences over the step. Efforts are the
//! generalized forces the joints must supply to hold the external wrenches
//! and the links' weights, `τ_j = −Σ_{L below j} J_Lᵀ w_L` (mimic loads
//! added to the leader times the gear ratio, mimic efforts 0), not limited.

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude as rp;

use super::error::HandError;
use super::model::{HandModel, JointKind};

/// A force (N) and a torque (N m) about a link's origin, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

/// Dynamics (rapier multibody) or ideal position control.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SimMode {
    #[default]
    Dynamic,
    Kinematic,
}

/// Options of a [`HandSim`] (units in the field docs).
#[derive(Debug, Clone, PartialEq)]
pub struct HandSimOptions {
    /// Dynamics or ideal position control. Default `Dynamic`.
    pub mode: SimMode,
    /// Gravity (m/s², world frame). Default `[0, 0, −9.81]` (REP 103, z up).
    pub gravity: Vector3<f64>,
    /// Servo bandwidth (Hz), > 0. Default 25 Hz.
    pub servo_bandwidth: f64,
    /// Servo damping ratio, > 0. Default 1 (critical).
    pub servo_damping_ratio: f64,
    /// Viscous damping of each joint's transmission (gearbox, lead screw)
    /// as a damping ratio at the servo bandwidth: `b = 2 ζ_d m ω`
    /// (N s/m or N m s/rad, `m` the dof's apparent inertia), added to the
    /// URDF `<dynamics damping>` and integrated implicitly by rapier. It
    /// keeps dissipating when the servo saturates (a stalled finger on an
    /// elastic contact would otherwise ring undamped); it is not part of
    /// the reported effort and does nothing at rest. ≥ 0; default 0.1.
    pub drive_damping_ratio: f64,
    /// Mass (kg) given to links without `<inertial>` or with mass 0, > 0.
    /// Default 1e-3 kg (with the inertia of a 1 cm sphere of that mass).
    pub min_link_mass: f64,
    /// Initial joint values (index = joint index); `None` = 0 clamped to
    /// the limits. Default `None`.
    pub initial_positions: Option<Vec<f64>>,
    /// Initial base pose `X_WB` (the root link in the world). Default identity.
    pub initial_base_pose: Isometry3<f64>,
}

impl Default for HandSimOptions {
    fn default() -> Self {
        HandSimOptions {
            mode: SimMode::Dynamic,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            servo_bandwidth: 25.0,
            servo_damping_ratio: 1.0,
            drive_damping_ratio: 0.1,
            min_link_mass: 1e-3,
            initial_positions: None,
            initial_base_pose: Isometry3::identity(),
        }
    }
}

impl HandSimOptions {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), HandError> {
        let bad = |what: String| Err(HandError::BadInput { what });
        if !(self.servo_bandwidth.is_finite() && self.servo_bandwidth > 0.0) {
            return bad(format!(
                "servo_bandwidth = {} Hz: expected > 0",
                self.servo_bandwidth
            ));
        }
        if !(self.servo_damping_ratio.is_finite() && self.servo_damping_ratio > 0.0) {
            return bad(format!(
                "servo_damping_ratio = {}: expected > 0",
                self.servo_damping_ratio
            ));
        }
        if !(self.drive_damping_ratio.is_finite() && self.drive_damping_ratio >= 0.0) {
            return bad(format!(
                "drive_damping_ratio = {}: expected ≥ 0",
                self.drive_damping_ratio
            ));
        }
        if !(self.min_link_mass.is_finite() && self.min_link_mass > 0.0) {
            return bad(format!(
                "min_link_mass = {} kg: expected > 0",
                self.min_link_mass
            ));
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return bad("gravity: expected finite m/s²".into());
        }
        Ok(())
    }
}

/// What drives one step. Vectors indexed by joint or link index; empty
/// vectors mean "none given".
#[derive(Debug, Clone, Default)]
pub struct HandInputs {
    /// Position targets (m or rad) per joint; `None` keeps the last target
    /// (initially the initial position). Ignored for fixed and mimic joints.
    pub targets: Vec<Option<f64>>,
    /// Effort limits (N or N m) per joint; `None` = the URDF effort.
    pub max_effort: Vec<Option<f64>>,
    /// Base pose `X_WB` at the end of this step; `None` = stay.
    pub base_pose: Option<Isometry3<f64>>,
    /// Wrench the object exerts on each link (world frame, about the link
    /// origin) during this step.
    pub external_wrenches: Vec<Wrench>,
    /// Contact stiffness `K_L = −∂f_L/∂p_L` (N/m, world frame) of each link,
    /// for the implicit coupling (module docs); `None` = 0.
    pub contact_stiffness: Vec<Option<Matrix3<f64>>>,
}

/// The hand after a step.
#[derive(Debug, Clone)]
pub struct HandState {
    /// Time (s) since the start.
    pub t: f64,
    /// Joint values (m or rad), index = joint index (fixed joints 0).
    pub joint_positions: Vec<f64>,
    /// Joint rates (m/s or rad/s).
    pub joint_velocities: Vec<f64>,
    /// Servo efforts (N or N m); 0 for fixed and mimic joints.
    pub joint_efforts: Vec<f64>,
    /// Link poses `X_WL`, index = link index.
    pub link_poses: Vec<Isometry3<f64>>,
    /// Velocity of each link's origin (m/s, world).
    pub link_linear_velocities: Vec<Vector3<f64>>,
    /// Angular velocity of each link (rad/s, world).
    pub link_angular_velocities: Vec<Vector3<f64>>,
}

/// Interpolates the base from `from` to `to` over `[start, start + duration]`
/// (linear translation, slerp rotation, smoothstep timing so the base starts
/// and stops at rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseMotion {
    pub from: Isometry3<f64>,
    pub to: Isometry3<f64>,
    /// Start time (s).
    pub start: f64,
    /// Duration (s), ≥ 0.
    pub duration: f64,
}

impl BaseMotion {
    /// The pose at time `t`.
    pub fn pose_at(&self, t: f64) -> Isometry3<f64> {
        let s = if self.duration <= 0.0 {
            if t >= self.start {
                1.0
            } else {
                0.0
            }
        } else {
            ((t - self.start) / self.duration).clamp(0.0, 1.0)
        };
        let s = s * s * (3.0 - 2.0 * s);
        self.from.lerp_slerp(&self.to, s)
    }
}

/// Joint servo state.
#[derive(Debug, Clone)]
struct Servo {
    target: f64,
    setpoint: f64,
    setpoint_rate: f64,
    setpoint_accel: f64,
    /// The set-point and its rate at the start of the step (time t).
    setpoint_start: f64,
    rate_start: f64,
    integral: f64,
    inertia: f64,
}

fn to_pose(x: &Isometry3<f64>) -> rp::Pose {
    let t = x.translation.vector;
    let q = x.rotation.coords;
    rp::Pose::from_parts(
        rp::Vector::new(t.x, t.y, t.z),
        rp::Rotation::from_xyzw(q[0], q[1], q[2], q[3]).normalize(),
    )
}

fn from_pose(p: &rp::Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(p.translation.x, p.translation.y, p.translation.z),
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

fn v3(v: rp::Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn rv(v: &Vector3<f64>) -> rp::Vector {
    rp::Vector::new(v.x, v.y, v.z)
}

/// Rotation taking the x axis to `axis` (the rapier joint frame's x is the
/// URDF axis).
fn x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = −x
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// The base's motion over one step: pose at its start, twist over it
/// (finite differences of the scripted poses, world frame) and the change
/// of the twist from the previous step over `h` (the acceleration).
struct BaseKinematics {
    x_prev: Isometry3<f64>,
    v: Vector3<f64>,
    omega: Vector3<f64>,
    a: Vector3<f64>,
    alpha: Vector3<f64>,
}

/// The rapier side of a dynamic hand.
struct Rapier {
    world: rp::PhysicsWorld,
    bodies: Vec<rp::RigidBodyHandle>,
    /// Multibody joint handle per joint.
    joints: Vec<Option<rp::MultibodyJointHandle>>,
    /// Mass (kg), centre of mass (link frame, m), inertia about it (link
    /// axes, kg m²) per link.
    mass_props: Vec<(f64, Vector3<f64>, Matrix3<f64>)>,
}

/// A simulated hand (see the module docs).
pub struct HandSim {
    model: HandModel,
    options: HandSimOptions,
    t: f64,
    servos: Vec<Option<Servo>>,
    base_pose: Isometry3<f64>,
    /// Base velocity (m/s) and angular velocity (rad/s) over the last step.
    base_twist: (Vector3<f64>, Vector3<f64>),
    rapier: Option<Rapier>,
    /// Kinematic mode: the joint values and the last state.
    q: Vec<f64>,
    state: HandState,
}

impl std::fmt::Debug for HandSim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HandSim")
            .field("hand", &self.model.name)
            .field("mode", &self.options.mode)
            .field("t", &self.t)
            .finish()
    }
}

impl HandSim {
    /// Builds the simulation of `model`.
    pub fn new(model: HandModel, options: HandSimOptions) -> Result<Self, HandError> {
        options.validate()?;
        let nj = model.joints.len();
        let mut q = vec![0.0; nj];
        if let Some(init) = &options.initial_positions {
            if init.len() != nj {
                return Err(HandError::BadInput {
                    what: format!(
                        "initial_positions has {} values; hand `{}` has {nj} joints",
                        init.len(),
                        model.name
                    ),
                });
            }
            q.clone_from(init);
        }
        for (i, j) in model.joints.iter().enumerate() {
            q[i] = if j.kind == JointKind::Fixed {
                0.0
            } else {
                j.clamp(q[i])
            };
        }
        model.apply_mimics(&mut q);
        let servos = model
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                (j.kind != JointKind::Fixed && j.mimic.is_none()).then_some(Servo {
                    target: q[i],
                    setpoint: q[i],
                    setpoint_rate: 0.0,
                    setpoint_accel: 0.0,
                    setpoint_start: q[i],
                    rate_start: 0.0,
                    integral: 0.0,
                    inertia: 0.0,
                })
            })
            .collect();
        let base_pose = options.initial_base_pose;
        let x_rl = model.forward_kinematics(&q);
        let link_poses: Vec<_> = x_rl.iter().map(|x| base_pose * x).collect();
        let nl = model.links.len();
        let state = HandState {
            t: 0.0,
            joint_positions: q.clone(),
            joint_velocities: vec![0.0; nj],
            joint_efforts: vec![0.0; nj],
            link_poses,
            link_linear_velocities: vec![Vector3::zeros(); nl],
            link_angular_velocities: vec![Vector3::zeros(); nl],
        };
        let mut sim = HandSim {
            model,
            options,
            t: 0.0,
            servos,
            base_pose,
            base_twist: (Vector3::zeros(), Vector3::zeros()),
            rapier: None,
            q,
            state,
        };
        if sim.options.mode == SimMode::Dynamic {
            sim.build_rapier();
        }
        Ok(sim)
    }

    /// The hand model.
    pub fn model(&self) -> &HandModel {
        &self.model
    }

    /// The state after the last step (or the initial state).
    pub fn state(&self) -> &HandState {
        &self.state
    }

    /// Servo target per joint (m or rad, clamped to the limits); `None` for
    /// fixed and mimic joints.
    pub fn joint_targets(&self) -> Vec<Option<f64>> {
        self.servos
            .iter()
            .map(|s| s.as_ref().map(|s| s.target))
            .collect()
    }

    /// Servo set-point per joint (m or rad): where the profile towards the
    /// target has got to; `None` for fixed and mimic joints.
    pub fn joint_setpoints(&self) -> Vec<Option<f64>> {
        self.servos
            .iter()
            .map(|s| s.as_ref().map(|s| s.setpoint))
            .collect()
    }

    /// Inputs that hold everything (targets kept, no wrenches).
    pub fn hold(&self) -> HandInputs {
        HandInputs::default()
    }

    /// Inputs with a target for the named joints (others kept).
    pub fn targets_by_name(&self, targets: &[(&str, f64)]) -> Result<HandInputs, HandError> {
        let mut t = vec![None; self.model.joints.len()];
        for (name, v) in targets {
            let i = self
                .model
                .joint_index(name)
                .ok_or_else(|| HandError::UnknownJoint {
                    hand: self.model.name.clone(),
                    joint: (*name).into(),
                    known: self
                        .model
                        .actuated_joints()
                        .map(|i| self.model.joints[i].name.clone())
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
            t[i] = Some(*v);
        }
        Ok(HandInputs {
            targets: t,
            ..Default::default()
        })
    }

    fn build_rapier(&mut self) {
        let model = &self.model;
        let mut world = rp::PhysicsWorld::new();
        world.gravity = rv(&self.options.gravity);
        // One semi-implicit Euler step per call (module docs, "Integration").
        world.integration_parameters.num_solver_iterations = 1;
        world.integration_parameters.num_internal_pgs_iterations = 4;
        let x_rl = model.forward_kinematics(&vec![0.0; model.joints.len()]);
        let mut bodies = Vec::with_capacity(model.links.len());
        for li in 0..model.links.len() {
            let x_wl = self.base_pose * x_rl[li];
            // The root is a *fixed* body moved by `set_position` each step.
            // A kinematic root is integrated twice per step by rapier 0.36
            // (its multibody is listed once for the kinematic root and once
            // for link 1 when the root is in the active island: the joints
            // then move by 2 v h per step); with either, rapier sets the
            // root's velocity to zero, so the base's motion enters the
            // dynamics only through the inertial forces added in
            // `step_dynamic`.
            let builder = if li == model.root {
                rp::RigidBodyBuilder::fixed()
            } else {
                rp::RigidBodyBuilder::dynamic()
            };
            let (mass, com, inertia) = self.link_mass_properties(li);
            let mi = rp::Matrix::from_cols(
                rv(&inertia.column(0).into_owned()),
                rv(&inertia.column(1).into_owned()),
                rv(&inertia.column(2).into_owned()),
            );
            let mprops = rp::MassProperties::with_inertia_matrix(rv(&com), mass, mi);
            let body = builder
                .pose(to_pose(&x_wl))
                .additional_mass_properties(mprops)
                .can_sleep(false)
                .build();
            bodies.push(world.insert_body(body));
        }
        let mut joints = vec![None; model.joints.len()];
        for &ji in &model.topological_order {
            let j = &model.joints[ji];
            let r_axis = x_to(&j.axis);
            let frame1 = j.x_pj * Isometry3::from_parts(Translation3::identity(), r_axis);
            let frame2 = Isometry3::from_parts(Translation3::identity(), r_axis);
            let locked = match j.kind {
                JointKind::Fixed => rp::JointAxesMask::LOCKED_FIXED_AXES,
                JointKind::Revolute | JointKind::Continuous => {
                    rp::JointAxesMask::LOCKED_REVOLUTE_AXES
                }
                JointKind::Prismatic => rp::JointAxesMask::LOCKED_PRISMATIC_AXES,
            };
            let mut b = rp::GenericJointBuilder::new(locked)
                .local_frame1(to_pose(&frame1))
                .local_frame2(to_pose(&frame2));
            if let (Some(l), None) = (j.limits, j.mimic) {
                if l.lower.is_finite() && l.upper.is_finite() && j.kind != JointKind::Continuous {
                    let axis = if j.kind == JointKind::Prismatic {
                        rp::JointAxis::LinX
                    } else {
                        rp::JointAxis::AngX
                    };
                    b = b.limits(axis, [l.lower, l.upper]);
                }
            }
            // Parent before child (topological order): the parent is already
            // in the multibody, the child is appended to it.
            joints[ji] = world.insert_multibody_joint(bodies[j.parent], bodies[j.child], b.build());
        }
        let mass_props = (0..model.links.len())
            .map(|li| self.link_mass_properties(li))
            .collect();
        let mut rapier = Rapier {
            world,
            bodies,
            joints,
            mass_props,
        };
        // Initial joint values, damping, mimic couplings, servo inertias.
        let dof_axis = |k: JointKind| if k == JointKind::Prismatic { 0 } else { 3 };
        let zeta_d = self.options.drive_damping_ratio;
        let omega_servo = 2.0 * std::f64::consts::PI * self.options.servo_bandwidth;
        let w = &mut rapier.world;
        let mb_index = model
            .joints
            .first()
            .and_then(|j| w.multibody_joints.rigid_body_link(rapier.bodies[j.child]))
            .map(|l| l.multibody);
        if let Some(mbi) = mb_index {
            let ids: Vec<Option<usize>> = rapier
                .joints
                .iter()
                .map(|h| h.and_then(|h| w.multibody_joints.get(h).map(|(_, id)| id)))
                .collect();
            let mb = w
                .multibody_joints
                .get_multibody_mut(mbi)
                .expect("multibody exists");
            // Resolve the root first: a fresh multibody has a 6-dof free
            // root; reading the fixed root body makes it a 0-dof fixed one
            // at the body's pose, and the assembly ids final.
            mb.forward_kinematics(&w.bodies, true);
            for (ji, j) in model.joints.iter().enumerate() {
                if j.kind == JointKind::Fixed || self.q[ji] == 0.0 {
                    continue;
                }
                if let Some(link) = ids[ji].and_then(|id| mb.link_mut(id)) {
                    link.joint.apply_displacement(&[self.q[ji]]);
                }
            }
            // rapier gives every free angular dof a damping of
            // 0.1 N m s/rad by default (a time constant of 1e-4 s on a 1e-5
            // kg m² phalanx): use the URDF `<dynamics damping>` instead.
            for (ji, j) in model.joints.iter().enumerate() {
                if j.kind == JointKind::Fixed {
                    continue;
                }
                if let Some(a) = ids[ji].and_then(|id| mb.link(id)).map(|l| l.assembly_id()) {
                    mb.damping_mut()[a] = j.damping.max(0.0);
                }
            }
            for (ji, j) in model.joints.iter().enumerate() {
                let Some(m) = j.mimic else { continue };
                if let (Some(id2), Some(id1)) = (ids[ji], ids[m.leader]) {
                    mb.add_dof_coupling(rp::MultibodyDofCoupling {
                        link1: id1,
                        dof1: 0,
                        axis1: dof_axis(model.joints[m.leader].kind),
                        link2: id2,
                        dof2: 0,
                        axis2: dof_axis(j.kind),
                        coeff: m.multiplier,
                        offset: m.offset,
                    });
                }
            }
            mb.forward_kinematics(&w.bodies, true);
            mb.update_rigid_bodies(&mut w.bodies, true);
            // A zero-length step applies the user changes: the bodies' mass
            // properties (zero until then, and rapier's mass matrix would
            // read 1 on every dof) and the link poses.
            w.integration_parameters.dt = 0.0;
            w.step();
            let mb = w
                .multibody_joints
                .get_multibody_mut(mbi)
                .expect("multibody exists");
            let inv = mb.dof_inverse_inertia(&w.bodies);
            for (ji, j) in model.joints.iter().enumerate() {
                if j.kind == JointKind::Fixed {
                    continue;
                }
                let Some(link) = ids[ji].and_then(|id| mb.link(id)) else {
                    continue;
                };
                let k = link.assembly_id();
                let m = if k < inv.len() && inv[k] > 0.0 {
                    1.0 / inv[k]
                } else {
                    0.0
                };
                let (root, gain) = model.mimic_root(ji);
                if let Some(s) = self.servos[root].as_mut() {
                    s.inertia += gain * gain * m;
                }
                // Transmission damping (module docs, "The servos").
                mb.damping_mut()[k] = j.damping.max(0.0) + 2.0 * zeta_d * m * omega_servo;
            }
        }
        self.rapier = Some(rapier);
    }

    /// Mass (kg), centre of mass in the link frame (m) and inertia about
    /// it in link axes (kg m²) of link `li`, as given to rapier.
    fn link_mass_properties(&self, li: usize) -> (f64, Vector3<f64>, Matrix3<f64>) {
        match &self.model.links[li].inertial {
            Some(i) if i.mass > 0.0 => {
                let r = i.x_li.rotation.to_rotation_matrix();
                let inertia_l = r.matrix() * i.inertia * r.matrix().transpose();
                (i.mass, i.x_li.translation.vector, inertia_l)
            }
            _ => {
                let m = self.options.min_link_mass;
                (m, Vector3::zeros(), Matrix3::identity() * (0.4 * m * 1e-4))
            }
        }
    }

    /// Advances the hand by `h` seconds (see the module docs for the
    /// staggering with the FE object) and returns the new state. Every
    /// input is checked before any is applied: on an error (a non-finite
    /// target, effort limit, wrench, stiffness or base pose, a negative
    /// effort limit, a vector of the wrong length) nothing changes, not even
    /// the targets of the joints before the bad one.
    pub fn step(&mut self, h: f64, inputs: &HandInputs) -> Result<&HandState, HandError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(HandError::BadInput {
                what: format!("step h = {h} s: expected > 0"),
            });
        }
        let nj = self.model.joints.len();
        let nl = self.model.links.len();
        for (what, len, n) in [
            ("targets", inputs.targets.len(), nj),
            ("max_effort", inputs.max_effort.len(), nj),
            ("external_wrenches", inputs.external_wrenches.len(), nl),
            ("contact_stiffness", inputs.contact_stiffness.len(), nl),
        ] {
            if len != 0 && len != n {
                return Err(HandError::BadInput {
                    what: format!("HandInputs::{what} has {len} entries; expected 0 or {n}"),
                });
            }
        }
        // Validate every input before anything is applied: a rejected step
        // leaves targets, set-points, the base pose and the bodies untouched.
        for (ji, t) in inputs.targets.iter().enumerate() {
            if let Some(t) = t {
                if self.servos[ji].is_some() && !t.is_finite() {
                    return Err(HandError::BadInput {
                        what: format!(
                            "target of joint `{}` is not finite",
                            self.model.joints[ji].name
                        ),
                    });
                }
            }
        }
        for (ji, e) in inputs.max_effort.iter().enumerate() {
            if let Some(e) = e {
                if !(*e >= 0.0 && e.is_finite()) {
                    return Err(HandError::BadInput {
                        what: format!(
                            "max_effort of joint `{}` = {e}: expected a finite value >= 0",
                            self.model.joints[ji].name
                        ),
                    });
                }
            }
        }
        for (li, w) in inputs.external_wrenches.iter().enumerate() {
            if !(w.force.iter().chain(w.torque.iter()).all(|x| x.is_finite())) {
                return Err(HandError::BadInput {
                    what: format!(
                        "external wrench on link `{}` is not finite",
                        self.model.links[li].name
                    ),
                });
            }
        }
        for (li, k) in inputs.contact_stiffness.iter().enumerate() {
            if let Some(k) = k {
                if !k.iter().all(|x| x.is_finite()) {
                    return Err(HandError::BadInput {
                        what: format!(
                            "contact stiffness of link `{}` is not finite",
                            self.model.links[li].name
                        ),
                    });
                }
            }
        }
        if let Some(b) = inputs.base_pose {
            if !(b.translation.vector.iter().all(|x| x.is_finite())
                && b.rotation.coords.iter().all(|x| x.is_finite()))
            {
                return Err(HandError::BadInput {
                    what: "base pose is not finite".into(),
                });
            }
        }
        // Targets and set-points (velocity and acceleration limited).
        let omega_servo = 2.0 * std::f64::consts::PI * self.options.servo_bandwidth;
        let dynamic = self.options.mode == SimMode::Dynamic;
        for ji in 0..nj {
            let Some(s) = self.servos[ji].as_mut() else {
                continue;
            };
            let j = &self.model.joints[ji];
            if let Some(Some(t)) = inputs.targets.get(ji) {
                let target = j.clamp(*t);
                // A stalled servo's set-point runs ahead of the joint (into
                // the object). A new target on the other side of the joint
                // restarts the profile from the measured position and rate,
                // with a fresh integral: the servo then moves towards the new
                // target at once instead of first pushing the old way (with
                // the new command's effort limit) until its set-point has
                // come back to the joint, as a ros2_control trajectory
                // controller starts a new goal from the current state.
                let q = self.state.joint_positions[ji];
                if dynamic && (s.setpoint - q) * (target - q) < 0.0 {
                    s.setpoint = q;
                    s.setpoint_rate = self.state.joint_velocities[ji];
                    s.integral = 0.0;
                }
                s.target = target;
            }
            let vmax = j
                .limits
                .map(|l| l.velocity)
                .filter(|v| *v > 0.0)
                .unwrap_or(f64::INFINITY);
            // Trapezoidal profile: rate ≤ vmax, acceleration ≤ vmax ω (full
            // speed within 1/ω of the servo), braking to land on the target.
            let amax = vmax * omega_servo;
            let d = s.target - s.setpoint;
            let v_des = d.signum() * vmax.min((2.0 * amax * d.abs()).sqrt());
            let rate = v_des.clamp(s.setpoint_rate - amax * h, s.setpoint_rate + amax * h);
            let mut step = rate * h;
            if step.abs() >= d.abs() || !step.is_finite() {
                step = d;
            }
            s.setpoint_start = s.setpoint;
            s.rate_start = s.setpoint_rate;
            s.setpoint += step;
            s.setpoint_accel = (step / h - s.setpoint_rate) / h;
            s.setpoint_rate = step / h;
        }
        let base_prev = self.base_pose;
        if let Some(b) = inputs.base_pose {
            self.base_pose = b;
        }
        // Base twist over this step (backward difference) and its change.
        let v_b = (self.base_pose.translation.vector - base_prev.translation.vector) / h;
        let w_b = (self.base_pose.rotation * base_prev.rotation.inverse()).scaled_axis() / h;
        let (v_prev, w_prev) = self.base_twist;
        let base = BaseKinematics {
            x_prev: base_prev,
            v: v_b,
            omega: w_b,
            a: (v_b - v_prev) / h,
            alpha: (w_b - w_prev) / h,
        };
        self.base_twist = (v_b, w_b);
        match self.options.mode {
            SimMode::Kinematic => self.step_kinematic(h, inputs),
            SimMode::Dynamic => self.step_dynamic(h, inputs, &base),
        }
        self.t += h;
        self.state.t = self.t;
        Ok(&self.state)
    }

    fn effort_limit(&self, ji: usize, inputs: &HandInputs) -> f64 {
        inputs
            .max_effort
            .get(ji)
            .copied()
            .flatten()
            .or(self.model.joints[ji].limits.map(|l| l.effort))
            .unwrap_or(f64::INFINITY)
            .max(0.0)
    }

    /// Generalized force on joint `ji` of wrenches `w` (about link origins)
    /// on the links below it, at link poses `x_wl`: `Σ J_Lᵀ w_L`.
    fn generalized_force(&self, ji: usize, x_wl: &[Isometry3<f64>], w: &[Wrench]) -> f64 {
        let j = &self.model.joints[ji];
        let x_wj = x_wl[j.parent] * j.x_pj;
        let a = x_wj.rotation * j.axis.into_inner();
        let p_j = x_wj.translation.vector;
        self.model
            .subtree_links(ji)
            .into_iter()
            .map(|l| match j.kind {
                JointKind::Prismatic => a.dot(&w[l].force),
                JointKind::Revolute | JointKind::Continuous => {
                    let r = x_wl[l].translation.vector - p_j;
                    a.dot(&(w[l].torque + r.cross(&w[l].force)))
                }
                JointKind::Fixed => 0.0,
            })
            .sum()
    }

    fn step_kinematic(&mut self, h: f64, inputs: &HandInputs) {
        let nj = self.model.joints.len();
        let prev_q = self.q.clone();
        let prev_poses = self.state.link_poses.clone();
        for ji in 0..nj {
            if let Some(s) = &self.servos[ji] {
                self.q[ji] = s.setpoint;
            }
        }
        self.model.apply_mimics(&mut self.q);
        let x_rl = self.model.forward_kinematics(&self.q);
        let poses: Vec<Isometry3<f64>> = x_rl.iter().map(|x| self.base_pose * x).collect();
        // Loads: external wrenches plus weights.
        let mut w: Vec<Wrench> = if inputs.external_wrenches.is_empty() {
            vec![Wrench::default(); self.model.links.len()]
        } else {
            inputs.external_wrenches.clone()
        };
        for (li, link) in self.model.links.iter().enumerate() {
            if let Some(i) = &link.inertial {
                let f = self.options.gravity * i.mass;
                let r = poses[li].rotation * i.x_li.translation.vector;
                w[li].force += f;
                w[li].torque += r.cross(&f);
            }
        }
        let mut efforts = vec![0.0; nj];
        for ji in 0..nj {
            if self.model.joints[ji].kind == JointKind::Fixed {
                continue;
            }
            let (root, gain) = self.model.mimic_root(ji);
            efforts[root] -= gain * self.generalized_force(ji, &poses, &w);
        }
        for ji in 0..nj {
            self.state.joint_velocities[ji] = (self.q[ji] - prev_q[ji]) / h;
        }
        for li in 0..poses.len() {
            let dp = poses[li].translation.vector - prev_poses[li].translation.vector;
            let dr = poses[li].rotation * prev_poses[li].rotation.inverse();
            self.state.link_linear_velocities[li] = dp / h;
            self.state.link_angular_velocities[li] = dr.scaled_axis() / h;
        }
        self.state.joint_positions.clone_from(&self.q);
        self.state.joint_efforts = efforts;
        self.state.link_poses = poses;
    }

    fn step_dynamic(&mut self, h: f64, inputs: &HandInputs, base: &BaseKinematics) {
        let omega_opt = 2.0 * std::f64::consts::PI * self.options.servo_bandwidth;
        let omega = omega_opt.min(0.5 / h);
        let zeta = self.options.servo_damping_ratio;
        // drive damping per unit apparent inertia (1/s)
        let b_drive = 2.0 * self.options.drive_damping_ratio * omega_opt;
        let nj = self.model.joints.len();
        let nl = self.model.links.len();
        let limits: Vec<f64> = (0..nj).map(|ji| self.effort_limit(ji, inputs)).collect();
        // The links at the start of the step, carried with the base to its
        // new pose (rapier reads the fixed root's pose when the step starts).
        let carry = self.base_pose * base.x_prev.inverse();
        let x_wl: Vec<Isometry3<f64>> = self.state.link_poses.iter().map(|x| carry * x).collect();
        let p_wb = self.base_pose.translation.vector;
        // Implicit contact stiffness projected on each joint (diagonal).
        let mut k_q = vec![0.0; nj];
        if !inputs.contact_stiffness.is_empty() {
            for (ji, kq) in k_q.iter_mut().enumerate() {
                let j = &self.model.joints[ji];
                if j.kind == JointKind::Fixed {
                    continue;
                }
                let x_wj = x_wl[j.parent] * j.x_pj;
                let a = x_wj.rotation * j.axis.into_inner();
                for l in self.model.subtree_links(ji) {
                    let Some(k) = inputs.contact_stiffness[l] else {
                        continue;
                    };
                    let jl = match j.kind {
                        JointKind::Prismatic => a,
                        _ => a.cross(&(x_wl[l].translation.vector - x_wj.translation.vector)),
                    };
                    *kq += (jl.transpose() * k * jl)[0].max(0.0);
                }
            }
        }
        let q_now = self.state.joint_positions.clone();
        let qd_now = self.state.joint_velocities.clone();
        let mut efforts = vec![0.0; nj];
        // Servo efforts.
        for ji in 0..nj {
            let Some(s) = self.servos[ji].as_mut() else {
                continue;
            };
            let m = s.inertia.max(1e-9);
            let kp = m * omega * omega;
            let kd = 2.0 * zeta * m * omega;
            let ki = kp * omega / 10.0;
            // errors at the start of the step; feed-forward of the change
            // of the set-point's rate over the step and of the drive damping
            let e = s.setpoint_start - q_now[ji];
            let ff = m * s.setpoint_accel + b_drive * m * s.setpoint_rate;
            let raw = kp * e + kd * (s.rate_start - qd_now[ji]) + ki * s.integral + ff;
            let lim = limits[ji];
            let tau = raw.clamp(-lim, lim);
            if raw.abs() < lim {
                s.integral += e * h;
            }
            efforts[ji] = tau;
        }
        let model = &self.model;
        let rapier = self.rapier.as_mut().expect("dynamic mode has rapier");
        let w = &mut rapier.world;
        w.integration_parameters.dt = h;
        w.gravity = rv(&self.options.gravity);
        for &b in &rapier.bodies {
            if let Some(rb) = w.bodies.get_mut(b) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        for ji in 0..nj {
            let tau = efforts[ji];
            if tau == 0.0 {
                continue;
            }
            let j = &model.joints[ji];
            let x_wj = x_wl[j.parent] * j.x_pj;
            let a = rv(&(x_wj.rotation * j.axis.into_inner()));
            let p = rv(&x_wj.translation.vector);
            let (bc, bp) = (rapier.bodies[j.child], rapier.bodies[j.parent]);
            match j.kind {
                JointKind::Prismatic => {
                    if let Some(rb) = w.bodies.get_mut(bc) {
                        rb.add_force_at_point(a * tau, p, true);
                    }
                    if let Some(rb) = w.bodies.get_mut(bp) {
                        rb.add_force_at_point(-a * tau, p, true);
                    }
                }
                _ => {
                    if let Some(rb) = w.bodies.get_mut(bc) {
                        rb.add_torque(a * tau, true);
                    }
                    if let Some(rb) = w.bodies.get_mut(bp) {
                        rb.add_torque(-a * tau, true);
                    }
                }
            }
        }
        // External wrenches (about link origins).
        for (li, wr) in inputs.external_wrenches.iter().enumerate() {
            if li == model.root {
                continue; // the base is scripted: its wrench goes nowhere
            }
            if let Some(rb) = w.bodies.get_mut(rapier.bodies[li]) {
                let p = rv(&x_wl[li].translation.vector);
                rb.add_force_at_point(rv(&wr.force), p, true);
                rb.add_torque(rv(&wr.torque), true);
            }
        }
        // Inertial forces of the base's motion (rapier integrates in the
        // base frame, which it takes for an inertial one).
        if base.a != Vector3::zeros()
            || base.alpha != Vector3::zeros()
            || base.omega != Vector3::zeros()
        {
            for li in 0..nl {
                if li == model.root {
                    continue;
                }
                let (m, com_l, i_l) = rapier.mass_props[li];
                let Some(rb) = w.bodies.get_mut(rapier.bodies[li]) else {
                    continue;
                };
                let c = x_wl[li] * Point3::from(com_l);
                let r = c.coords - p_wb;
                let v_rel = v3(rb.linvel());
                let f = -m
                    * (base.a
                        + base.alpha.cross(&r)
                        + base.omega.cross(&base.omega.cross(&r))
                        + 2.0 * base.omega.cross(&v_rel));
                let rot = x_wl[li].rotation.to_rotation_matrix();
                let i_w = rot.matrix() * i_l * rot.matrix().transpose();
                rb.add_force_at_point(rv(&f), rv(&c.coords), true);
                rb.add_torque(rv(&(-(i_w * base.alpha))), true);
            }
        }
        // Base.
        if let Some(rb) = w.bodies.get_mut(rapier.bodies[model.root]) {
            rb.set_position(to_pose(&self.base_pose), true);
        }
        // Joint springs for the implicit contact stiffness.
        for ji in 0..nj {
            let Some(hd) = rapier.joints[ji] else {
                continue;
            };
            let j = &model.joints[ji];
            if j.kind == JointKind::Fixed {
                continue;
            }
            let axis = if j.kind == JointKind::Prismatic { 0 } else { 3 };
            if let Some((mb, id)) = w.multibody_joints.get_mut(hd) {
                if let Some(link) = mb.link_mut(id) {
                    link.joint.set_spring(axis, k_q[ji], q_now[ji]);
                }
            }
        }
        w.step();
        // Read back.
        let mut q = vec![0.0; nj];
        let mut qd = vec![0.0; nj];
        for ji in 0..nj {
            let Some(hd) = rapier.joints[ji] else {
                continue;
            };
            let j = &model.joints[ji];
            if j.kind == JointKind::Fixed {
                continue;
            }
            if let Some((mb, id)) = w.multibody_joints.get(hd) {
                if let Some(link) = mb.link(id) {
                    let axis = if j.kind == JointKind::Prismatic { 0 } else { 3 };
                    q[ji] = link.joint().coords()[axis];
                    qd[ji] = mb.joint_velocity(link).get(0).copied().unwrap_or(0.0);
                }
            }
        }
        let mut poses = Vec::with_capacity(nl);
        let mut lin = Vec::with_capacity(nl);
        let mut ang = Vec::with_capacity(nl);
        for li in 0..nl {
            let rb = &w.bodies[rapier.bodies[li]];
            let x = if li == model.root {
                self.base_pose
            } else {
                from_pose(rb.position())
            };
            let p = x.translation.vector;
            let (v_rel, w_rel) = if li == model.root {
                (Vector3::zeros(), Vector3::zeros())
            } else {
                (v3(rb.velocity_at_point(rv(&p))), v3(rb.angvel()))
            };
            lin.push(v_rel + base.v + base.omega.cross(&(p - p_wb)));
            ang.push(w_rel + base.omega);
            poses.push(x);
        }
        self.q.clone_from(&q);
        self.state.joint_positions = q;
        self.state.joint_velocities = qd;
        self.state.joint_efforts = efforts;
        self.state.link_poses = poses;
        self.state.link_linear_velocities = lin;
        self.state.link_angular_velocities = ang;
    }
}

/// World point of a link-frame point.
pub fn link_point(x_wl: &Isometry3<f64>, p_l: &Point3<f64>) -> Point3<f64> {
    x_wl * p_l
}
