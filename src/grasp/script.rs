//! Scripted grasp trials: the timed `[[script]]` steps resolved against the
//! hand, and [`run_grasp`], which drives a [`GraspSim`] through them at the
//! scene's physics step, samples the series and measures the grasp:
//!
//! * **contacts** per contact link: first onset, last loss (`None` while
//!   touching at the end), peak |force| (N), tracked at every step;
//! * **grip force** `½ Σ_L |F_L|` over the contact links (N): for two
//!   opposing pads, the squeeze force; its peak is `peak_grip_force`;
//! * **lift window**: from the start of the first step whose base motion
//!   raises the base while the hand grasps the object (at least two
//!   contact links touching it when the step begins) to the start of the
//!   next gripper command (or the end of the script); a base raised after
//!   the fingers let go (a retract) is not a lift;
//! * **held**: in the lift window the object left the table (no table
//!   contact and its lowest node above the table top by more than
//!   [`LIFT_CLEARANCE`]) and did not drop (never without finger contact
//!   after that, until the window ends);
//! * **max_slip**: the largest change, over the lift window, of the
//!   object's centroid relative to the mean origin of the contact links
//!   (m);
//! * **residual_dent**: at the end of the run (script plus
//!   `output.recovery`), the deepest dent `−(x̃ − X)·n` over the surface
//!   nodes any finger touched, after removing the object's rigid motion
//!   ([`super::surface`]) (m).

use super::config::{BaseMoveConfig, GraspTrialConfig};
use super::error::GraspError;
use super::scene::{pose_xyz_rpy, resolve_scene, GraspScene};
use super::sim::GraspSim;
use super::surface::{boundary_facets, dents, node_normals};
use crate::hand::sim::BaseMotion;
use nalgebra::{Isometry3, SVector, Translation3, UnitQuaternion, Vector3};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How far (m) the object's lowest node must rise above the table top to
/// count as lifted.
pub const LIFT_CLEARANCE: f64 = 5e-4;

/// A base motion target of a step.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseTarget {
    pub xyz: Option<[f64; 3]>,
    pub rpy: Option<[f64; 3]>,
    pub delta: Option<[f64; 3]>,
}

impl BaseTarget {
    /// The target pose from the pose `from` at the step's start.
    pub fn resolve(&self, from: &Isometry3<f64>) -> Isometry3<f64> {
        let mut p = from.translation.vector;
        if let Some(x) = self.xyz {
            p = Vector3::from(x);
        }
        if let Some(d) = self.delta {
            p += Vector3::from(d);
        }
        let r = match self.rpy {
            Some(r) => UnitQuaternion::from_euler_angles(r[0], r[1], r[2]),
            None => from.rotation,
        };
        Isometry3::from_parts(Translation3::from(p), r)
    }
}

/// One resolved script step.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptStep {
    pub label: String,
    /// Start time (s).
    pub start: f64,
    /// Duration (s).
    pub duration: f64,
    /// (exposed joint index, position, max effort) targets.
    pub targets: Vec<(usize, f64, Option<f64>)>,
    /// Whether this step carries a gripper command.
    pub gripper: bool,
    pub base: Option<BaseTarget>,
}

/// A loaded grasp trial.
#[derive(Debug, Clone)]
pub struct GraspTrial {
    pub file: String,
    pub config: GraspTrialConfig,
    pub scene: GraspScene,
    pub script: Vec<ScriptStep>,
    /// Script length plus recovery (s).
    pub duration: f64,
}

/// Reads, checks and resolves a grasp trial file.
pub fn load_grasp_trial(path: &Path) -> Result<GraspTrial, GraspError> {
    let file = path.display().to_string();
    let config: GraspTrialConfig = crate::file_error::load_toml(path)?;
    resolve_trial(config, &file, path.parent().unwrap_or(Path::new(".")))
}

