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
//! κ (Eq. 4.5): [`KappaRule`](super::config::KappaRule) as in 2D.

#![allow(clippy::result_large_err)]

use super::config::{resolve_material, SceneSettings};
use crate::contact::instrument::InstrumentError;
use crate::contact::instrument3d::{
    Instrument3, InstrumentPath3, InstrumentShape3, PathSpec3, ShapeSpec3,
};
use crate::fem::{FeModel, ModelOptions, StrainMeasure};
use crate::mesh::box3d::box_tets;
use crate::mesh::Mesh;
use crate::scenario::scene::{run_contact_scene_observed, ContactRun, SceneParams};
use crate::trial::config::{MaterialConfig, OutputConfig};
use crate::trial::output::write_atomic;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::{Path as FsPath, PathBuf};

/// Errors of a 3D scene (file, field, run, output).
#[derive(Debug, thiserror::Error)]
pub enum Scene3dError {
    /// The file: unreadable, bad TOML (line and column), or a bad field.
    #[error(transparent)]
    File(#[from] crate::file_error::FileError),
    #[error("{file}: {source}")]
    Instrument {
        file: String,
        #[source]
        source: InstrumentError,
    },
    #[error("{file}: model: {message}")]
    Model { file: String, message: String },
    #[error("simulation failed: {0}")]
    World(#[from] crate::world::WorldError),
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
    pub shape: InstrumentShape3,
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
    /// Contact law between this instrument and the object: a Coulomb
    /// friction coefficient μ (–, finite, ≥ 0; 0 = frictionless) or
    /// `"stick"` (the thesis's sticking contact, μ = ∞). Default `"stick"`.
    #[serde(default)]
    pub friction: Option<crate::contact::law::ContactLaw>,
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
    pub scene: SceneSettings,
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
    pub settings: SceneSettings,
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
        settings: SceneSettings,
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
    let v: toml::Table = crate::file_error::load_toml(path)?;
    Ok(v.get("dimension").and_then(|d| d.as_integer()) == Some(3))
}

/// Loads and resolves a 3D scene file (material presets/files relative to it).
pub fn load_scene3d(path: &FsPath) -> Result<Scene3dSetup, Scene3dError> {
    let file = path.display().to_string();
    let cfg: Scene3dConfig = crate::file_error::load_toml(path)?;
    let base = path.parent().unwrap_or(FsPath::new("."));
    resolve_scene3d(cfg, &file, base)
}

/// Resolves a parsed 3D scene.
pub fn resolve_scene3d(
    cfg: Scene3dConfig,
    file: &str,
    base: &FsPath,
) -> Result<Scene3dSetup, Scene3dError> {
    let fe = |field: &str, message: String| {
        Scene3dError::File(crate::file_error::FileError::Field {
            file: file.to_string(),
            field: field.to_string(),
            message,
        })
    };
    if cfg.dimension != 3 {
        return Err(fe(
            "dimension",
            format!("must be 3 for a 3D scene, got {}", cfg.dimension),
        ));
    }
    cfg.scene.validate().map_err(|(f, m)| fe(&f, m))?;
    cfg.scene.reject_2d_only().map_err(|(f, m)| fe(&f, m))?;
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
        let path = InstrumentPath3::from_spec(&ic.name, &ic.path).map_err(ierr)?;
        let spec = ShapeSpec3 {
            shape: ic.shape,
            size: ic.size,
            radius: ic.radius,
            points: ic.points.clone(),
            segments: ic.segments.unwrap_or(24),
        };
        if let Some(law) = ic.friction {
            law.validate()
                .map_err(|e| fe(&format!("instruments[{i}].friction"), e.to_string()))?;
        }
        let mut inst = Instrument3::new(&ic.name, spec, path, ic.drives_kappa).map_err(ierr)?;
        if let Some(law) = ic.friction {
            inst = inst.with_contact_law(law);
        }
        instruments.push(inst);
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
pub type Contact3 = crate::contact::contacts::Contact<3>;

/// Everything a 3D scene run produces (rows [Fx, Fy, Fz, Mx, My, Mz] and
/// poses [x, y, z, rx, ry, rz]; see [`ContactRun`]).
pub type Scene3dResult = ContactRun<3>;

impl Scene3dSetup {
    /// The scenario parameters of this scene (no remeshing in 3D).
    pub fn params(&self) -> SceneParams {
        self.settings.params(
            self.sample_interval,
            &self.extra_instants,
            Default::default(),
        )
    }
}

/// Runs a 3D scene. `progress(fraction)` is called now and then.
pub fn run_scene3d(
    setup: &Scene3dSetup,
    progress: impl FnMut(f64),
) -> Result<Scene3dResult, Scene3dError> {
    run_scene3d_observed(setup, progress, &mut ())
}

/// [`run_scene3d`] with an observer of every step (a ROS 2 bag).
pub fn run_scene3d_observed(
    setup: &Scene3dSetup,
    progress: impl FnMut(f64),
    observer: &mut impl crate::scenario::observe::ScenarioObserver<3>,
) -> Result<Scene3dResult, Scene3dError> {
    Ok(run_contact_scene_observed(
        &setup.model,
        &setup.instruments,
        &[],
        &setup.params(),
        progress,
        observer,
    )?)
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
/// rx, ry, rz), forces.svg (bottom force and each instrument's |F| over
/// time), and VTK files: object-<k>.vtu per snapshot (displacement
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
            for v in &r.instrument_forces[k][i] {
                csv.push_str(&format!(",{v}"));
            }
            csv.push_str(&format!(",{}", r.contact_counts[k][i]));
            for v in &r.poses[k][i] {
                pcsv.push_str(&format!(",{v}"));
            }
        }
        csv.push('\n');
        pcsv.push('\n');
    }
    out.push(wa("forces.csv", csv.as_bytes())?);
    out.push(wa("instruments.csv", pcsv.as_bytes())?);
    // forces.svg: bottom force and each instrument's force magnitude
    let mut series = vec![crate::output::plot::Series::line(
        "bottom (fixed nodes)",
        r.t.clone(),
        r.bottom_force.clone(),
    )];
    for (i, ins) in inst.iter().enumerate() {
        let mag: Vec<f64> = r
            .instrument_forces
            .iter()
            .map(|f| (f[i][0].powi(2) + f[i][1].powi(2) + f[i][2].powi(2)).sqrt())
            .collect();
        series.push(crate::output::plot::Series::line(
            format!("{} |F|", ins.name),
            r.t.clone(),
            mag,
        ));
    }
    let plot = crate::output::plot::LinePlot {
        title: format!("{}: contact forces", run.setup.name),
        x_label: "time (s)".into(),
        y_label: "force (N)".into(),
        series,
        vertical_bands: vec![],
        log_y: false,
    };
    let svg = dir.join("forces.svg");
    crate::output::plot::write_line_plot(&svg, &plot).map_err(|e| werr(&svg, e.to_string()))?;
    out.push(svg);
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
    for (k, snap) in r.snapshots.iter().enumerate() {
        let t = &snap.t;
        let name = format!("object-{k}.vtu");
        let p = vtk_atomic(&name, &|tmp| {
            crate::output::vtk::write_vtu(tmp, mesh, Some(&snap.positions), &[], &[])
                .map_err(|e| e.to_string())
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
