//! Grasp trial files (TOML): `[scene]` (hand, base pose, mode, step,
//! `[scene.object]`, `[scene.table]`, `[scene.friction]`), `[[script]]`
//! (timed steps) and `[output]`. Every field documents its unit, range and
//! default; [`GraspTrialConfig::validate`] checks them and names the field.
//! See config/grasp/ for shipped trials.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// A whole grasp trial file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspTrialConfig {
    /// Trial name (summary.json). Default "grasp".
    #[serde(default = "default_name")]
    pub name: String,
    /// Free text. Default "".
    #[serde(default)]
    pub description: String,
    /// The scene. Required.
    pub scene: SceneConfig,
    /// Timed steps, run in order. At least one.
    #[serde(default)]
    pub script: Vec<ScriptStepConfig>,
    /// Sampling of the outputs.
    #[serde(default)]
    pub output: GraspOutputConfig,
}

fn default_name() -> String {
    "grasp".into()
}

/// Simulation mode of the hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeConfig {
    /// Ideal position control, no rapier dynamics (default).
    #[default]
    Kinematic,
    /// rapier3d multibody with effort-limited joint servos.
    Dynamic,
}

/// `[scene]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    /// URDF file of the hand, relative to the trial file. Required.
    pub hand: PathBuf,
    /// Hand base (root link) position in the world at t = 0 (m). Default [0, 0, 0].
    #[serde(default)]
    pub base_xyz: [f64; 3],
    /// Hand base orientation, roll-pitch-yaw (rad, URDF convention: R =
    /// Rz(yaw) Ry(pitch) Rx(roll)). Default [0, 0, 0].
    #[serde(default)]
    pub base_rpy: [f64; 3],
    /// "kinematic" (default) or "dynamic".
    #[serde(default)]
    pub mode: ModeConfig,
    /// Physics step h (s), in (0, 0.05]. Default 0.002.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Initial joint values by name (m or rad; clamped to the limits; mimic
    /// joints follow their leader). Default: every joint at 0 clamped.
    #[serde(default)]
    pub initial_joints: BTreeMap<String, f64>,
    /// Joints a `gripper` command drives. Default: every actuated joint.
    #[serde(default)]
    pub gripper_joints: Option<Vec<String>>,
    /// Joint servo bandwidth (Hz), > 0 (dynamic mode). Default 25.
    #[serde(default = "default_bandwidth")]
    pub servo_bandwidth: f64,
    /// The object. Required.
    pub object: ObjectConfig,
    /// The table under the object.
    #[serde(default)]
    pub table: TableConfig,
    /// Friction coefficients.
    #[serde(default)]
    pub friction: FrictionConfig,
}

fn default_dt() -> f64 {
    0.002
}
fn default_bandwidth() -> f64 {
    25.0
}

/// Object shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectShape {
    /// 2D: a disc of `radius`.
    Disc,
    /// 2D: a `width × height` rectangle.
    Rectangle,
    /// 2D: a half disc of `radius`, flat side down (thesis Fig. 4.3).
    Semicircle,
    /// 3D: a box of `size` = [x, y, z] (m), 6 tetrahedra per cell.
    Box,
    /// 2D or 3D: a Gmsh file `mesh_file` (2D: .msh v2 triangles; 3D: .msh
    /// tetrahedra), coordinates in m, placed as it is written and then
    /// moved so that its lowest point's centre sits at `position`.
    Mesh,
}

/// `[scene.object]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectConfig {
    /// 2 (a slab in the hand's closing plane) or 3. Default 2.
    #[serde(default = "two")]
    pub dimension: usize,
    /// "disc", "rectangle", "semicircle" (2D), "box" (3D) or "mesh". Required.
    pub shape: ObjectShape,
    /// Disc / semicircle radius (m), > 0.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Rectangle width along the plane's u axis (m), > 0.
    #[serde(default)]
    pub width: Option<f64>,
    /// Rectangle height (m), > 0.
    #[serde(default)]
    pub height: Option<f64>,
    /// Box full extents [x, y, z] (m), each > 0.
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// Mesh file (relative to the trial file).
    #[serde(default)]
    pub mesh_file: Option<PathBuf>,
    /// Rectangle divisions [nu, nv] (2D) or box cells [nx, ny, nz] (3D),
    /// each ≥ 1. Default [8, 8] / [8, 4, 8].
    #[serde(default)]
    pub cells: Option<Vec<usize>>,
    /// Largest triangle area of a disc / semicircle mesh (m²), > 0.
    /// Default area / 150.
    #[serde(default)]
    pub max_area: Option<f64>,
    /// Outline segments of a disc / semicircle, ≥ 8. Default 48.
    #[serde(default = "default_segments")]
    pub segments: usize,
    /// Material preset name (config/materials.toml, `rheograsp
    /// materials`). Required.
    pub material: String,
    /// A second preset for the part above `split_height` (two materials,
    /// Fig. 4.3). Default none.
    #[serde(default)]
    pub material_top: Option<String>,
    /// Height above the object's bottom (m, > 0) where `material_top`
    /// begins (element centroids above it). Required with `material_top`.
    #[serde(default)]
    pub split_height: Option<f64>,
    /// Density (kg/m³), > 0. Default 1250 (a sweets material: 52.43 g in
    /// 58 × 59.5 × 12 mm, Table 6.2).
    #[serde(default = "default_density")]
    pub density: f64,
    /// Thickness of a 2D object across the plane (m), > 0 (the plane-strain
    /// model carries it: forces are those on the whole thickness, N).
    /// Default 0.012.
    #[serde(default = "default_thickness")]
    pub thickness: f64,
    /// World position (m) of the centre of the object's bottom at t = 0
    /// (2D: projected into the plane). Default [0, 0, table.top].
    #[serde(default)]
    pub position: Option<[f64; 3]>,
    /// Gravity (m/s², along −z), ≥ 0. Default 9.81.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// The 2D object's plane (required for dimension = 2).
    #[serde(default)]
    pub plane: Option<PlaneConfig>,
}

