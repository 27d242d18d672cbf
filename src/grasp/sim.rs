//! [`GraspSim`]: a hand ([`HandSim`]) and a free FE object on a table
//! ([`World`]) stepped together.
//!
//! # Staggering
//! One coupled step `t_n → t_{n+1} = t_n + h` (Gauss–Seidel, hand first):
//!
//! 1. the hand is stepped `t_n → t_{n+1}` with its targets, effort limits
//!    and base pose, under the contact wrenches `w_L(t_n)` the object
//!    exerted at the end of the previous step
//!    ([`HandInputs::external_wrenches`]) and the contact stiffness
//!    estimate `K_L` ([`HandInputs::contact_stiffness`], below);
//! 2. the finger instruments take the link poses `X_WL(t_{n+1})` it
//!    reached (with their velocities) as [`StepInputs::poses`], and the
//!    world is stepped `t_n → t_{n+1}`: onsets, losses and contact forces
//!    at `t_{n+1}`, exact (the constraint rows hold at the step end);
//! 3. the forces on the instruments become `w_L(t_{n+1})` for the next
//!    hand step.
//!
//! The object sees exact finger positions; the hand sees the force one
//! step late. In kinematic mode the lag only delays the reported joint
//! efforts by one step. In dynamic mode a finger of mass `m` on a contact
//! of stiffness `k` is stable while `h sqrt(k/m)` is small; the stiffness
//! estimate makes rapier treat the contact implicitly (see
//! [`crate::hand::sim`]). `K_L` is the secant of the link's normal force
//! against its normal travel over the last step, `k = −ΔF·n̂ / Δp·n̂`
//! (n̂ the force direction), kept when the travel is below 1 µm, clamped to
//! `[0, 10⁶] N/m` and passed as `k n̂ n̂ᵀ`.
//!
//! The object: a free FE body (no fixed bottom) under gravity −z, resting
//! on the table (a static instrument) and held by its contacts; contacts
//! stick unless a Coulomb law is given per pair (μ in the scene).

use super::error::GraspError;
use super::fingers::{
    instrument_2d, instrument_3d, pose_2d, pose_3d, world_wrench_2d, world_wrench_3d, FingerShape,
};
use super::scene::{GraspScene, ObjectModel};
use super::surface::boundary_facets;
use crate::contact::instrument::{Instrument, InstrumentPath, InstrumentShape, ShapeSpec};
use crate::contact::instrument3d::{
    Instrument3, InstrumentPath3, InstrumentShape3, ShapeSpec3, Waypoint3,
};
use crate::contact::law::ContactLaw;
use crate::hand::{HandInputs, HandModel, HandSim, HandSimOptions, JointKind, SlicePlane, Wrench};
use crate::world::{ContactSettings, StepInputs, World};
use nalgebra::{Isometry3, Matrix3, Point2, Vector3};

/// The object's world in its dimension.
enum ObjectWorld {
    Planar {
        world: Box<World<2>>,
        plane: SlicePlane,
        triangles: Vec<[u32; 3]>,
    },
    Solid {
        world: Box<World<3>>,
        triangles: Vec<[u32; 3]>,
    },
}

/// What the last world step found.
#[derive(Debug, Clone, Default)]
struct Contacts {
    /// Per model link: force on the object (world) and moment about the
    /// world origin, summed over its instruments.
    link_force: Vec<Vector3<f64>>,
    link_moment: Vec<Vector3<f64>>,
    link_contacts: Vec<usize>,
    /// Table on the object.
    table_force: Vector3<f64>,
    table_moment: Vector3<f64>,
    table_contacts: usize,
}

impl Contacts {
    /// Adds the world wrench (force on the object, moment about the world
    /// origin) of world instrument `i`: to its link for a finger shape
    /// (`i < shapes.len()`), to the table otherwise.
    fn add(
        &mut self,
        shapes: &[FingerShape],
        i: usize,
        f: Vector3<f64>,
        m: Vector3<f64>,
        contacts: usize,
    ) {
        match shapes.get(i) {
            Some(shape) => {
                let l = shape.link;
                self.link_force[l] += f;
                self.link_moment[l] += m;
                self.link_contacts[l] += contacts;
            }
            None => {
                self.table_force += f;
                self.table_moment += m;
                self.table_contacts += contacts;
            }
        }
    }
}

