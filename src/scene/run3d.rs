//! 3D scenes (thesis chapter 4 in space): a `box_tets` object touched by
//! rigid convex instruments ([`crate::contact::instrument3d`]) on scripted
//! paths. Scene files carry `dimension = 3` at the top level (see
//! README-contact3d.md and config/scenes3d/); [`is_scene3d_file`] detects
//! them, [`run_scene3d_file`] runs one, [`write_scene3d_outputs`] writes the
//! results.
//!
//! Each step t_n → t_{n+1} (implicit solver, constraints exact at t_{n+1}):
//!
//! 1. solve with the current rows (fixed bottom, contacts);
//! 2. **loss** (4.2.1.3): a contact whose force on the object is adhesive,
//!    F·n < −`release_force` (n = outward instrument normal at the touched
//!    point), is released; re-solve;
//! 3. **onset** (4.2.1.1): every free node whose position at t_{n+1} lies in
//!    a fan tetrahedron of an instrument (the four signed volumes have the
//!    sign of the tetrahedron's; parry AABB broad phase) starts contact. The
//!    touched point q (instrument frame) is where the node's motion relative
//!    to the instrument over the step entered the instrument (Cyrus–Beck),
//!    else the nearest boundary point. Three rows
//!    u_{P,k}(t) = (p(t) + R(t) q)_k − X_{P,k}, k = x, y, z, make the node
//!    follow it (4.2.1.2, the ω → ∞ limit of Eq. 4.4); re-solve;
//! 4. repeat 2–3 until nothing changes (at most `max_iterations`).
//!
//! Unlike the 2D driver (which superposes unit responses on a linear step),
//! the contact rows are put directly into the KKT system, so the driver also
//! works for the nonlinear strain measures (Green, co-rotational); each
//! contact change costs one factorization. The multipliers of the contact
//! rows are the contact forces; per instrument their sum F and moment
//! M = Σ (R q) × f about the instrument reference point are reported.
//! κ (Eq. 4.5): [`KappaRule`] as in 2D.

#![allow(clippy::result_large_err)]

use super::config::{resolve_material, KappaRule};
use crate::contact::instrument::InstrumentError;
use crate::contact::instrument3d::{Instrument3, Path3, PathSpec3, ShapeKind3, ShapeSpec3};
use crate::fem::{
    ConstraintSet, FeModel, ImplicitSolver, ModelOptions, State, StrainMeasure, Trajectory,
};
use crate::linalg::LinalgError;
use crate::material::Kappa;
use crate::mesh::box3d::box_tets;
use crate::mesh::Mesh;
use crate::trial::config::{MaterialConfig, OutputConfig};
use crate::trial::output::write_atomic;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::{Path as FsPath, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Errors of a 3D scene (file, field, run, output).
#[derive(Debug, thiserror::Error)]
pub enum Scene3dError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: field '{field}': {message}")]
    Field {
        file: String,
        field: String,
        message: String,
    },
    #[error("{file}: {source}")]
    Instrument {
        file: String,
        #[source]
        source: InstrumentError,
    },
    #[error("{file}: model: {message}")]
    Model { file: String, message: String },
    #[error("linear solve failed at t = {t} s: {source}")]
    Solve {
        t: f64,
        #[source]
        source: LinalgError,
    },
    #[error("the simulation diverged at t = {0} s (non-finite state); use a smaller dt")]
    Diverged(f64),
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

/// `[object]` of a 3D scene: a `box_tets` box, x ∈ [0, W], y ∈ [0, T],
/// z ∈ [0, H] (z up), bottom face z = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object3dConfig {
    /// Width W along x (m), > 0. Required.
    pub width: f64,
    /// Thickness T along y (m), > 0. Required.
    pub thickness: f64,
    /// Height H along z (m), > 0. Required.
    pub height: f64,
    /// Cells [nx, ny, nz], each ≥ 1 (6 tetrahedra per cell). Default [4, 2, 4].
    #[serde(default = "default_mesh")]
    pub mesh: [usize; 3],
    /// Mass (kg), > 0; density = mass / (W T H). Give `mass` or `density`.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Density (kg/m³), > 0. Default 1000 if neither is given.
    #[serde(default)]
    pub density: Option<f64>,
    /// "cauchy" (default) | "green" | "corotational".
    #[serde(default)]
    pub strain: StrainMeasure,
    /// Gravity (m/s², along −z), ≥ 0. Default 0.
    #[serde(default)]
    pub gravity: f64,
}

fn default_mesh() -> [usize; 3] {
    [4, 2, 4]
}

