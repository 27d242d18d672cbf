//! The trial file (TOML) and its resolution into model, protocol and
//! integrator settings. Every field: unit, valid range, default.

use crate::fem::{MassLumping, ModelOptions, StrainMeasure};
use crate::material::presets::Preset;
use crate::material::{FiveElement, MaterialPresets, PlaneMode, PresetError};
use crate::mesh::structured::DiagonalPattern;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use super::protocol::{IntegratorKind, IntegratorSettings, ProtocolSpec, PushMode};

/// A trial file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialConfig {
    /// Trial name (used in plot titles). Required.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    pub object: ObjectConfig,
    pub material: MaterialConfig,
    pub protocol: ProtocolSpec,
    #[serde(default)]
    pub integrator: IntegratorSettings,
    #[serde(default)]
    pub output: OutputConfig,
}

/// Object outline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectShape {
    /// A `width × height` rectangle meshed `mesh = [nx, ny]`.
    Rectangle,
    /// A closed polygon `outline` meshed by constrained Delaunay triangulation.
    Polygon,
    /// A mesh read from `mesh_file`: in 2D a `mesh.json` as rheograsp
    /// writes it (`nodes`, `elements`, optional `bottom`/`top` node ids) or a
    /// Gmsh MSH 4.1 file; in 3D a Gmsh MSH 4.1 tetrahedral file. Physical
    /// groups "bottom"/"top" name the fixed and pushed nodes (default: the
    /// nodes at the lowest / highest vertical coordinate).
    #[serde(alias = "mesh-file")]
    Mesh,
    /// 3D only: a `width × thickness × height` box (x, y, z; z up) of
    /// tetrahedra, `mesh = [nx, ny, nz]` cells of 6 tetrahedra each.
    Box,
}

/// `[object]`: geometry, mass and mesh of the object.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectConfig {
    /// Model dimension: 2 (default; the W×H face, thickness T) or 3
    /// (tetrahedra; x width, y thickness, z height, z up).
    #[serde(default = "default_dimension")]
    pub dimension: usize,
    /// "rectangle" (default, 2D), "polygon" (2D), "box" (3D) or "mesh".
    #[serde(default = "default_shape")]
    pub shape: ObjectShape,
    /// Width W (m), > 0. For a polygon, taken from its bounding box if absent.
    #[serde(default)]
    pub width: Option<f64>,
    /// Height H (m), > 0. For a polygon, taken from its bounding box if absent.
    #[serde(default)]
    pub height: Option<f64>,
    /// Thickness T (m), > 0: the 2D model's h (Eq. 3.5); the box's y extent
    /// in 3D. Required.
    pub thickness: f64,
    /// Mass (kg), > 0; density = mass / (area · thickness). Required.
    pub mass: f64,
    /// Divisions: rectangle [nx, ny], box [nx, ny, nz], each ≥ 1.
    /// Default [4, 4] (thesis 5.1) in 2D, [4, 2, 4] in 3D.
    #[serde(default)]
    pub mesh: Option<Vec<usize>>,
    /// Diagonal pattern of the rectangle's cells. Default "symmetric".
    #[serde(default)]
    pub pattern: DiagonalPattern,
    /// Polygon vertices [[x, y], …] (m), closed implicitly, origin at the
    /// bottom-left of the bounding box preferred.
    #[serde(default)]
    pub outline: Option<Vec<[f64; 2]>>,
    /// Mesh file for `shape = "mesh"` (relative to the trial file).
    #[serde(default)]
    pub mesh_file: Option<PathBuf>,
    /// Polygon meshing: maximum triangle area (m²), > 0. Default: area/64.
    #[serde(default)]
    pub max_area: Option<f64>,
    /// Polygon meshing: minimum angle (degrees), (0, 33]. Default 25.
    #[serde(default)]
    pub min_angle: Option<f64>,
    /// "strain" (plane strain, default, Eq. 3.3) or "stress".
    #[serde(default)]
    pub plane: PlaneMode,
    /// "lumped" (default) or "consistent" mass matrix.
    #[serde(default)]
    pub mass_matrix: MassLumping,
    /// "cauchy" (default, thesis 3.1), "green" (thesis 3.2) or
    /// "corotational".
    #[serde(default)]
    pub strain: StrainMeasure,
    /// Gravity (m/s²) along −y, ≥ 0. Default 0 (off, as in the protocol trials).
    #[serde(default)]
    pub gravity: f64,
}

fn default_shape() -> ObjectShape {
    ObjectShape::Rectangle
}

fn default_dimension() -> usize {
    2
}

impl ObjectConfig {
    /// The two divisions [nx, ny] of a 2D rectangle (error text if not 2D).
    pub fn divisions_2d(&self) -> Result<[usize; 2], String> {
        match self.divisions().as_slice() {
            [nx, ny] if *nx >= 1 && *ny >= 1 => Ok([*nx, *ny]),
            d => Err(format!("expected [nx, ny] with each >= 1, got {d:?}")),
        }
    }