/// The coupled simulation (module docs).
pub struct GraspSim {
    scene: GraspScene,
    hand: HandSim,
    object: ObjectWorld,
    shapes: Vec<FingerShape>,
    joint_names: Vec<String>,
    /// Model joint index per exposed joint.
    joint_ids: Vec<usize>,
    contact_links: Vec<String>,
    contact_link_ids: Vec<usize>,
    /// Pending targets (model joint index).
    pending_targets: Vec<Option<f64>>,
    targets: Vec<f64>,
    max_effort: Vec<Option<f64>>,
    pending_base: Option<Isometry3<f64>>,
    contacts: Contacts,
    stiffness: Vec<Option<Matrix3<f64>>>,
    last_normal: Vec<Option<(f64, f64)>>,
    steps: usize,
    /// Wall time of the object's `World::step` calls (s): all of them, and
    /// those without a contact onset or loss (count, total).
    world_time: WorldStepTime,
}

/// Wall time spent in the object's `World::step` (for benchmarks).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WorldStepTime {
    /// Steps and their total wall time (s).
    pub steps: usize,
    pub total: f64,
    /// Steps without a contact onset or loss, and their total (s).
    pub quiet_steps: usize,
    pub quiet_total: f64,
}

impl WorldStepTime {
    fn add(&mut self, seconds: f64, quiet: bool) {
        self.steps += 1;
        self.total += seconds;
        if quiet {
            self.quiet_steps += 1;
            self.quiet_total += seconds;
        }
    }

    /// Mean wall time (s) of a step without contact changes (NaN if none).
    pub fn quiet_mean(&self) -> f64 {
        self.quiet_total / self.quiet_steps as f64
    }
}

const _: () = {
    const fn assert_send<T: Send>() {}
    assert_send::<GraspSim>();
};

impl std::fmt::Debug for GraspSim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GraspSim")
            .field("hand", &self.scene.hand.name)
            .field("dimension", &self.scene.object.dimension())
            .field("t", &self.time())
            .finish()
    }
}

fn ferr<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> GraspError + '_ {
    move |e| GraspError::Object(format!("{what}: {e}"))
}

impl GraspSim {
    /// Builds the coupled simulation of a resolved scene.
    pub fn new(scene: &GraspScene) -> Result<Self, GraspError> {
        let model = &scene.hand;
        let options = HandSimOptions {
            mode: scene.mode,
            servo_bandwidth: scene.servo_bandwidth,
            initial_positions: Some(scene.initial_joints.clone()),
            initial_base_pose: scene.base_pose,
            ..Default::default()
        };
        let hand = HandSim::new(model.clone(), options).map_err(|source| GraspError::Hand {
            file: scene.hand_file.display().to_string(),
            source,
        })?;
        let x_wl = hand.state().link_poses.clone();
        let settings = ContactSettings::default();
        let mut shapes = Vec::new();
        let t = &scene.table;
        let object = match &scene.object {
            ObjectModel::Planar { model: fe, plane } => {
                let mut insts: Vec<Instrument> = Vec::new();
                for (li, l) in model.links.iter().enumerate() {
                    for k in 0..l.collisions.len() {
                        if let Some((i, s)) = instrument_2d(model, li, k, &x_wl[li], plane)? {
                            insts.push(i);
                            shapes.push(s);
                        }
                    }
                }
                let c = plane.to_plane(&nalgebra::Point3::new(
                    t.center_xy[0],
                    t.center_xy[1],
                    t.top,
                ));
                let spec = ShapeSpec {
                    shape: InstrumentShape::Box,
                    width: Some(t.size[0]),
                    height: Some(t.thickness),
                    radius: None,
                    length: None,
                    points: None,
                    segments: crate::contact::instrument::DEFAULT_SEGMENTS,
                };
                let path = InstrumentPath::fixed(c.x, t.top - 0.5 * t.thickness, 0.0);
                insts.push(
                    Instrument::new("table", spec, path, Some(false), false)
                        .map_err(ferr("table"))?,
                );
                let triangles = fe
                    .mesh
                    .element_iter()
                    .map(|e| [e[0] as u32, e[1] as u32, e[2] as u32])
                    .collect();
                ObjectWorld::Planar {
                    world: Box::new(World::new(fe.clone(), false, Vec::new(), insts, settings)),
                    plane: *plane,
                    triangles,
                }
            }
            ObjectModel::Solid { model: fe } => {
                let mut insts: Vec<Instrument3> = Vec::new();
                for (li, l) in model.links.iter().enumerate() {
                    for k in 0..l.collisions.len() {
                        let (i, s) = instrument_3d(model, li, k, &x_wl[li])?;
                        insts.push(i);
                        shapes.push(s);
                    }
                }
                let spec = ShapeSpec3 {
                    shape: InstrumentShape3::Box,
                    size: Some([t.size[0], t.size[1], t.thickness]),
                    radius: None,
                    points: None,
                    segments: 24,
                };
                let path = InstrumentPath3::new(
                    "table",
                    vec![Waypoint3 {
                        t: 0.0,
                        p: [t.center_xy[0], t.center_xy[1], t.top - 0.5 * t.thickness],
                        r: [0.0; 3],
                    }],
                )
                .map_err(ferr("table"))?;
                insts.push(
                    Instrument3::new("table", spec, path, Some(false)).map_err(ferr("table"))?,
                );
                let triangles = boundary_facets(&fe.mesh)
                    .iter()
                    .map(|f| [f[0] as u32, f[1] as u32, f[2] as u32])
                    .collect();
                let mut world =
                    Box::new(World::new(fe.clone(), false, Vec::new(), insts, settings));
                // hundreds of contact dofs (the resting face): KKT, not superposition
                world.set_superposition(false);
                ObjectWorld::Solid { world, triangles }
            }
        };
        let mut joint_names = Vec::new();
        let mut joint_ids = Vec::new();
        for (i, j) in model.joints.iter().enumerate() {
            if j.kind != JointKind::Fixed {
                joint_names.push(j.name.clone());
                joint_ids.push(i);
            }
        }
        let contact_link_ids: Vec<usize> = (0..model.links.len())
            .filter(|&l| !model.links[l].collisions.is_empty())
            .collect();
        let contact_links = contact_link_ids
            .iter()
            .map(|&l| model.links[l].name.clone())
            .collect();
        let nl = model.links.len();
        let nj = model.joints.len();
        let mut sim = GraspSim {
            hand,
            object,
            shapes,
            joint_names,
            joint_ids,
            contact_links,
            contact_link_ids,
            pending_targets: vec![None; nj],
            targets: scene.initial_joints.clone(),
            max_effort: vec![None; nj],
            pending_base: None,
            contacts: Contacts {
                link_force: vec![Vector3::zeros(); nl],
                link_moment: vec![Vector3::zeros(); nl],
                link_contacts: vec![0; nl],
                ..Default::default()
            },
            stiffness: vec![None; nl],
            last_normal: vec![None; nl],
            steps: 0,
            world_time: WorldStepTime::default(),
            scene: scene.clone(),
        };
        sim.apply_friction()?;
        Ok(sim)
    }