/// `[[instruments]]` of a 3D scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Instrument3dConfig {
    /// Unique name. Required.
    pub name: String,
    /// "box" (size) | "ball" (radius, segments) | "hull" (points).
    pub shape: ShapeKind3,
    /// Box full extents [x, y, z] (m), > 0.
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// Ball radius (m), > 0.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Hull points (m, local frame).
    #[serde(default)]
    pub points: Option<Vec<[f64; 3]>>,
    /// Ball meridians, even, ≥ 8. Default 24.
    #[serde(default)]
    pub segments: Option<usize>,
    /// `{ waypoints = [[t, x, y, z(, rx, ry, rz)], ...] }` (s, m, rad).
    pub path: PathSpec3,
    /// Default: true if the instrument moves.
    #[serde(default)]
    pub drives_kappa: Option<bool>,
}

/// `[scene]` of a 3D scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene3dSettings {
    /// Simulated time (s), > 0. Required in files; default 1.
    pub duration: f64,
    /// Largest step (s), > 0. Default min(0.2, τ_min/10) per κ phase.
    #[serde(default)]
    pub dt: Option<f64>,
    /// First step (s), > 0, doubled every two steps up to dt. Default 1e-4.
    #[serde(default = "default_dt_min")]
    pub dt_min: f64,
    /// Fix all three components of the "bottom" node set. Default true.
    #[serde(default = "yes")]
    pub fix_bottom: bool,
    /// κ switching by contact (Eq. 4.5). Default true.
    #[serde(default = "yes")]
    pub switching: bool,
    /// "all-lost" (default) | "unloading" (see [`KappaRule`]).
    #[serde(default)]
    pub kappa_rule: KappaRule,
    /// Release when F·n < −release_force (N), ≥ 0. Default 0.
    #[serde(default)]
    pub release_force: f64,
    /// Solve / release / onset passes per step, ≥ 2. Default 30.
    #[serde(default = "default_iter")]
    pub max_iterations: usize,
}

fn yes() -> bool {
    true
}
fn default_dt_min() -> f64 {
    1e-4
}
fn default_iter() -> usize {
    30
}

impl Default for Scene3dSettings {
    fn default() -> Self {
        Self {
            duration: 1.0,
            dt: None,
            dt_min: default_dt_min(),
            fix_bottom: true,
            switching: true,
            kappa_rule: KappaRule::AllLost,
            release_force: 0.0,
            max_iterations: default_iter(),
        }
    }
}

impl Scene3dSettings {
    /// Checks the ranges; the error is (field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let pos = |f: &str, v: f64| -> Result<(), (String, String)> {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err((format!("scene.{f}"), format!("must be > 0 s, got {v}")))
            }
        };
        pos("duration", self.duration)?;
        pos("dt_min", self.dt_min)?;
        if let Some(dt) = self.dt {
            pos("dt", dt)?;
        }
        if !(self.release_force >= 0.0 && self.release_force.is_finite()) {
            return Err((
                "scene.release_force".into(),
                format!("must be >= 0 N, got {}", self.release_force),
            ));
        }
        if self.max_iterations < 2 {
            return Err((
                "scene.max_iterations".into(),
                format!("must be >= 2, got {}", self.max_iterations),
            ));
        }
        Ok(())
    }
}

/// A 3D scene file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene3dConfig {
    /// Must be 3.
    pub dimension: usize,
    /// Scene name. Required.
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub object: Object3dConfig,
    pub material: MaterialConfig,
    #[serde(default)]
    pub instruments: Vec<Instrument3dConfig>,
    pub scene: Scene3dSettings,
    #[serde(default)]
    pub output: OutputConfig,
}

/// A resolved 3D scene.
#[derive(Debug, Clone)]
pub struct Scene3dSetup {
    pub file: String,
    pub name: String,
    pub description: String,
    pub material_name: String,
    pub model: FeModel<3>,
    pub instruments: Vec<Instrument3>,
    pub settings: Scene3dSettings,
    /// Sampling interval of the force/pose series (s), > 0.
    pub sample_interval: f64,
    /// Times (s) whose shapes are kept as snapshots "t=<value>".
    pub extra_instants: Vec<f64>,
}

impl Scene3dSetup {
    /// A setup from parts (no file), for programmatic use.
    pub fn new(
        model: FeModel<3>,
        instruments: Vec<Instrument3>,
        settings: Scene3dSettings,
        sample_interval: f64,
    ) -> Self {
        Self {
            file: "<inline>".into(),
            name: "scene3d".into(),
            description: String::new(),
            material_name: String::new(),
            model,
            instruments,
            settings,
            sample_interval,
            extra_instants: Vec::new(),
        }
    }
}

