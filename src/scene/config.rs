//! Scene files (TOML): an object (the trial's `[object]` and `[material]`
//! tables, or `[[layers]]`), any number of `[[instruments]]`, `[scene]`
//! settings and the trial's `[output]` table. See README-contact.md.

// SceneError carries the file name and the source error by value; it is
// only built on the (cold) error path.
#![allow(clippy::result_large_err)]

use crate::contact::instrument::{
    Instrument, InstrumentError, InstrumentPath, InstrumentShape, PathSpec, ShapeSpec,
};
use crate::contact::layers::{layered_rectangle, Layer, LayerError, LayerMode};
use crate::contact::remesh::RemeshOptions;
use crate::fem::{FeModel, ModelOptions};
use crate::material::{FiveElement, PresetError};
use crate::mesh::polygon::{mesh_polygon, Outline, PolygonMeshOptions};
use crate::mesh::structured::rectangle;
use crate::trial::config::{MaterialConfig, ObjectConfig, ObjectShape, OutputConfig};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use std::path::Path as FsPath;

pub use crate::contact::kappa::KappaRule;

/// `[scene]` of a 2D or 3D scene file: the run's time span, step ladder
/// and contact rules. One type for both dimensions; the last three fields
/// are 2D only (a 3D scene that sets them is rejected, naming the field).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSettings {
    /// Simulated time (s), > 0. Required in files; `Default` gives 1.
    pub duration: f64,
    /// Largest step (s), > 0. Default min(0.2, τ_min/10) per κ phase.
    #[serde(default)]
    pub dt: Option<f64>,
    /// First step (s), > 0, doubled every two steps up to dt. Default 1e-4.
    #[serde(default = "default_dt_min")]
    pub dt_min: f64,
    /// Fix every component of the "bottom" node set. Default true.
    #[serde(default = "yes")]
    pub fix_bottom: bool,
    /// Dual-moduli switching of κ by contact (Eq. 4.5). Default true; false
    /// keeps κ = +1 (loading viscosities c + α) throughout.
    #[serde(default = "yes")]
    pub switching: bool,
    /// "all-lost" (default, Eq. 4.5) or "unloading" (see [`KappaRule`]).
    #[serde(default)]
    pub kappa_rule: KappaRule,
    /// A contact is released when its normal force on the object is below
    /// −release_force (N, ≥ 0, finite; adhesive). Default 0.
    #[serde(default)]
    pub release_force: f64,
    /// Contact iterations per step (solve / release / onset), ≥ 2. Default 30.
    #[serde(default = "default_iter")]
    pub max_iterations: usize,
    /// 2D only. Layered objects: "separate" (default) or "conforming".
    #[serde(default)]
    pub layering: Option<LayerMode>,
    /// 2D only. Remeshing: "local" (split the touched boundary triangles,
    /// default, conserves the state exactly) or "global" (mesh the outline
    /// again).
    #[serde(default)]
    pub remesh_mode: Option<crate::contact::remesh::RemeshMode>,
    /// 2D only. Remeshing (global): largest triangle area (m²), > 0.
    /// Default: 1.5 × the mean element area of the current mesh.
    #[serde(default)]
    pub remesh_max_area: Option<f64>,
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

/// `[outline]`: a generated polygon outline for `object.shape = "polygon"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutlineConfig {
    /// "semicircle" (flat side on y = 0, x ∈ [−r, r]: the centre of the
    /// flat side at the origin of the object frame) or "circle" (centre
    /// `center`, default [0, r]: resting on y = 0 at x = 0). Outline
    /// coordinates given as `object.outline` are used as written.
    pub kind: OutlineKind,
    /// Radius (m), > 0.
    pub radius: f64,
    /// Segments of the curved part, ≥ 8. Default 64.
    #[serde(default = "default_outline_segments")]
    pub segments: usize,
    /// Circle centre [x, y] (m). Default [0, radius].
    #[serde(default)]
    pub center: Option<[f64; 2]>,
}