    /// The divisions with their default for the dimension.
    pub fn divisions(&self) -> Vec<usize> {
        self.mesh.clone().unwrap_or_else(|| {
            if self.dimension == 3 {
                vec![4, 2, 4]
            } else {
                vec![4, 4]
            }
        })
    }
}

/// `[material]`: a preset name, a preset file, or inline values.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct MaterialConfig {
    /// Name of a shipped preset (`rheograsp materials`) or of a table in `file`.
    #[serde(default)]
    pub preset: Option<String>,
    /// A presets file (same format as config/materials.toml), relative to
    /// the trial file.
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// Inline values (all of gamma, E1, E2, c1, c2, c3; alpha1/2 default 0).
    #[serde(default)]
    pub gamma: Option<f64>,
    #[serde(default)]
    pub E1: Option<f64>,
    #[serde(default)]
    pub E2: Option<f64>,
    #[serde(default)]
    pub c1: Option<f64>,
    #[serde(default)]
    pub c2: Option<f64>,
    #[serde(default)]
    pub c3: Option<f64>,
    #[serde(default)]
    pub alpha1: Option<f64>,
    #[serde(default)]
    pub alpha2: Option<f64>,
}

/// `[output]`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Interval between rows of forces.csv (s), > 0. Default 0.1.
    #[serde(default = "default_sample")]
    pub sample_interval: f64,
    /// Extra instants (s) whose shapes go into shapes.json as "t=<value>".
    #[serde(default)]
    pub extra_instants: Vec<f64>,
}

fn default_sample() -> f64 {
    0.1
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            sample_interval: default_sample(),
            extra_instants: Vec::new(),
        }
    }
}

/// Errors in a trial file; each names the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    /// The file: unreadable, bad TOML (line and column), or a bad field.
    #[error(transparent)]
    File(#[from] crate::file_error::FileError),
    #[error("{file}: [material]: {source}")]
    Preset {
        file: String,
        #[source]
        source: PresetError,
    },
    #[error("{file}: mesh: {message}")]
    Mesh { file: String, message: String },
}

/// A trial with everything resolved: the parameters actually used.
#[derive(Debug, Clone)]
pub struct ResolvedTrial {
    pub file: String,
    /// Folder of the trial file (relative paths in it are resolved here).
    pub base: PathBuf,
    pub config: TrialConfig,
    pub material: FiveElement,
    /// Name of the preset used, or "inline".
    pub material_name: String,
    pub model_options: ModelOptions,
}

/// Reads and validates a trial file.
pub fn load_trial(path: &Path) -> Result<ResolvedTrial, TrialError> {
    let file = path.display().to_string();
    let config: TrialConfig = crate::file_error::load_toml(path)?;
    resolve(config, &file, path.parent().unwrap_or(Path::new(".")))
}

fn field_err(file: &str, field: &str, message: String) -> TrialError {
    TrialError::File(crate::file_error::FileError::Field {
        file: file.to_string(),
        field: field.to_string(),
        message,
    })
}

fn positive(file: &str, field: &str, v: f64, unit: &str) -> Result<(), TrialError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(field_err(
            file,
            field,
            format!("must be > 0 {unit}, got {v}"),
        ))
    }
}