/// True if the TOML file at `path` has a top-level `dimension = 3` (the
/// switch between [`super::run_scene_file`] and [`run_scene3d_file`]).
pub fn is_scene3d_file(path: &FsPath) -> Result<bool, Scene3dError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| Scene3dError::Io {
        file: file.clone(),
        source,
    })?;
    let v: toml::Table = toml::from_str(&text).map_err(|e| Scene3dError::Parse {
        file,
        message: e.to_string(),
    })?;
    Ok(v.get("dimension").and_then(|d| d.as_integer()) == Some(3))
}

/// Loads and resolves a 3D scene file (material presets/files relative to it).
pub fn load_scene3d(path: &FsPath) -> Result<Scene3dSetup, Scene3dError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| Scene3dError::Io {
        file: file.clone(),
        source,
    })?;
    let cfg: Scene3dConfig = toml::from_str(&text).map_err(|e| Scene3dError::Parse {
        file: file.clone(),
        message: e.to_string(),
    })?;
    let base = path.parent().unwrap_or(FsPath::new("."));
    resolve_scene3d(cfg, &file, base)
}

/// Resolves a parsed 3D scene.
pub fn resolve_scene3d(
    cfg: Scene3dConfig,
    file: &str,
    base: &FsPath,
) -> Result<Scene3dSetup, Scene3dError> {
    let fe = |field: &str, message: String| Scene3dError::Field {
        file: file.to_string(),
        field: field.to_string(),
        message,
    };
    if cfg.dimension != 3 {
        return Err(fe(
            "dimension",
            format!("must be 3 for a 3D scene, got {}", cfg.dimension),
        ));
    }
    cfg.scene.validate().map_err(|(f, m)| fe(&f, m))?;
    let o = &cfg.object;
    for (f, v) in [
        ("object.width", o.width),
        ("object.thickness", o.thickness),
        ("object.height", o.height),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(fe(f, format!("must be > 0 m, got {v}")));
        }
    }
    if !(o.gravity >= 0.0 && o.gravity.is_finite()) {
        return Err(fe(
            "object.gravity",
            format!("must be >= 0 m/s^2, got {}", o.gravity),
        ));
    }
    let vol = o.width * o.thickness * o.height;
    let density = match (o.mass, o.density) {
        (Some(_), Some(_)) => {
            return Err(fe(
                "object.mass",
                "give either mass or density, not both".into(),
            ))
        }
        (Some(m), None) if m > 0.0 && m.is_finite() => m / vol,
        (Some(m), None) => return Err(fe("object.mass", format!("must be > 0 kg, got {m}"))),
        (None, Some(d)) if d > 0.0 && d.is_finite() => d,
        (None, Some(d)) => {
            return Err(fe("object.density", format!("must be > 0 kg/m^3, got {d}")))
        }
        (None, None) => 1000.0,
    };
    if !(cfg.output.sample_interval > 0.0 && cfg.output.sample_interval.is_finite()) {
        return Err(fe(
            "output.sample_interval",
            format!("must be > 0 s, got {}", cfg.output.sample_interval),
        ));
    }
    let mesh = box_tets(
        o.width,
        o.thickness,
        o.height,
        o.mesh[0],
        o.mesh[1],
        o.mesh[2],
    )
    .map_err(|e| fe("object.mesh", e.to_string()))?;
    let (material, material_name) = resolve_material(&cfg.material, file, "material", base)
        .map_err(|e| fe("material", e.to_string()))?;
    let opts = ModelOptions {
        strain: o.strain,
        gravity: o.gravity,
        ..ModelOptions::default()
    };
    let model = FeModel::new(mesh, vec![material], vec![density], opts).map_err(|e| {
        Scene3dError::Model {
            file: file.to_string(),
            message: e.to_string(),
        }
    })?;
    let mut instruments = Vec::new();
    for (i, ic) in cfg.instruments.iter().enumerate() {
        if cfg.instruments[..i].iter().any(|o| o.name == ic.name) {
            return Err(fe(
                &format!("instruments[{i}].name"),
                format!("duplicate instrument name '{}'", ic.name),
            ));
        }
        let ierr = |source| Scene3dError::Instrument {
            file: file.to_string(),
            source,
        };
        let path = Path3::from_spec(&ic.name, &ic.path).map_err(ierr)?;
        let spec = ShapeSpec3 {
            shape: ic.shape,
            size: ic.size,
            radius: ic.radius,
            points: ic.points.clone(),
            segments: ic.segments.unwrap_or(24),
        };
        instruments.push(Instrument3::new(&ic.name, spec, path, ic.drives_kappa).map_err(ierr)?);
    }
    Ok(Scene3dSetup {
        file: file.to_string(),
        name: cfg.name,
        description: cfg.description,
        material_name,
        model,
        instruments,
        settings: cfg.scene,
        sample_interval: cfg.output.sample_interval,
        extra_instants: cfg.output.extra_instants,
    })
}