    /// The contact law of every instrument: μ of its link (or of the table).
    fn apply_friction(&mut self) -> Result<(), GraspError> {
        let law = |mu: Option<f64>| match mu {
            Some(m) => ContactLaw::Coulomb { mu: m },
            None => ContactLaw::Stick,
        };
        let mut laws = Vec::with_capacity(self.shapes.len() + 1);
        for f in &self.shapes {
            let name = &self.scene.hand.links[f.link].name;
            let mu = self
                .scene
                .finger_mu
                .iter()
                .find(|(l, _)| l == name)
                .and_then(|(_, m)| *m);
            laws.push(law(mu));
        }
        laws.push(law(self.scene.table_mu));
        for (i, l) in laws.into_iter().enumerate() {
            match &mut self.object {
                ObjectWorld::Planar { world, .. } => world.set_contact_law(i, l)?,
                ObjectWorld::Solid { world, .. } => world.set_contact_law(i, l)?,
            }
        }
        Ok(())
    }

    /// The scene it was built from.
    pub fn scene(&self) -> &GraspScene {
        &self.scene
    }

    /// Every non-fixed joint (mimic included), URDF order.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Model joint index of exposed joint `joint`.
    pub fn model_joint(&self, joint: usize) -> Option<usize> {
        self.joint_ids.get(joint).copied()
    }

    /// False for mimic joints (and out-of-range indices).
    pub fn is_actuated(&self, joint: usize) -> bool {
        self.joint_ids
            .get(joint)
            .is_some_and(|&j| self.scene.hand.joints[j].mimic.is_none())
    }

    /// Links with collisions, URDF order.
    pub fn contact_links(&self) -> &[String] {
        &self.contact_links
    }

    pub fn urdf_text(&self) -> &str {
        &self.scene.urdf_text
    }

    pub fn hand_model(&self) -> &HandModel {
        &self.scene.hand
    }