/// Resolves a parsed trial (`base`: the folder of relative paths).
pub fn resolve_trial(
    config: GraspTrialConfig,
    file: &str,
    base: &Path,
) -> Result<GraspTrial, GraspError> {
    let fe = |field: &str, m: String| GraspError::field(file, field, m);
    let scene = resolve_scene(&config.scene, file, base)?;
    let o = &config.output;
    if !(o.sample_interval > 0.0 && o.sample_interval.is_finite()) {
        return Err(fe(
            "output.sample_interval",
            format!("must be > 0 s, got {}", o.sample_interval),
        ));
    }
    if !(o.recovery >= 0.0 && o.recovery.is_finite()) {
        return Err(fe(
            "output.recovery",
            format!("must be >= 0 s, got {}", o.recovery),
        ));
    }
    if config.script.is_empty() {
        return Err(fe("script", "needs at least one [[script]] step".into()));
    }
    let hand = &scene.hand;
    // exposed joint index of a model joint
    let exposed: Vec<usize> = (0..hand.joints.len())
        .filter(|&j| hand.joints[j].kind != crate::hand::JointKind::Fixed)
        .collect();
    let exposed_of = |j: usize| exposed.iter().position(|&e| e == j);
    let mut script = Vec::new();
    let mut t = 0.0;
    for (i, s) in config.script.iter().enumerate() {
        let f = |name: &str| format!("script[{i}].{name}");
        if !(s.duration >= 0.0 && s.duration.is_finite()) {
            return Err(fe(
                &f("duration"),
                format!("must be >= 0 s, got {}", s.duration),
            ));
        }
        let mut targets = Vec::new();
        if let Some(g) = &s.gripper {
            if !g.position.is_finite() {
                return Err(fe(&f("gripper.position"), "must be finite".into()));
            }
            if let Some(e) = g.max_effort {
                if !(e > 0.0 && e.is_finite()) {
                    return Err(fe(
                        &f("gripper.max_effort"),
                        format!("must be > 0 (N or N m), got {e}"),
                    ));
                }
            }
            for &j in &scene.gripper_joints {
                let e = exposed_of(j).expect("gripper joints are actuated");
                targets.push((e, g.position, g.max_effort));
            }
        }
        for (name, v) in &s.joints {
            let j = hand.joint_index(name).ok_or_else(|| {
                fe(
                    &f(&format!("joints.{name}")),
                    format!("no joint '{name}' in {}", scene.hand_file.display()),
                )
            })?;
            if hand.joints[j].mimic.is_some()
                || hand.joints[j].kind == crate::hand::JointKind::Fixed
            {
                return Err(fe(
                    &f(&format!("joints.{name}")),
                    format!("joint '{name}' is fixed or a mimic: command an actuated joint"),
                ));
            }
            if !v.is_finite() {
                return Err(fe(&f(&format!("joints.{name}")), "must be finite".into()));
            }
            let e = s.max_effort.get(name).copied();
            targets.push((exposed_of(j).expect("not fixed"), *v, e));
        }
        for (name, v) in &s.max_effort {
            if !s.joints.contains_key(name) {
                return Err(fe(
                    &f(&format!("max_effort.{name}")),
                    "an effort limit needs a target in `joints` for the same joint".into(),
                ));
            }
            if !(*v > 0.0 && v.is_finite()) {
                return Err(fe(
                    &f(&format!("max_effort.{name}")),
                    format!("must be > 0, got {v}"),
                ));
            }
        }
        let base = match &s.base {
            None => None,
            Some(BaseMoveConfig { xyz, rpy, delta }) => {
                if xyz.is_some() && delta.is_some() {
                    return Err(fe(&f("base"), "give xyz or delta, not both".into()));
                }
                for (k, v) in [("xyz", xyz), ("rpy", rpy), ("delta", delta)] {
                    if let Some(v) = v {
                        if !v.iter().all(|x| x.is_finite()) {
                            return Err(fe(&f(&format!("base.{k}")), "must be finite".into()));
                        }
                    }
                }
                Some(BaseTarget {
                    xyz: *xyz,
                    rpy: *rpy,
                    delta: *delta,
                })
            }
        };
        script.push(ScriptStep {
            label: s.label.clone().unwrap_or_else(|| format!("step {i}")),
            start: t,
            duration: s.duration,
            targets,
            gripper: s.gripper.is_some(),
            base,
        });
        t += s.duration;
    }
    if t <= 0.0 {
        return Err(fe(
            "script",
            "the steps' durations add up to 0 s: nothing to simulate".into(),
        ));
    }
    let duration = t + o.recovery;
    let _ = pose_xyz_rpy;
    Ok(GraspTrial {
        file: file.to_string(),
        config,
        scene,
        script,
        duration,
    })
}