/// Validates a parsed trial and resolves its material.
pub fn resolve(config: TrialConfig, file: &str, base: &Path) -> Result<ResolvedTrial, TrialError> {
    let o = &config.object;
    positive(file, "object.thickness", o.thickness, "m")?;
    positive(file, "object.mass", o.mass, "kg")?;
    if let Some(w) = o.width {
        positive(file, "object.width", w, "m")?;
    }
    if let Some(h) = o.height {
        positive(file, "object.height", h, "m")?;
    }
    if o.dimension != 2 && o.dimension != 3 {
        return Err(field_err(
            file,
            "object.dimension",
            format!("must be 2 or 3, got {}", o.dimension),
        ));
    }
    let dims_ok = match (o.dimension, o.shape) {
        (2, ObjectShape::Box) => Err("\"box\" is a 3D shape (set dimension = 3)"),
        (3, ObjectShape::Rectangle | ObjectShape::Polygon) => {
            Err("a 3D object is \"box\" or \"mesh\"")
        }
        _ => Ok(()),
    };
    dims_ok.map_err(|m| field_err(file, "object.shape", m.to_string()))?;
    let div = o.divisions();
    match o.shape {
        ObjectShape::Rectangle | ObjectShape::Box => {
            let want = o.dimension;
            if div.len() != want || div.contains(&0) {
                return Err(field_err(
                    file,
                    "object.mesh",
                    format!("expected {want} divisions, each >= 1, got {div:?}"),
                ));
            }
        }
        _ => {}
    }
    match o.shape {
        ObjectShape::Rectangle | ObjectShape::Box => {
            if o.width.is_none() {
                return Err(field_err(
                    file,
                    "object.width",
                    "missing (required for a rectangle)".into(),
                ));
            }
            if o.height.is_none() {
                return Err(field_err(
                    file,
                    "object.height",
                    "missing (required for a rectangle)".into(),
                ));
            }
        }
        ObjectShape::Mesh => {
            if o.mesh_file.is_none() {
                return Err(field_err(
                    file,
                    "object.mesh_file",
                    "missing (required for shape = \"mesh\")".into(),
                ));
            }
        }
        ObjectShape::Polygon => {
            if o.outline.as_ref().is_none_or(|p| p.len() < 3) {
                return Err(field_err(
                    file,
                    "object.outline",
                    "a polygon needs at least 3 vertices [[x, y], ...] (m)".into(),
                ));
            }
        }
    }
    if !(o.gravity >= 0.0 && o.gravity.is_finite()) {
        return Err(field_err(
            file,
            "object.gravity",
            format!("must be >= 0 m/s^2, got {}", o.gravity),
        ));
    }
    config
        .protocol
        .validate()
        .map_err(|(field, message)| field_err(file, &format!("protocol.{field}"), message))?;
    config
        .integrator
        .validate()
        .map_err(|(field, message)| field_err(file, &format!("integrator.{field}"), message))?;
    positive(
        file,
        "output.sample_interval",
        config.output.sample_interval,
        "s",
    )?;
    for (i, &t) in config.output.extra_instants.iter().enumerate() {
        if !(t >= 0.0 && t <= config.protocol.total_time()) {
            return Err(field_err(
                file,
                &format!("output.extra_instants[{i}]"),
                format!(
                    "{t} s lies outside the trial [0, {}] s",
                    config.protocol.total_time()
                ),
            ));
        }
    }
    let (material, material_name) = resolve_material(&config.material, file, base)?;
    let model_options = ModelOptions {
        thickness: o.thickness,
        plane: o.plane,
        strain: o.strain,
        mass: o.mass_matrix,
        gravity: o.gravity,
    };
    Ok(ResolvedTrial {
        base: base.to_path_buf(),
        file: file.to_string(),
        config,
        material,
        material_name,
        model_options,
    })
}

fn resolve_material(
    m: &MaterialConfig,
    file: &str,
    base: &Path,
) -> Result<(FiveElement, String), TrialError> {
    m.resolve(base).map_err(|e| match e {
        MaterialConfigError::Preset(source) => TrialError::Preset {
            file: file.to_string(),
            source,
        },
        MaterialConfigError::Field { field, message } => {
            field_err(file, &format!("material.{field}"), message)
        }
    })
}

/// Why a `[material]` table could not be resolved.
#[derive(Debug, thiserror::Error)]
pub enum MaterialConfigError {
    #[error(transparent)]
    Preset(#[from] PresetError),
    /// `field` is relative to the table (`gamma`, `preset`, ...).
    #[error("{field}: {message}")]
    Field {
        field: &'static str,
        message: String,
    },
}

impl MaterialConfig {
    /// The parameters and their name: a shipped preset, a preset from
    /// `file` (relative to `base`), or inline values (then named "inline").
    pub fn resolve(&self, base: &Path) -> Result<(FiveElement, String), MaterialConfigError> {
        let m = self;
        let inline = [m.gamma, m.E1, m.E2, m.c1, m.c2, m.c3];
        let any_inline =
            inline.iter().any(|v| v.is_some()) || m.alpha1.is_some() || m.alpha2.is_some();
        let preset: Option<Preset> = match (&m.file, &m.preset) {
            (Some(f), name) => {
                let path = base.join(f);
                let set = MaterialPresets::load(&path)?;
                Some(match name {
                    Some(n) => set.get(n)?.clone(),
                    None => set.single(&path.display().to_string())?.clone(),
                })
            }
            (None, Some(n)) => Some(MaterialPresets::shipped().get(n)?.clone()),
            (None, None) => None,
        };
        if let Some(p) = preset {
            if any_inline {
                return Err(MaterialConfigError::Field {
                    field: "preset",
                    message: "give either a preset/file or inline values, not both".into(),
                });
            }
            return Ok((p.params, p.name));
        }
        let names = ["gamma", "E1", "E2", "c1", "c2", "c3"];
        let mut vals = [0.0; 6];
        for (i, v) in inline.iter().enumerate() {
            vals[i] = v.ok_or_else(|| MaterialConfigError::Field {
                field: names[i],
                message: "missing (give `preset = \"name\"`, `file = \"...\"`, or all of gamma, E1, E2, c1, c2, c3)"
                    .into(),
            })?;
        }
        let p = FiveElement {
            gamma: vals[0],
            E1: vals[1],
            E2: vals[2],
            c1: vals[3],
            c2: vals[4],
            c3: vals[5],
            alpha1: m.alpha1.unwrap_or(0.0),
            alpha2: m.alpha2.unwrap_or(0.0),
        };
        p.validate().map_err(|e| MaterialConfigError::Field {
            field: e.field,
            message: e.to_string(),
        })?;
        Ok((p, "inline".to_string()))
    }
}