fn default_outline_segments() -> usize {
    64
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutlineKind {
    Semicircle,
    Circle,
}

/// `[[layers]]`, bottom to top.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerConfig {
    /// Layer name. Required.
    pub name: String,
    /// Height (m), > 0. Required.
    pub height: f64,
    /// Bottom coordinate (m); default: the top of the layer below (0 for the
    /// first). Given values must match it (no overlaps or gaps).
    #[serde(default)]
    pub y0: Option<f64>,
    /// Element rows, ≥ 1. Default object.mesh[1] × height / total height
    /// (rounded, ≥ 1).
    #[serde(default)]
    pub rows: Option<usize>,
    /// Density (kg/m³), > 0. Default object.mass / (W · H · T).
    #[serde(default)]
    pub density: Option<f64>,
    /// Material (same table as `[material]`). Required.
    pub material: MaterialConfig,
}

/// `[[instruments]]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstrumentConfig {
    /// Unique name. Required.
    pub name: String,
    /// "box", "ball", "capsule" or "polygon". Required.
    pub shape: InstrumentShape,
    /// Box width / height (m), > 0.
    #[serde(default)]
    pub width: Option<f64>,
    #[serde(default)]
    pub height: Option<f64>,
    /// Ball / capsule radius (m), > 0.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Capsule segment length (m), > 0.
    #[serde(default)]
    pub length: Option<f64>,
    /// Convex polygon vertices (m, local frame).
    #[serde(default)]
    pub points: Option<Vec<[f64; 2]>>,
    /// Polygon sides of curved shapes, ≥ 8. Default 48.
    #[serde(default)]
    pub segments: Option<usize>,
    /// Path of the reference point. Required.
    pub path: PathSpec,
    /// Whether its contacts drive κ. Default: true if it moves.
    #[serde(default)]
    pub drives_kappa: Option<bool>,
    /// Narrow-area contact: remesh at onset (4.2.2). Default false.
    #[serde(default)]
    pub remesh: bool,
    /// Contact law between this instrument and the object: a Coulomb
    /// friction coefficient μ (–, finite, ≥ 0; 0 = frictionless) or
    /// `"stick"` (the thesis's sticking contact, μ = ∞). Default `"stick"`.
    #[serde(default)]
    pub friction: Option<crate::contact::law::ContactLaw>,
}

/// A scene file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    /// Scene name. Required.
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub object: ObjectConfig,
    #[serde(default)]
    pub outline: Option<OutlineConfig>,
    /// Uniform material; required unless `[[layers]]` are given.
    #[serde(default)]
    pub material: Option<MaterialConfig>,
    #[serde(default)]
    pub layers: Vec<LayerConfig>,
    #[serde(default)]
    pub instruments: Vec<InstrumentConfig>,
    pub scene: SceneSettings,
    #[serde(default)]
    pub output: OutputConfig,
}

/// Errors in a scene file; each names the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file: unreadable, bad TOML (line and column), or a bad field.
    #[error(transparent)]
    File(#[from] crate::file_error::FileError),
    #[error("{file}: {source}")]
    Instrument {
        file: String,
        #[source]
        source: InstrumentError,
    },
    #[error("{file}: {source}")]
    Layers {
        file: String,
        #[source]
        source: LayerError,
    },
    #[error("{file}: {field}: {source}")]
    Preset {
        file: String,
        field: String,
        #[source]
        source: PresetError,
    },
    #[error("{file}: mesh: {message}")]
    Mesh { file: String, message: String },
    #[error("{file}: simulation failed: {source}")]
    Run {
        file: String,
        #[source]
        source: crate::world::WorldError,
    },
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

/// A resolved layer for summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct LayerInfo {
    pub name: String,
    pub y0: f64,
    pub height: f64,
    pub rows: usize,
    pub material: String,
    pub params: FiveElement,
    pub density: f64,
}

/// Everything needed to run a scene.
#[derive(Debug, Clone)]
pub struct SceneSetup {
    pub file: String,
    pub config: Option<SceneConfig>,
    pub name: String,
    pub model: FeModel<2>,
    pub instruments: Vec<Instrument>,
    /// Layer interface node pairs (separate layering).
    pub interface_pairs: Vec<(usize, usize)>,
    pub layers: Vec<LayerInfo>,
    pub material_name: String,
    pub settings: SceneSettings,
    pub remesh: RemeshOptions,
    /// Interval of the samples (s), > 0.
    pub sample_interval: f64,
    /// Instants whose shapes are kept (s).
    pub extra_instants: Vec<f64>,
}