/// One sample of the series.
#[derive(Debug, Clone)]
pub struct Sample {
    pub t: f64,
    pub joint_positions: Vec<f64>,
    pub joint_efforts: Vec<f64>,
    /// Per contact link: force on the link (N, world).
    pub link_forces: Vec<[f64; 3]>,
    pub grip_force: f64,
    /// Force on the table from the object (N, world).
    pub support_force: [f64; 3],
    pub table_contacts: usize,
    pub base_xyz: [f64; 3],
    pub object_centroid: [f64; 3],
}

/// Contact history of one link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkContact {
    pub link: String,
    pub onset: Option<f64>,
    pub loss: Option<f64>,
    pub peak_force: f64,
}

/// A labelled node snapshot (world positions).
#[derive(Debug, Clone)]
pub struct GraspSnapshot {
    pub label: String,
    pub t: f64,
    pub positions: Vec<[f64; 3]>,
}

/// What a grasp trial produces.
#[derive(Debug, Clone)]
pub struct GraspRun {
    pub samples: Vec<Sample>,
    pub joint_names: Vec<String>,
    pub contact_links: Vec<String>,
    pub contacts: Vec<LinkContact>,
    pub peak_grip_force: f64,
    pub held: bool,
    /// The lift window (s), if the script lifts.
    pub lift: Option<(f64, f64)>,
    pub max_slip: f64,
    pub residual_dent: f64,
    /// Nodes any finger touched.
    pub touched_nodes: Vec<usize>,
    pub reference_positions: Vec<[f64; 3]>,
    pub final_positions: Vec<[f64; 3]>,
    pub surface_triangles: Vec<[u32; 3]>,
    /// 2D: mesh triangles in plane coordinates for the shapes plot.
    pub snapshots: Vec<GraspSnapshot>,
    /// Phases (label, start, end) for plots.
    pub phases: Vec<(String, f64, f64)>,
    pub steps: usize,
    pub dt: f64,
    pub duration: f64,
    pub wall_time: f64,
    /// Of which in the object's `World::step`.
    pub world_step_time: super::sim::WorldStepTime,
    pub object_mass: f64,
    pub n_nodes: usize,
    pub n_elements: usize,
    pub dimension: usize,
}

/// Per-step hook of [`run_grasp`] (e.g. a bag recorder): called after
/// every sampled step with the simulation.
pub trait GraspObserver {
    fn sample(&mut self, sim: &GraspSim) -> Result<(), GraspError>;
}

impl GraspObserver for () {
    fn sample(&mut self, _sim: &GraspSim) -> Result<(), GraspError> {
        Ok(())
    }
}

fn centroid(p: &[[f64; 3]]) -> Vector3<f64> {
    p.iter().map(|q| Vector3::from(*q)).sum::<Vector3<f64>>() / p.len().max(1) as f64
}

fn grip_force(w: &[(Vector3<f64>, Vector3<f64>, bool)]) -> f64 {
    0.5 * w.iter().map(|(f, _, _)| f.norm()).sum::<f64>()
}