/// One node in contact (3D).
#[derive(Debug, Clone, PartialEq)]
pub struct Contact3 {
    pub node: usize,
    pub instrument: usize,
    /// Touched point and outward normal, instrument frame.
    pub q: Vector3<f64>,
    pub n: Vector3<f64>,
    pub onset: f64,
}

/// Everything a 3D scene run produces.
#[derive(Debug, Clone)]
pub struct Scene3dResult {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Bottom reaction, compressive positive (N, +z force of the fixed
    /// bottom on the object); 0 without a fixed bottom.
    pub bottom_force: Vec<f64>,
    /// Per sample, per instrument: [Fx, Fy, Fz, Mx, My, Mz], the force of
    /// the instrument on the object (N) and its moment about the reference
    /// point (N·m).
    pub instrument_forces: Vec<Vec<[f64; 6]>>,
    /// Per sample, per instrument: nodes in contact.
    pub contact_counts: Vec<Vec<usize>>,
    /// Per sample, per instrument: [x, y, z, rx, ry, rz].
    pub poses: Vec<Vec<[f64; 6]>>,
    /// (label, t, node positions) for "initial", "t=<s>", "final".
    pub snapshots: Vec<(String, f64, Vec<Vector3<f64>>)>,
    /// Per instrument: first onset, last loss (None: never lost / never touched).
    pub onset: Vec<Option<f64>>,
    pub loss: Vec<Option<f64>>,
    /// (t, node, instrument, onset?) events.
    pub events: Vec<(f64, usize, usize, bool)>,
    pub kappa_switch: Option<f64>,
    pub kappa_switches: usize,
    /// Largest depth of any node inside any instrument at a step end (m).
    pub max_penetration: f64,
    pub steps: usize,
    pub solves: usize,
    pub final_state: State,
    pub wall_time: f64,
}

fn contact_rows(
    cons: &mut ConstraintSet,
    c: &Contact3,
    inst: &Instrument3,
    x_ref: Vector3<f64>,
    g: usize,
) {
    for k in 0..3 {
        let path = Arc::clone(&inst.path);
        let q = c.q;
        let xr = x_ref[k];
        let traj = Trajectory::new(move |t| {
            let [x, v, a] = path.point_motion(&q, t);
            [x[k] - xr, v[k], a[k]]
        });
        cons.prescribe(c.node * 3 + k, traj, g);
    }
}

/// Rows: bottom (3 per node) first, then 3 per contact in order.
fn build(
    model: &FeModel<3>,
    fix_bottom: bool,
    contacts: &[Contact3],
    inst: &[Instrument3],
) -> (ConstraintSet, usize) {
    let mut cons = ConstraintSet::new();
    let gb = cons.group("bottom");
    if fix_bottom {
        for &n in model.mesh.node_set("bottom") {
            for k in 0..3 {
                cons.prescribe(n * 3 + k, Trajectory::constant(0.0), gb);
            }
        }
    }
    let nb = cons.len();
    let groups: Vec<usize> = inst
        .iter()
        .map(|i| cons.group(&format!("contact:{}", i.name)))
        .collect();
    for c in contacts {
        contact_rows(
            &mut cons,
            c,
            &inst[c.instrument],
            model.mesh.nodes[c.node],
            groups[c.instrument],
        );
    }
    (cons, nb)
}

/// Runs a 3D scene. `progress(fraction)` is called now and then.
pub fn run_scene3d(
    setup: &Scene3dSetup,
    mut progress: impl FnMut(f64),
) -> Result<Scene3dResult, Scene3dError> {
    let start = Instant::now();
    let s = &setup.settings;
    let instruments = &setup.instruments;
    let ni = instruments.len();
    let model = &setup.model;
    let t_end = s.duration;
    let nv = FeModel::<3>::NV;
    let mut state = State::rest(model.n_dofs(), model.n_elements(), nv);
    let f_ext = model.gravity_load();
    let mut contacts: Vec<Contact3> = Vec::new();
    let (mut cons, nb) = build(model, s.fix_bottom, &contacts, instruments);
    let mut solver = ImplicitSolver::new();
    let fixed: std::collections::HashSet<usize> = if s.fix_bottom {
        model.mesh.node_set("bottom").iter().copied().collect()
    } else {
        Default::default()
    };

    let mut events: Vec<f64> = instruments
        .iter()
        .flat_map(|i| i.path.kinks())
        .chain(setup.extra_instants.iter().copied())
        .filter(|&t| t > 0.0 && t < t_end)
        .collect();
    events.push(t_end);
    events.sort_by(|a, b| a.total_cmp(b));
    events.dedup_by(|a, b| (*a - *b).abs() < 1e-12);

    let tau_min = |kappa: Kappa| -> f64 {
        model
            .materials
            .iter()
            .flat_map(|m| {
                let e = m.branch_moduli();
                let c = m.branch_viscosities(kappa);
                [c[0] / e[0], c[1] / e[1]]
            })
            .fold(f64::INFINITY, f64::min)
    };
    let max_step = |kappa: Kappa| s.dt.unwrap_or_else(|| (tau_min(kappa) / 10.0).min(0.2));
    let mut h_max = max_step(Kappa::Loading);
    let mut h_cur = s.dt_min.min(h_max);
    let mut since_growth = 0usize;

    let pose_row = |t: f64| -> Vec<[f64; 6]> {
        instruments
            .iter()
            .map(|i| {
                let p = i.pose(t);
                [p.p.x, p.p.y, p.p.z, p.r.x, p.r.y, p.r.z]
            })
            .collect()
    };
    let mut snapshots = vec![("initial".to_string(), 0.0, model.positions(&state.u))];
    let mut res_t = vec![0.0];
    let mut res_fb = vec![0.0];
    let mut res_fi = vec![vec![[0.0; 6]; ni]];
    let mut res_cc = vec![vec![0usize; ni]];
    let mut res_pose = vec![pose_row(0.0)];
    let mut next_sample = 1usize;
    let (mut prev_t, mut prev_fb) = (0.0, 0.0);
    let mut prev_fi = vec![[0.0; 6]; ni];
    let mut prev_counts = vec![0usize; ni];
    let mut onset: Vec<Option<f64>> = vec![None; ni];
    let mut loss: Vec<Option<f64>> = vec![None; ni];
    let mut ev_log = Vec::new();
    let mut kappa_switch = None;
    let mut kappa_switches = 0usize;
    let mut had_driving = false;
    let mut max_pen: f64 = 0.0;
    let (mut steps, mut solves) = (0usize, 0usize);
    let mut ev_idx = 0usize;
    let mut last_progress = 0.0;

    while state.t < t_end - 1e-12 {
        let next_event = events[ev_idx];
        let h_try = h_cur.min(h_max);
        let remaining = next_event - state.t;
        let h = if (remaining - h_try).abs() <= 1e-9 * h_try {
            h_try
        } else if remaining < h_try || remaining - h_try < 1e-9 * h_max {
            remaining
        } else {
            h_try
        };
        let t1 = state.t + h;
        let mut released_now: Vec<usize> = Vec::new();
        let mut iter = 0usize;
        let (mut next, mult) = loop {
            iter += 1;
            let (next, rep) = solver
                .step(model, &cons, &state, h, &f_ext)
                .map_err(|source| Scene3dError::Solve { t: state.t, source })?;
            solves += 1;
            if !next.u.iter().all(|x| x.is_finite()) {
                return Err(Scene3dError::Diverged(t1));
            }
            let mult = rep.multipliers;
            if iter >= s.max_iterations {
                break (next, mult);
            }
            // 2. losses
            let before = contacts.len();
            let mut ci = 0usize;
            contacts.retain(|c| {
                let r = nb + 3 * ci;
                ci += 1;
                let f = Vector3::new(mult[r], mult[r + 1], mult[r + 2]);
                let n = instruments[c.instrument].pose(t1).rot * c.n;
                if f.dot(&n) < -s.release_force {
                    released_now.push(c.node);
                    ev_log.push((t1, c.node, c.instrument, false));
                    false
                } else {
                    true
                }
            });
            if contacts.len() != before {
                cons = build(model, s.fix_bottom, &contacts, instruments).0;
                continue;
            }
            // 3. onsets
            let pos = model.positions(&next.u);
            let mut in_contact = vec![false; model.mesh.n_nodes()];
            for c in &contacts {
                in_contact[c.node] = true;
            }
            let mut new_contacts = Vec::new();
            for (ii, inst) in instruments.iter().enumerate() {
                let pose = inst.pose(t1);
                let pose0 = inst.pose(state.t);
                let (bl, bh) = inst.aabb(t1);
                for (node, x) in pos.iter().enumerate() {
                    if in_contact[node] || fixed.contains(&node) || released_now.contains(&node) {
                        continue;
                    }
                    if (0..3).any(|k| x[k] < bl[k] || x[k] > bh[k]) {
                        continue;
                    }
                    let q = pose.inverse_apply(x);
                    if !inst.contains_local(&q, 0.0) {
                        continue;
                    }
                    let xp = model.mesh.nodes[node]
                        + Vector3::new(
                            state.u[node * 3],
                            state.u[node * 3 + 1],
                            state.u[node * 3 + 2],
                        );
                    let q_prev = pose0.inverse_apply(&xp);
                    let (qb, n) = inst
                        .entry_point(&q_prev, &q)
                        .unwrap_or_else(|| inst.project_local(&q));
                    in_contact[node] = true;
                    new_contacts.push(Contact3 {
                        node,
                        instrument: ii,
                        q: qb,
                        n,
                        onset: t1,
                    });
                }
            }
            if new_contacts.is_empty() {
                break (next, mult);
            }
            for c in &new_contacts {
                ev_log.push((t1, c.node, c.instrument, true));
                if onset[c.instrument].is_none() {
                    onset[c.instrument] = Some(t1);
                }
            }
            contacts.extend(new_contacts);
            cons = build(model, s.fix_bottom, &contacts, instruments).0;
        };
        steps += 1;
        let at_event = (t1 - next_event).abs() < 1e-9 * h.max(1e-12) || t1 >= next_event;
        next.t = if at_event { next_event } else { t1 };

        // forces and moments per instrument
        let mut fi = vec![[0.0; 6]; ni];
        let mut counts = vec![0usize; ni];
        for (ci, c) in contacts.iter().enumerate() {
            let r = nb + 3 * ci;
            let f = Vector3::new(mult[r], mult[r + 1], mult[r + 2]);
            let inst = &instruments[c.instrument];
            let arm = inst.pose(next.t).rot * c.q;
            let m = arm.cross(&f);
            let o = &mut fi[c.instrument];
            for k in 0..3 {
                o[k] += f[k];
                o[3 + k] += m[k];
            }
            counts[c.instrument] += 1;
        }
        let fb: f64 = mult[..nb].iter().skip(2).step_by(3).sum();
        for ii in 0..ni {
            if counts[ii] == 0 && prev_counts[ii] > 0 {
                loss[ii] = Some(next.t);
            } else if counts[ii] > 0 {
                loss[ii] = None;
            }
        }
        prev_counts.clone_from(&counts);
        let pos = model.positions(&next.u);
        for inst in instruments {
            let (bl, bh) = inst.aabb(next.t);
            for x in &pos {
                if (0..3).all(|k| x[k] >= bl[k] && x[k] <= bh[k]) {
                    max_pen = max_pen.max(inst.depth(x, next.t));
                }
            }
        }
        // κ (Eq. 4.5)
        let driving: Vec<&Contact3> = contacts
            .iter()
            .filter(|c| instruments[c.instrument].drives_kappa)
            .collect();
        if !driving.is_empty() {
            had_driving = true;
        }
        if s.switching && next.kappa == Kappa::Loading && had_driving {
            let switch = match s.kappa_rule {
                KappaRule::AllLost => driving.is_empty(),
                KappaRule::Unloading => {
                    driving.is_empty()
                        || driving.iter().all(|c| {
                            let inst = &instruments[c.instrument];
                            let [_, v, _] = inst.point_motion(&c.q, next.t);
                            v.dot(&(inst.pose(next.t).rot * c.n)) < 0.0
                        })
                }
            };
            if switch {
                next.kappa = Kappa::Unloading;
                kappa_switch = Some(next.t);
                kappa_switches += 1;
                h_max = max_step(Kappa::Unloading);
            }
        }
        // samples (linear interpolation between step ends)
        loop {
            let ts = next_sample as f64 * setup.sample_interval;
            if ts > next.t + 1e-12 || ts > t_end + 1e-12 {
                break;
            }
            let w = if next.t > prev_t {
                (ts - prev_t) / (next.t - prev_t)
            } else {
                1.0
            };
            res_t.push(ts);
            res_fb.push(prev_fb + w * (fb - prev_fb));
            res_fi.push(
                (0..ni)
                    .map(|i| {
                        std::array::from_fn(|k| prev_fi[i][k] + w * (fi[i][k] - prev_fi[i][k]))
                    })
                    .collect(),
            );
            res_cc.push(counts.clone());
            res_pose.push(pose_row(ts));
            next_sample += 1;
        }
        prev_t = next.t;
        prev_fb = fb;
        prev_fi = fi;
        state = next;
        since_growth += 1;
        if since_growth >= 2 && h_cur < h_max {
            h_cur = (2.0 * h_cur).min(h_max);
            since_growth = 0;
        }
        if at_event {
            let te = events[ev_idx];
            ev_idx = (ev_idx + 1).min(events.len() - 1);
            if setup.extra_instants.iter().any(|&x| (x - te).abs() < 1e-12) {
                snapshots.push((format!("t={te}"), te, model.positions(&state.u)));
            }
        }
        let frac = state.t / t_end;
        if frac - last_progress > 0.01 {
            progress(frac);
            last_progress = frac;
        }
    }
    if res_t.last().is_some_and(|&t| t < t_end - 1e-9) {
        res_t.push(t_end);
        res_fb.push(prev_fb);
        res_fi.push(prev_fi.clone());
        res_cc.push(res_cc.last().cloned().unwrap_or_default());
        res_pose.push(pose_row(t_end));
    }
    snapshots.push(("final".into(), t_end, model.positions(&state.u)));
    progress(1.0);
    Ok(Scene3dResult {
        t: res_t,
        bottom_force: res_fb,
        instrument_forces: res_fi,
        contact_counts: res_cc,
        poses: res_pose,
        snapshots,
        onset,
        loss,
        events: ev_log,
        kappa_switch,
        kappa_switches,
        max_penetration: max_pen,
        steps,
        solves,
        final_state: state,
        wall_time: start.elapsed().as_secs_f64(),
    })
}

/// A finished 3D scene run.
pub struct Scene3dRun {
    pub setup: Scene3dSetup,
    pub result: Scene3dResult,
    pub summary: Value,
}

/// Loads and runs a 3D scene file (no files written).
pub fn run_scene3d_file(path: &FsPath) -> Result<Scene3dRun, Scene3dError> {
    let setup = load_scene3d(path)?;
    let result = run_scene3d(&setup, |_| {})?;
    let summary = summary3d_json(&setup, &result);
    Ok(Scene3dRun {
        setup,
        result,
        summary,
    })
}

/// summary.json of a 3D run.
pub fn summary3d_json(setup: &Scene3dSetup, r: &Scene3dResult) -> Value {
    let per: Vec<Value> = setup
        .instruments
        .iter()
        .enumerate()
        .map(|(i, inst)| {
            let peak = r
                .instrument_forces
                .iter()
                .map(|f| (f[i][0].powi(2) + f[i][1].powi(2) + f[i][2].powi(2)).sqrt())
                .fold(0.0, f64::max);
            json!({"name": inst.name, "onset": r.onset[i], "loss": r.loss[i], "peak_force": peak})
        })
        .collect();
    json!({
        "name": setup.name,
        "description": setup.description,
        "file": setup.file,
        "dimension": 3,
        "material": setup.material_name,
        "nodes": setup.model.mesh.n_nodes(),
        "tetrahedra": setup.model.n_elements(),
        "instruments": setup.instruments.iter().map(|i| i.to_json()).collect::<Vec<_>>(),
        "contact": {
            "max_penetration": r.max_penetration,
            "kappa_switch": r.kappa_switch,
            "kappa_switches": r.kappa_switches,
            "per_instrument": per,
        },
        "results": {
            "peak_bottom_force": r.bottom_force.iter().copied().fold(0.0, f64::max),
            "steps": r.steps,
            "solves": r.solves,
            "wall_time": r.wall_time,
        }
    })
}

/// The instrument as a tetrahedral mesh (its fan tetrahedra) at time t.
pub fn instrument_mesh(inst: &Instrument3, t: f64) -> Result<Mesh<3>, crate::mesh::MeshError> {
    let pose = inst.pose(t);
    let mut nodes: Vec<Vector3<f64>> = inst.vertices.iter().map(|q| pose.apply(q)).collect();
    let c = nodes.len();
    nodes.push(pose.apply(&inst.center));
    let mut el = Vec::with_capacity(4 * inst.faces.len());
    for f in &inst.faces {
        // (a, b, d) is outward, so (a, d, b, c) with c inside is positive
        el.extend_from_slice(&[f[0], f[2], f[1], c]);
    }
    Mesh::new(nodes, el)
}

/// Writes summary.json, forces.csv (t, bottom_force, per instrument fx, fy,
/// fz, mx, my, mz, contacts), instruments.csv (t, per instrument x, y, z,
/// rx, ry, rz), and VTK files: object-<k>.vtu per snapshot (displacement
/// field) and instrument-<name>-<k>.vtu with object.pvd / instruments.pvd
/// time series. Every file is written whole (temp + rename).
pub fn write_scene3d_outputs(dir: &FsPath, run: &Scene3dRun) -> Result<Vec<PathBuf>, Scene3dError> {
    let werr = |path: &FsPath, message: String| Scene3dError::Write {
        path: path.display().to_string(),
        message,
    };
    std::fs::create_dir_all(dir).map_err(|e| werr(dir, e.to_string()))?;
    let wa = |name: &str, bytes: &[u8]| -> Result<PathBuf, Scene3dError> {
        write_atomic(dir, name, bytes).map_err(|e| werr(&dir.join(name), e.to_string()))
    };
    let r = &run.result;
    let inst = &run.setup.instruments;
    let mut out = Vec::new();
    let summary =
        serde_json::to_string_pretty(&run.summary).map_err(|e| werr(dir, e.to_string()))?;
    out.push(wa("summary.json", summary.as_bytes())?);
    let mut csv = String::from("t,bottom_force");
    let mut pcsv = String::from("t");
    for i in inst {
        for c in ["fx", "fy", "fz", "mx", "my", "mz", "contacts"] {
            csv.push_str(&format!(",{}_{c}", i.name));
        }
        for c in ["x", "y", "z", "rx", "ry", "rz"] {
            pcsv.push_str(&format!(",{}_{c}", i.name));
        }
    }
    csv.push('\n');
    pcsv.push('\n');
    for (k, &t) in r.t.iter().enumerate() {
        csv.push_str(&format!("{t},{}", r.bottom_force[k]));
        pcsv.push_str(&format!("{t}"));
        for i in 0..inst.len() {
            for v in r.instrument_forces[k][i] {
                csv.push_str(&format!(",{v}"));
            }
            csv.push_str(&format!(",{}", r.contact_counts[k][i]));
            for v in r.poses[k][i] {
                pcsv.push_str(&format!(",{v}"));
            }
        }
        csv.push('\n');
        pcsv.push('\n');
    }
    out.push(wa("forces.csv", csv.as_bytes())?);
    out.push(wa("instruments.csv", pcsv.as_bytes())?);
    // VTK (write_vtu adds the displacement field x − X): written under a
    // temporary name, then renamed.
    let vtk_atomic =
        |name: &str, f: &dyn Fn(&FsPath) -> Result<(), String>| -> Result<PathBuf, Scene3dError> {
            let path = dir.join(name);
            let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
            f(&tmp).map_err(|m| {
                let _ = std::fs::remove_file(&tmp);
                werr(&path, m)
            })?;
            std::fs::rename(&tmp, &path).map_err(|e| werr(&path, e.to_string()))?;
            Ok(path)
        };
    let mesh = &run.setup.model.mesh;
    let mut obj_series = Vec::new();
    let mut inst_series: Vec<Vec<(f64, PathBuf)>> = vec![Vec::new(); inst.len()];
    for (k, (_, t, pos)) in r.snapshots.iter().enumerate() {
        let name = format!("object-{k}.vtu");
        let p = vtk_atomic(&name, &|tmp| {
            crate::output::vtk::write_vtu(tmp, mesh, Some(pos), &[], &[]).map_err(|e| e.to_string())
        })?;
        obj_series.push((*t, PathBuf::from(&name)));
        out.push(p);
        for (i, ins) in inst.iter().enumerate() {
            let im = instrument_mesh(ins, *t).map_err(|e| werr(dir, e.to_string()))?;
            let name = format!("instrument-{}-{k}.vtu", ins.name);
            out.push(vtk_atomic(&name, &|tmp| {
                crate::output::vtk::write_vtu(tmp, &im, None, &[], &[]).map_err(|e| e.to_string())
            })?);
            inst_series[i].push((*t, PathBuf::from(name)));
        }
    }
    out.push(vtk_atomic("object.pvd", &|tmp| {
        crate::output::vtk::write_pvd(tmp, &obj_series).map_err(|e| e.to_string())
    })?);
    for (i, ins) in inst.iter().enumerate() {
        let name = format!("instrument-{}.pvd", ins.name);
        out.push(vtk_atomic(&name, &|tmp| {
            crate::output::vtk::write_pvd(tmp, &inst_series[i]).map_err(|e| e.to_string())
        })?);
    }
    Ok(out)
}