impl SceneSettings {
    /// Checks the documented ranges; (field, message) on error, the field
    /// named as in the file (`scene.dt`).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let pos = |f: &str, v: f64, unit: &str| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err((format!("scene.{f}"), format!("must be > 0 {unit}, got {v}")))
            }
        };
        pos("duration", self.duration, "s")?;
        if let Some(dt) = self.dt {
            pos("dt", dt, "s")?;
        }
        pos("dt_min", self.dt_min, "s")?;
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
        if let Some(a) = self.remesh_max_area {
            pos("remesh_max_area", a, "m²")?;
        }
        Ok(())
    }

    /// Rejects the 2D-only fields (for a 3D scene).
    pub fn reject_2d_only(&self) -> Result<(), (String, String)> {
        let given = [
            ("layering", self.layering.is_some()),
            ("remesh_mode", self.remesh_mode.is_some()),
            ("remesh_max_area", self.remesh_max_area.is_some()),
        ];
        match given.iter().find(|(_, g)| *g) {
            Some((f, _)) => Err((
                format!("scene.{f}"),
                "is 2D only (3D layered objects use per-element materials; there is no 3D \
                 remeshing)"
                    .into(),
            )),
            None => Ok(()),
        }
    }

    /// The layering mode (default "separate").
    pub fn layering(&self) -> LayerMode {
        self.layering.unwrap_or(LayerMode::Separate)
    }

    /// The scenario parameters of a run with these settings.
    pub fn params(
        &self,
        sample_interval: f64,
        extra_instants: &[f64],
        remesh: RemeshOptions,
    ) -> crate::scenario::scene::SceneParams {
        crate::scenario::scene::SceneParams {
            duration: self.duration,
            dt: self.dt,
            dt_min: self.dt_min,
            fix_bottom: self.fix_bottom,
            switching: self.switching,
            kappa_rule: self.kappa_rule,
            release_force: self.release_force,
            max_iterations: self.max_iterations,
            sample_interval,
            extra_instants: extra_instants.to_vec(),
            remesh,
        }
    }
}

impl Default for SceneSettings {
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
            layering: None,
            remesh_mode: None,
            remesh_max_area: None,
        }
    }
}

impl SceneSetup {
    /// The scenario parameters of this scene.
    pub fn params(&self) -> crate::scenario::scene::SceneParams {
        self.settings.params(
            self.sample_interval,
            &self.extra_instants,
            self.remesh.clone(),
        )
    }
}

/// Resolves a `[material]`-style table: shipped preset, preset file
/// (relative to `base`) or inline values.
pub fn resolve_material(
    m: &MaterialConfig,
    file: &str,
    field: &str,
    base: &FsPath,
) -> Result<(FiveElement, String), SceneError> {
    use crate::trial::config::MaterialConfigError;
    m.resolve(base).map_err(|e| match e {
        MaterialConfigError::Preset(source) => SceneError::Preset {
            file: file.to_string(),
            field: field.to_string(),
            source,
        },
        MaterialConfigError::Field { field: f, message } => {
            SceneError::File(crate::file_error::FileError::Field {
                file: file.to_string(),
                field: format!("{field}.{f}"),
                message,
            })
        }
    })
}

/// Reads and resolves a scene file.
pub fn load_scene(path: &FsPath) -> Result<SceneSetup, SceneError> {
    let file = path.display().to_string();
    let config: SceneConfig = crate::file_error::load_toml(path)?;
    resolve_scene(config, &file, path.parent().unwrap_or(FsPath::new(".")))
}