/// Runs a trial (module docs); `progress` gets the done fraction.
pub fn run_grasp(
    trial: &GraspTrial,
    observer: &mut dyn GraspObserver,
    mut progress: impl FnMut(f64),
) -> Result<GraspRun, GraspError> {
    let started = Instant::now();
    let mut sim = GraspSim::new(&trial.scene)?;
    let dt = trial.scene.dt;
    let n_steps = (trial.duration / dt).round().max(1.0) as usize;
    let every = ((trial.config.output.sample_interval / dt).round() as usize).max(1);
    let nc = sim.contact_links().len();
    let table_top = trial.scene.table.top;
    let root = trial.scene.hand.root;
    let contact_ids: Vec<usize> = sim
        .contact_links()
        .iter()
        .filter_map(|n| trial.scene.hand.link_index(n))
        .collect();
    // finger reference: contact links other than the root
    let finger_ref: Vec<usize> = contact_ids.iter().copied().filter(|&l| l != root).collect();
    let finger_point = |sim: &GraspSim| -> Vector3<f64> {
        let poses = sim.link_poses();
        let ids = if finger_ref.is_empty() {
            &contact_ids
        } else {
            &finger_ref
        };
        ids.iter()
            .map(|&l| poses[l].1.translation.vector)
            .sum::<Vector3<f64>>()
            / ids.len().max(1) as f64
    };
    // candidate lift windows: every step that raises the base; the first
    // one that starts with a grasp (two links touching) is the lift
    let mut candidates: Vec<(f64, f64)> = Vec::new();
    {
        let mut pose = trial.scene.base_pose;
        for (k, s) in trial.script.iter().enumerate() {
            if let Some(b) = &s.base {
                let to = b.resolve(&pose);
                if to.translation.vector.z > pose.translation.vector.z + 1e-9 {
                    let end = trial.script[k + 1..]
                        .iter()
                        .find(|n| n.gripper)
                        .map(|n| n.start)
                        .unwrap_or(trial.duration);
                    candidates.push((s.start, end));
                }
                pose = to;
            }
        }
    }
    let mut candidates = candidates.into_iter().peekable();
    let mut lift: Option<(f64, f64)> = None;
    let mut contacts: Vec<LinkContact> = sim
        .contact_links()
        .iter()
        .map(|l| LinkContact {
            link: l.clone(),
            onset: None,
            loss: None,
            peak_force: 0.0,
        })
        .collect();
    let mut samples = Vec::new();
    let mut snapshots = Vec::new();
    let mut touched = vec![false; sim.node_positions().len()];
    let mut peak_grip: f64 = 0.0;
    let mut lifted = false;
    let mut dropped = false;
    let mut slip0: Option<Vector3<f64>> = None;
    let mut max_slip: f64 = 0.0;
    let mut next_step = 0usize;
    let mut motion: Option<BaseMotion> = None;
    let record = |sim: &GraspSim, samples: &mut Vec<Sample>| {
        let w = sim.link_wrenches();
        let (fs, _) = sim.support_wrench();
        let b = sim.base_pose().translation.vector;
        samples.push(Sample {
            t: sim.time(),
            joint_positions: sim.joint_positions(),
            joint_efforts: sim.joint_efforts(),
            link_forces: w.iter().map(|(f, _, _)| [f.x, f.y, f.z]).collect(),
            grip_force: grip_force(&w),
            support_force: [fs.x, fs.y, fs.z],
            table_contacts: sim.table_contacts(),
            base_xyz: [b.x, b.y, b.z],
            object_centroid: centroid(&sim.node_positions()).into(),
        });
    };
    record(&sim, &mut samples);
    observer.sample(&sim)?;
    snapshots.push(GraspSnapshot {
        label: "initial".into(),
        t: 0.0,
        positions: sim.node_positions(),
    });
    for k in 0..n_steps {
        let t0 = k as f64 * dt;
        let t1 = (k + 1) as f64 * dt;
        while next_step < trial.script.len() && trial.script[next_step].start <= t0 + 1e-9 {
            let s = &trial.script[next_step];
            if next_step > 0 {
                snapshots.push(GraspSnapshot {
                    label: format!("end of {}", trial.script[next_step - 1].label),
                    t: sim.time(),
                    positions: sim.node_positions(),
                });
            }
            for &(j, q, e) in &s.targets {
                sim.set_target(j, q, e)?;
            }
            if let Some(b) = &s.base {
                let from = motion.map(|m| m.to).unwrap_or(trial.scene.base_pose);
                motion = Some(BaseMotion {
                    from,
                    to: b.resolve(&from),
                    start: s.start,
                    duration: s.duration,
                });
            }
            next_step += 1;
        }
        if let Some(m) = &motion {
            sim.set_base_pose(m.pose_at(t1));
        }
        sim.step(dt)?;
        // per-step bookkeeping
        let w = sim.link_wrenches();
        let t = sim.time();
        for (c, (f, _, touching)) in contacts.iter_mut().zip(&w) {
            if *touching {
                if c.onset.is_none() {
                    c.onset = Some(t);
                }
                c.loss = None;
                c.peak_force = c.peak_force.max(f.norm());
            } else if c.onset.is_some() && c.loss.is_none() {
                c.loss = Some(t);
            }
        }
        let _ = nc;
        peak_grip = peak_grip.max(grip_force(&w));
        for (n, _) in sim.finger_contacts() {
            touched[n] = true;
        }
        if lift.is_none() {
            if let Some(&(a, b)) = candidates.peek() {
                if t > a + 1e-12 {
                    candidates.next();
                    if w.iter().filter(|x| x.2).count() >= 2 {
                        lift = Some((a, b));
                    }
                } else {
                    // the relative position at the window's start
                    let pos = sim.node_positions();
                    slip0 = Some(centroid(&pos) - finger_point(&sim));
                }
            }
        }
        if let Some((a, b)) = lift {
            if t > a + 1e-12 && t <= b + 1e-12 {
                let pos = sim.node_positions();
                let rel = centroid(&pos) - finger_point(&sim);
                let s0 = *slip0.get_or_insert(rel);
                max_slip = max_slip.max((rel - s0).norm());
                let lowest = pos.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
                let any_finger = w.iter().any(|x| x.2);
                if !lifted && sim.table_contacts() == 0 && lowest > table_top + LIFT_CLEARANCE {
                    lifted = true;
                }
                if lifted && !any_finger {
                    dropped = true;
                }
            }
        }
        if (k + 1) % every == 0 || k + 1 == n_steps {
            record(&sim, &mut samples);
            observer.sample(&sim)?;
            progress((k + 1) as f64 / n_steps as f64);
        }
    }
    snapshots.push(GraspSnapshot {
        label: "final".into(),
        t: sim.time(),
        positions: sim.node_positions(),
    });
    let touched_nodes: Vec<usize> = (0..touched.len()).filter(|&i| touched[i]).collect();
    let reference = sim.reference_positions();
    let final_positions = sim.node_positions();
    let residual_dent = residual_dent(&sim, &touched_nodes);
    let mut phases = Vec::new();
    for s in &trial.script {
        if s.duration > 0.0 {
            phases.push((s.label.clone(), s.start, s.start + s.duration));
        }
    }
    let script_end = trial
        .script
        .last()
        .map(|s| s.start + s.duration)
        .unwrap_or(0.0);
    if trial.duration > script_end + 1e-12 {
        phases.push(("recovery".into(), script_end, trial.duration));
    }
    Ok(GraspRun {
        samples,
        joint_names: sim.joint_names().to_vec(),
        contact_links: sim.contact_links().to_vec(),
        contacts,
        peak_grip_force: peak_grip,
        held: lifted && !dropped,
        lift,
        max_slip,
        residual_dent,
        touched_nodes,
        reference_positions: reference,
        final_positions,
        surface_triangles: sim.surface_triangles(),
        snapshots,
        phases,
        steps: sim.steps(),
        dt,
        duration: trial.duration,
        wall_time: started.elapsed().as_secs_f64(),
        world_step_time: sim.world_step_time(),
        object_mass: sim.object_mass(),
        n_nodes: sim.node_positions().len(),
        n_elements: match (sim.world_2d(), sim.world_3d()) {
            (Some(w), _) => w.model().mesh.n_elements(),
            (_, Some(w)) => w.model().mesh.n_elements(),
            _ => 0,
        },
        dimension: trial.scene.object.dimension(),
    })
}

/// Deepest dent (m) over `nodes` of the current state (module docs); 0
/// for no nodes.
pub fn residual_dent(sim: &GraspSim, nodes: &[usize]) -> f64 {
    if nodes.is_empty() {
        return 0.0;
    }
    fn of<const D: usize>(w: &crate::world::World<D>, nodes: &[usize]) -> f64
    where
        crate::world::Dim<D>: crate::world::DimOps<D>,
    {
        let mesh = &w.model().mesh;
        let facets = boundary_facets(mesh);
        let normals = node_normals(mesh, &facets);
        let reference: Vec<SVector<f64, D>> = mesh.nodes.clone();
        let deformed = w.positions();
        dents(&reference, &deformed, &normals, nodes)
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max)
    }
    match (sim.world_2d(), sim.world_3d()) {
        (Some(w), _) => of(w, nodes),
        (_, Some(w)) => of(w, nodes),
        _ => 0.0,
    }
}

/// The folder of a trial file (for relative paths in outputs).
pub fn trial_dir(file: &str) -> PathBuf {
    Path::new(file)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}