    /// Sets the position target (m or rad; clamped to the limits) and the
    /// effort limit (N or N m, > 0; `None` = the URDF effort) of an
    /// actuated joint (index into [`Self::joint_names`]).
    pub fn set_target(
        &mut self,
        joint: usize,
        position: f64,
        max_effort: Option<f64>,
    ) -> Result<(), GraspError> {
        let Some(&j) = self.joint_ids.get(joint) else {
            return Err(GraspError::Joint {
                index: joint,
                message: format!("out of range ({} joints)", self.joint_ids.len()),
            });
        };
        let name = &self.scene.hand.joints[j].name;
        if self.scene.hand.joints[j].mimic.is_some() {
            return Err(GraspError::Joint {
                index: joint,
                message: format!("'{name}' is a mimic joint: command its leader"),
            });
        }
        if !position.is_finite() {
            return Err(GraspError::Joint {
                index: joint,
                message: format!("target of '{name}' is not finite"),
            });
        }
        if let Some(e) = max_effort {
            if !(e > 0.0 && e.is_finite()) {
                return Err(GraspError::Joint {
                    index: joint,
                    message: format!("max_effort of '{name}' = {e}: expected > 0"),
                });
            }
        }
        let q = self.scene.hand.joints[j].clamp(position);
        self.pending_targets[j] = Some(q);
        self.targets[j] = q;
        self.max_effort[j] = max_effort;
        Ok(())
    }

    /// The hand base pose X_WB for the end of the next step.
    pub fn set_base_pose(&mut self, x_wb: Isometry3<f64>) {
        self.pending_base = Some(x_wb);
    }

    /// The base pose the hand is at (end of the last step).
    pub fn base_pose(&self) -> Isometry3<f64> {
        self.hand.state().link_poses[self.scene.hand.root]
    }

    /// One coupled step of `h` seconds (module docs). On an error the
    /// simulation should be reset.
    pub fn step(&mut self, h: f64) -> Result<(), GraspError> {
        let nl = self.scene.hand.links.len();
        let wrenches: Vec<Wrench> = (0..nl)
            .map(|l| {
                let f = -self.contacts.link_force[l];
                let p = self.hand.state().link_poses[l].translation.vector;
                // moment about the link origin of the force on the link
                let m = -(self.contacts.link_moment[l] - p.cross(&self.contacts.link_force[l]));
                Wrench {
                    force: f,
                    torque: m,
                }
            })
            .collect();
        let inputs = HandInputs {
            targets: std::mem::take(&mut self.pending_targets),
            max_effort: self.max_effort.clone(),
            base_pose: self.pending_base.take(),
            external_wrenches: wrenches,
            contact_stiffness: self.stiffness.clone(),
        };
        self.pending_targets = vec![None; self.scene.hand.joints.len()];
        self.hand.step(h, &inputs).map_err(GraspError::HandStep)?;
        let st = self.hand.state();
        let mut c = Contacts {
            link_force: vec![Vector3::zeros(); nl],
            link_moment: vec![Vector3::zeros(); nl],
            link_contacts: vec![0; nl],
            ..Default::default()
        };
        match &mut self.object {
            ObjectWorld::Planar { world, plane, .. } => {
                let mut poses = Vec::with_capacity(self.shapes.len());
                for (i, f) in self.shapes.iter().enumerate() {
                    let l = f.link;
                    let p = pose_2d(
                        f,
                        &self.scene.hand.links[l].name,
                        plane,
                        &st.link_poses[l],
                        &st.link_linear_velocities[l],
                        &st.link_angular_velocities[l],
                    )?;
                    poses.push((i, p));
                }
                let started = std::time::Instant::now();
                let out = world.step(h, &StepInputs { poses, t_end: None })?;
                self.world_time
                    .add(started.elapsed().as_secs_f64(), out.events.is_empty());
                for (i, w) in out.wrenches.iter().enumerate() {
                    let p_i = world.pose(i, out.t).p_WI;
                    let (f, m) = world_wrench_2d(plane, &w.force, w.moment.z, &p_i);
                    c.add(&self.shapes, i, f, m, w.contacts);
                }
            }
            ObjectWorld::Solid { world, .. } => {
                let mut poses = Vec::with_capacity(self.shapes.len());
                for (i, f) in self.shapes.iter().enumerate() {
                    let l = f.link;
                    poses.push((
                        i,
                        pose_3d(
                            f,
                            &st.link_poses[l],
                            &st.link_linear_velocities[l],
                            &st.link_angular_velocities[l],
                        ),
                    ));
                }
                let started = std::time::Instant::now();
                let out = world.step(h, &StepInputs { poses, t_end: None })?;
                self.world_time
                    .add(started.elapsed().as_secs_f64(), out.events.is_empty());
                for (i, w) in out.wrenches.iter().enumerate() {
                    let p_i = world.pose(i, out.t).p_WI;
                    let (f, m) = world_wrench_3d(&w.force, &w.moment, &p_i);
                    c.add(&self.shapes, i, f, m, w.contacts);
                }
            }
        }
        self.update_stiffness(&c);
        self.contacts = c;
        self.steps += 1;
        Ok(())
    }