fn two() -> usize {
    2
}
fn default_segments() -> usize {
    48
}
fn default_density() -> f64 {
    1250.0
}
fn default_thickness() -> f64 {
    0.012
}
fn default_gravity() -> f64 {
    9.81
}

/// `[scene.object.plane]`: the hand's closing plane, vertical.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneConfig {
    /// A point of the plane (m, world). Default [0, 0, 0].
    #[serde(default)]
    pub point: [f64; 3],
    /// Plane normal (world), horizontal (n·z = 0). Required.
    pub normal: [f64; 3],
    /// In-plane horizontal axis u (world; its component along the normal
    /// is removed), with normal × u = +z so that world z up is the 2D
    /// vertical axis (the World's component 1). Required.
    pub u: [f64; 3],
}

/// `[scene.table]`: a static box under the object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableConfig {
    /// Height of the table top (m, world z). Default 0.
    #[serde(default)]
    pub top: f64,
    /// Table extent along x and y (m), each > 0. Default [0.4, 0.4].
    #[serde(default = "default_table_size")]
    pub size: [f64; 2],
    /// Table thickness (m), > 0. Default 0.02.
    #[serde(default = "default_table_thickness")]
    pub thickness: f64,
}

impl Default for TableConfig {
    fn default() -> Self {
        TableConfig {
            top: 0.0,
            size: default_table_size(),
            thickness: default_table_thickness(),
        }
    }
}

fn default_table_size() -> [f64; 2] {
    [0.4, 0.4]
}
fn default_table_thickness() -> f64 {
    0.02
}

/// A friction coefficient: a number μ ≥ 0 (Coulomb) or "stick".
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MuConfig {
    Coulomb(f64),
    Word(String),
}

impl Default for MuConfig {
    fn default() -> Self {
        MuConfig::Word("stick".into())
    }
}

impl MuConfig {
    /// `None` = stick, `Some(μ)` = Coulomb.
    pub fn resolve(&self) -> Result<Option<f64>, String> {
        match self {
            MuConfig::Coulomb(m) if *m >= 0.0 && m.is_finite() => Ok(Some(*m)),
            MuConfig::Coulomb(m) => Err(format!("μ = {m}: expected ≥ 0 or \"stick\"")),
            MuConfig::Word(w) if w == "stick" => Ok(None),
            MuConfig::Word(w) => Err(format!("\"{w}\": expected a number ≥ 0 or \"stick\"")),
        }
    }
}

/// `[scene.friction]`: μ per finger link and for the table.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionConfig {
    /// μ of every finger link (number ≥ 0 or "stick"). Default "stick".
    #[serde(default)]
    pub fingers: MuConfig,
    /// μ of named links, overriding `fingers`. Default none.
    #[serde(default)]
    pub links: BTreeMap<String, MuConfig>,
    /// μ of the table. Default "stick".
    #[serde(default)]
    pub table: MuConfig,
}

/// `[[script]]`: one timed step. Its actions start at the step's start;
/// the step lasts `duration` (a step without actions is a wait).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptStepConfig {
    /// Label of the phase (plots, summary). Default "step <i>".
    #[serde(default)]
    pub label: Option<String>,
    /// Length of the step (s), ≥ 0. Required.
    pub duration: f64,
    /// Gripper command on the gripper joints.
    #[serde(default)]
    pub gripper: Option<GripperCommandConfig>,
    /// Position targets by joint name (m or rad).
    #[serde(default)]
    pub joints: BTreeMap<String, f64>,
    /// Effort limits by joint name (N or N m), > 0.
    #[serde(default)]
    pub max_effort: BTreeMap<String, f64>,
    /// Base motion to a pose over the step's duration (smoothstep timing).
    #[serde(default)]
    pub base: Option<BaseMoveConfig>,
}

/// A gripper command, like control_msgs/GripperCommand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperCommandConfig {
    /// Joint position target (m or rad) of every gripper joint. Required.
    pub position: f64,
    /// Effort limit (N or N m), > 0. Default the URDF effort.
    #[serde(default)]
    pub max_effort: Option<f64>,
}

/// Base motion target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseMoveConfig {
    /// Target position (m, world). Default: the current one.
    #[serde(default)]
    pub xyz: Option<[f64; 3]>,
    /// Target roll-pitch-yaw (rad). Default: the current one.
    #[serde(default)]
    pub rpy: Option<[f64; 3]>,
    /// Relative move (m, world), instead of `xyz`. Default none.
    #[serde(default)]
    pub delta: Option<[f64; 3]>,
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspOutputConfig {
    /// Sampling interval of the series (s), > 0; rounded to a whole number
    /// of physics steps. Default 0.01.
    #[serde(default = "default_sample")]
    pub sample_interval: f64,
    /// Extra recovery after the script (s), ≥ 0, before the residual dent
    /// is measured. Default 0.
    #[serde(default)]
    pub recovery: f64,
}

impl Default for GraspOutputConfig {
    fn default() -> Self {
        GraspOutputConfig {
            sample_interval: default_sample(),
            recovery: 0.0,
        }
    }
}

fn default_sample() -> f64 {
    0.01
}