/// Validates a parsed scene and builds its model and instruments.
pub fn resolve_scene(
    config: SceneConfig,
    file: &str,
    base: &FsPath,
) -> Result<SceneSetup, SceneError> {
    let fe = |field: &str, message: String| {
        SceneError::File(crate::file_error::FileError::Field {
            file: file.to_string(),
            field: field.to_string(),
            message,
        })
    };
    let mesh_err = |message: String| SceneError::Mesh {
        file: file.to_string(),
        message,
    };
    config.scene.validate().map_err(|(f, m)| fe(&f, m))?;
    let o = &config.object;
    for (f, v) in [("object.thickness", o.thickness), ("object.mass", o.mass)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(fe(f, format!("must be > 0, got {v}")));
        }
    }
    if !(o.gravity >= 0.0 && o.gravity.is_finite()) {
        return Err(fe(
            "object.gravity",
            format!("must be >= 0 m/s^2, got {}", o.gravity),
        ));
    }
    let si = config.output.sample_interval;
    if si.is_nan() || si <= 0.0 || si.is_infinite() {
        return Err(fe("output.sample_interval", "must be > 0 s".into()));
    }
    let options = ModelOptions {
        thickness: o.thickness,
        plane: o.plane,
        strain: o.strain,
        mass: o.mass_matrix,
        gravity: o.gravity,
    };
    let mut pairs = Vec::new();
    let mut layers_info = Vec::new();
    let material_name;
    let model = if !config.layers.is_empty() {
        if config.material.is_some() {
            return Err(fe(
                "material",
                "give either [material] or [[layers]], not both".into(),
            ));
        }
        if o.shape != ObjectShape::Rectangle {
            return Err(fe(
                "object.shape",
                "layered objects must be rectangles".into(),
            ));
        }
        let w = o
            .width
            .ok_or_else(|| fe("object.width", "missing (m)".into()))?;
        let total: f64 = config.layers.iter().map(|l| l.height).sum();
        if let Some(h) = o.height {
            if (h - total).abs() > 1e-9 * h {
                return Err(fe(
                    "object.height",
                    format!("{h} m differs from the sum of the layer heights {total} m"),
                ));
            }
        }
        let density = o.mass / (w * total * o.thickness);
        let div = o.divisions_2d().map_err(|m| fe("object.mesh", m))?;
        let mut layers = Vec::new();
        let mut y = 0.0;
        for (i, l) in config.layers.iter().enumerate() {
            let (mat, name) =
                resolve_material(&l.material, file, &format!("layers[{i}].material"), base)?;
            let rows = l
                .rows
                .unwrap_or_else(|| ((div[1] as f64 * l.height / total).round() as usize).max(1));
            let y0 = l.y0.unwrap_or(y);
            layers.push(Layer {
                name: l.name.clone(),
                y0,
                height: l.height,
                rows,
                material: mat,
                density: l.density.unwrap_or(density),
                material_name: name.clone(),
            });
            y = y0 + l.height;
        }
        let lo = layered_rectangle(w, div[0], &layers, o.pattern, config.scene.layering())
            .map_err(|source| SceneError::Layers {
                file: file.to_string(),
                source,
            })?;
        pairs = lo.interface_pairs.clone();
        layers_info = layers
            .iter()
            .map(|l| LayerInfo {
                name: l.name.clone(),
                y0: l.y0,
                height: l.height,
                rows: l.rows,
                material: l.material_name.clone(),
                params: l.material,
                density: l.density,
            })
            .collect();
        material_name = "layered".to_string();
        FeModel::new(lo.mesh, lo.materials, lo.densities, options)
            .map_err(|e| mesh_err(e.to_string()))?
    } else {
        let m = config
            .material
            .as_ref()
            .ok_or_else(|| fe("material", "missing: give [material] or [[layers]]".into()))?;
        let (mat, name) = resolve_material(m, file, "material", base)?;
        material_name = name;
        let mesh = match o.shape {
            ObjectShape::Box => {
                return Err(fe(
                    "object.shape",
                    "\"box\" is a 3D shape; 2D scenes use rectangle, polygon or mesh".into(),
                ))
            }
            ObjectShape::Mesh => {
                let rel = o.mesh_file.as_ref().ok_or_else(|| {
                    fe(
                        "object.mesh_file",
                        "missing (required for shape = \"mesh\")".into(),
                    )
                })?;
                crate::trial::load_mesh_file(&base.join(rel)).map_err(mesh_err)?
            }
            ObjectShape::Rectangle => {
                let w = o
                    .width
                    .ok_or_else(|| fe("object.width", "missing (m)".into()))?;
                let h = o
                    .height
                    .ok_or_else(|| fe("object.height", "missing (m)".into()))?;
                let div = o.divisions_2d().map_err(|m| fe("object.mesh", m))?;
                rectangle(w, h, div[0], div[1], o.pattern).map_err(|e| mesh_err(e.to_string()))?
            }
            ObjectShape::Polygon => {
                let outline = match (&o.outline, &config.outline) {
                    (Some(p), None) => Outline::from_points(p)
                        .map_err(|e| fe("object.outline", e.to_string()))?,
                    (None, Some(g)) => {
                        if !(g.radius > 0.0 && g.radius.is_finite()) {
                            return Err(fe("outline.radius", format!("must be > 0 m, got {}", g.radius)));
                        }
                        if g.segments < 8 {
                            return Err(fe("outline.segments", format!("must be >= 8, got {}", g.segments)));
                        }
                        match g.kind {
                            // object frame: flat side on y = 0, centre of the
                            // flat side at the origin (as documented)
                            OutlineKind::Semicircle => Outline::semicircle(g.radius, g.segments)
                                .map(|mut o| {
                                    for p in &mut o.points {
                                        p.x -= g.radius;
                                    }
                                    o
                                }),
                            OutlineKind::Circle => {
                                let c = g.center.unwrap_or([0.0, g.radius]);
                                Outline::circle(Vector2::new(c[0], c[1]), g.radius, g.segments)
                            }
                        }
                        .map_err(|e| fe("outline", e.to_string()))?
                    }
                    _ => {
                        return Err(fe(
                            "object.outline",
                            "a polygon object needs exactly one of object.outline = [[x, y], ...] or an [outline] table".into(),
                        ))
                    }
                };
                let area = outline.area();
                let opts = PolygonMeshOptions {
                    max_area: Some(o.max_area.unwrap_or(area / 64.0)),
                    min_angle_deg: o.min_angle.unwrap_or(25.0),
                    ..Default::default()
                };
                mesh_polygon(&outline, &opts).map_err(|e| mesh_err(e.to_string()))?
            }
        };
        let density = o.mass / (mesh.measure() * o.thickness);
        FeModel::new(mesh, vec![mat], vec![density], options)
            .map_err(|e| mesh_err(e.to_string()))?
    };
    let mut instruments: Vec<Instrument> = Vec::new();
    for ic in &config.instruments {
        if instruments.iter().any(|i| i.name == ic.name) {
            return Err(fe(
                "instruments.name",
                format!("'{}' is used twice", ic.name),
            ));
        }
        let spec = ShapeSpec {
            shape: ic.shape,
            width: ic.width,
            height: ic.height,
            radius: ic.radius,
            length: ic.length,
            points: ic.points.clone(),
            segments: ic
                .segments
                .unwrap_or(crate::contact::instrument::DEFAULT_SEGMENTS),
        };
        let ierr = |source| SceneError::Instrument {
            file: file.to_string(),
            source,
        };
        if let Some(law) = ic.friction {
            law.validate().map_err(|e| {
                fe(
                    "instruments.friction",
                    format!("instrument '{}': {e}", ic.name),
                )
            })?;
        }
        let path = InstrumentPath::from_spec(&ic.name, &ic.path).map_err(ierr)?;
        instruments.push({
            let inst =
                Instrument::new(&ic.name, spec, path, ic.drives_kappa, ic.remesh).map_err(ierr)?;
            match ic.friction {
                Some(law) => inst.with_contact_law(law),
                None => inst,
            }
        });
    }
    if config.scene.fix_bottom && model.mesh.node_set("bottom").is_empty() {
        return Err(fe(
            "scene.fix_bottom",
            "the object has no bottom nodes".into(),
        ));
    }
    for (i, &t) in config.output.extra_instants.iter().enumerate() {
        if !(t >= 0.0 && t <= config.scene.duration) {
            return Err(fe(
                &format!("output.extra_instants[{i}]"),
                format!("{t} s lies outside [0, {}] s", config.scene.duration),
            ));
        }
    }
    let remesh = RemeshOptions {
        mode: config.scene.remesh_mode.unwrap_or_default(),
        max_area: config.scene.remesh_max_area,
        min_angle_deg: o.min_angle.unwrap_or(25.0),
        ..Default::default()
    };
    Ok(SceneSetup {
        file: file.to_string(),
        name: config.name.clone(),
        model,
        instruments,
        interface_pairs: pairs,
        layers: layers_info,
        material_name,
        settings: config.scene.clone(),
        remesh,
        sample_interval: config.output.sample_interval,
        extra_instants: config.output.extra_instants.clone(),
        config: Some(config),
    })
}