    /// Secant contact stiffness per link (module docs).
    fn update_stiffness(&mut self, c: &Contacts) {
        let st = self.hand.state();
        for l in 0..c.link_force.len() {
            let f = c.link_force[l];
            if c.link_contacts[l] == 0 || f.norm() == 0.0 {
                self.stiffness[l] = None;
                self.last_normal[l] = None;
                continue;
            }
            // n̂: direction of the force on the link
            let n = -f / f.norm();
            let p = st.link_poses[l].translation.vector.dot(&n);
            let fn_ = f.norm();
            if let Some((p0, f0)) = self.last_normal[l] {
                let dp = p - p0;
                if dp.abs() > 1e-6 {
                    // pushing into the object (−n direction) raises the force
                    let k = ((fn_ - f0) / -dp).clamp(0.0, 1e6);
                    self.stiffness[l] = Some(n * n.transpose() * k);
                    self.last_normal[l] = Some((p, fn_));
                }
            } else {
                self.last_normal[l] = Some((p, fn_));
            }
        }
    }

    /// Back to t = 0, the initial state and targets.
    pub fn reset(&mut self) {
        if let Ok(s) = GraspSim::new(&self.scene) {
            *self = s;
        }
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.hand.state().t
    }

    /// Steps taken since the start.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Wall time spent in the object's `World::step` so far.
    pub fn world_step_time(&self) -> WorldStepTime {
        self.world_time
    }

    fn per_joint(&self, v: &[f64]) -> Vec<f64> {
        self.joint_ids.iter().map(|&j| v[j]).collect()
    }

    /// Joint values (m or rad), order of [`Self::joint_names`].
    pub fn joint_positions(&self) -> Vec<f64> {
        self.per_joint(&self.hand.state().joint_positions)
    }
    /// Joint rates (m/s or rad/s).
    pub fn joint_velocities(&self) -> Vec<f64> {
        self.per_joint(&self.hand.state().joint_velocities)
    }
    /// Joint efforts (N or N m; 0 for mimic joints).
    pub fn joint_efforts(&self) -> Vec<f64> {
        self.per_joint(&self.hand.state().joint_efforts)
    }
    /// Position targets (mimic joints: the leader's target mapped through
    /// the mimic).
    pub fn joint_targets(&self) -> Vec<f64> {
        let mut t = self.targets.clone();
        self.scene.hand.apply_mimics(&mut t);
        self.per_joint(&t)
    }

    /// X_WL of every URDF link.
    pub fn link_poses(&self) -> Vec<(String, Isometry3<f64>)> {
        self.scene
            .hand
            .links
            .iter()
            .zip(&self.hand.state().link_poses)
            .map(|(l, x)| (l.name.clone(), *x))
            .collect()
    }

    /// Per contact link: force on the link from the object (N), torque
    /// about the link origin (N m), world frame; touching.
    pub fn link_wrenches(&self) -> Vec<(Vector3<f64>, Vector3<f64>, bool)> {
        let st = self.hand.state();
        self.contact_link_ids
            .iter()
            .map(|&l| {
                let f = self.contacts.link_force[l];
                let p = st.link_poses[l].translation.vector;
                let m = self.contacts.link_moment[l] - p.cross(&f);
                (-f, -m, self.contacts.link_contacts[l] > 0)
            })
            .collect()
    }

    /// The contact stiffness estimate `K_L = k n̂ n̂ᵀ` (N/m, world) per
    /// model link (indices of [`HandModel::links`]) that the next hand step
    /// gets (module docs); `None` for a link without contact or before its
    /// second contact step.
    pub fn contact_stiffness(&self) -> &[Option<Matrix3<f64>>] {
        &self.stiffness
    }

    /// Nodes of the object touching each contact link.
    pub fn link_contact_counts(&self) -> Vec<usize> {
        self.contact_link_ids
            .iter()
            .map(|&l| self.contacts.link_contacts[l])
            .collect()
    }

    /// Force (N) and moment about the world origin (N m) on the table from
    /// the object, world frame.
    pub fn support_wrench(&self) -> (Vector3<f64>, Vector3<f64>) {
        (-self.contacts.table_force, -self.contacts.table_moment)
    }

    /// Object nodes touching the table.
    pub fn table_contacts(&self) -> usize {
        self.contacts.table_contacts
    }

    /// Object nodes, world frame (2D: in the plane).
    pub fn node_positions(&self) -> Vec<[f64; 3]> {
        match &self.object {
            ObjectWorld::Planar { world, plane, .. } => world
                .positions()
                .iter()
                .map(|p| plane.point_to_world(&Point2::new(p.x, p.y)).coords.into())
                .collect(),
            ObjectWorld::Solid { world, .. } => {
                world.positions().iter().map(|p| [p.x, p.y, p.z]).collect()
            }
        }
    }

    /// Reference node positions (t = 0), world frame.
    pub fn reference_positions(&self) -> Vec<[f64; 3]> {
        match &self.object {
            ObjectWorld::Planar { world, plane, .. } => world
                .model()
                .mesh
                .nodes
                .iter()
                .map(|p| plane.point_to_world(&Point2::new(p.x, p.y)).coords.into())
                .collect(),
            ObjectWorld::Solid { world, .. } => world
                .model()
                .mesh
                .nodes
                .iter()
                .map(|p| [p.x, p.y, p.z])
                .collect(),
        }
    }

    /// Whether each node touches a finger link.
    pub fn node_contact(&self) -> Vec<bool> {
        let ni = self.shapes.len();
        let (n, nodes): (usize, Vec<usize>) = match &self.object {
            ObjectWorld::Planar { world, .. } => (
                world.model().mesh.n_nodes(),
                world
                    .contacts()
                    .iter()
                    .filter(|c| c.instrument < ni)
                    .map(|c| c.node)
                    .collect(),
            ),
            ObjectWorld::Solid { world, .. } => (
                world.model().mesh.n_nodes(),
                world
                    .contacts()
                    .iter()
                    .filter(|c| c.instrument < ni)
                    .map(|c| c.node)
                    .collect(),
            ),
        };
        let mut out = vec![false; n];
        for i in nodes {
            out[i] = true;
        }
        out
    }

    /// (node, contact link index) of every node touching a finger.
    pub fn finger_contacts(&self) -> Vec<(usize, usize)> {
        let ni = self.shapes.len();
        let link_to_contact = |l: usize| self.contact_link_ids.iter().position(|&c| c == l);
        let pairs: Vec<(usize, usize)> = match &self.object {
            ObjectWorld::Planar { world, .. } => world
                .contacts()
                .iter()
                .filter(|c| c.instrument < ni)
                .map(|c| (c.node, self.shapes[c.instrument].link))
                .collect(),
            ObjectWorld::Solid { world, .. } => world
                .contacts()
                .iter()
                .filter(|c| c.instrument < ni)
                .map(|c| (c.node, self.shapes[c.instrument].link))
                .collect(),
        };
        pairs
            .into_iter()
            .filter_map(|(n, l)| link_to_contact(l).map(|c| (n, c)))
            .collect()
    }

    /// 3D: boundary faces, outward; 2D: every mesh triangle.
    pub fn surface_triangles(&self) -> Vec<[u32; 3]> {
        match &self.object {
            ObjectWorld::Planar { triangles, .. } | ObjectWorld::Solid { triangles, .. } => {
                triangles.clone()
            }
        }
    }

    /// The 2D world (None for a 3D object).
    pub fn world_2d(&self) -> Option<&World<2>> {
        match &self.object {
            ObjectWorld::Planar { world, .. } => Some(world),
            ObjectWorld::Solid { .. } => None,
        }
    }

    /// The 3D world (None for a 2D object).
    pub fn world_3d(&self) -> Option<&World<3>> {
        match &self.object {
            ObjectWorld::Solid { world, .. } => Some(world),
            ObjectWorld::Planar { .. } => None,
        }
    }

    /// The 2D object's plane.
    pub fn plane(&self) -> Option<&SlicePlane> {
        match &self.object {
            ObjectWorld::Planar { plane, .. } => Some(plane),
            ObjectWorld::Solid { .. } => None,
        }
    }

    /// Number of finger instruments (the table is the next index).
    pub fn finger_instruments(&self) -> usize {
        self.shapes.len()
    }

    /// Object mass (kg).
    pub fn object_mass(&self) -> f64 {
        self.scene.object.mass()
    }
}
