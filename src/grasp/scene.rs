//! The resolved `[scene]` of a grasp trial ([`GraspScene`]): the hand
//! model and its URDF text, the base pose, the mode and step, the object as
//! an FE model placed in the world (3D) or in the hand's closing plane
//! (2D), the table and the friction coefficients. [`resolve_scene`] builds
//! it from a [`SceneConfig`], naming file and field on every error.

use super::config::{ModeConfig, ObjectConfig, ObjectShape, SceneConfig};
use super::error::GraspError;
use crate::fem::{FeModel, ModelOptions};
use crate::hand::{load_urdf_str, HandModel, LoadOptions, SimMode, SlicePlane};
use crate::material::presets::MaterialPresets;
use crate::material::FiveElement;
use crate::mesh::polygon::{mesh_polygon, Outline, PolygonMeshOptions};
use crate::mesh::Mesh;
use nalgebra::{Isometry3, Point3, SVector, Translation3, UnitQuaternion, Vector2, Vector3};
use std::path::{Path, PathBuf};

/// The object's FE model, in world coordinates (3D) or plane coordinates
/// (2D: component 0 along the plane's u, component 1 along z).
#[derive(Debug, Clone)]
pub enum ObjectModel {
    Planar {
        model: FeModel<2>,
        plane: SlicePlane,
    },
    Solid {
        model: FeModel<3>,
    },
}

impl ObjectModel {
    pub fn dimension(&self) -> usize {
        match self {
            ObjectModel::Planar { .. } => 2,
            ObjectModel::Solid { .. } => 3,
        }
    }
    pub fn n_nodes(&self) -> usize {
        match self {
            ObjectModel::Planar { model, .. } => model.mesh.n_nodes(),
            ObjectModel::Solid { model } => model.mesh.n_nodes(),
        }
    }
    pub fn n_elements(&self) -> usize {
        match self {
            ObjectModel::Planar { model, .. } => model.mesh.n_elements(),
            ObjectModel::Solid { model } => model.mesh.n_elements(),
        }
    }
    /// Mass (kg).
    pub fn mass(&self) -> f64 {
        match self {
            ObjectModel::Planar { model, .. } => model.total_mass(),
            ObjectModel::Solid { model } => model.total_mass(),
        }
    }
}

/// The table: a static box whose top is at z = `top`.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Top height (m).
    pub top: f64,
    /// Extent along x and y (m) (2D: along u).
    pub size: [f64; 2],
    /// Thickness (m).
    pub thickness: f64,
    /// Centre of the top face in x, y (m): below the object.
    pub center_xy: [f64; 2],
}

/// A resolved grasp scene (see the module docs).
#[derive(Debug, Clone)]
pub struct GraspScene {
    /// The URDF file (for messages).
    pub hand_file: PathBuf,
    /// The URDF text (the node publishes it as robot_description).
    pub urdf_text: String,
    pub hand: HandModel,
    /// X_WB at t = 0.
    pub base_pose: Isometry3<f64>,
    /// Initial value per joint of the model (index = model joint index).
    pub initial_joints: Vec<f64>,
    /// Model joint indices a gripper command drives.
    pub gripper_joints: Vec<usize>,
    pub mode: SimMode,
    /// Physics step (s).
    pub dt: f64,
    /// Servo bandwidth (Hz).
    pub servo_bandwidth: f64,
    pub object: ObjectModel,
    /// Material names of the object's regions.
    pub material_names: Vec<String>,
    pub table: Table,
    /// μ per contact link (index = position in the contact link list, URDF
    /// order; `None` = stick).
    pub finger_mu: Vec<(String, Option<f64>)>,
    /// μ of the table (`None` = stick).
    pub table_mu: Option<f64>,
}

impl GraspScene {
    /// The 2D object's plane (None in 3D).
    pub fn object_plane(&self) -> Option<&SlicePlane> {
        match &self.object {
            ObjectModel::Planar { plane, .. } => Some(plane),
            ObjectModel::Solid { .. } => None,
        }
    }
}

/// `Rz(yaw) Ry(pitch) Rx(roll)` at `xyz`.
pub fn pose_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

fn finite3(file: &str, field: &str, v: &[f64; 3]) -> Result<(), GraspError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(GraspError::field(file, field, "values must be finite"))
    }
}

fn positive(file: &str, field: &str, v: Option<f64>, unit: &str) -> Result<f64, GraspError> {
    match v {
        Some(x) if x > 0.0 && x.is_finite() => Ok(x),
        Some(x) => Err(GraspError::field(
            file,
            field,
            format!("must be > 0 {unit}, got {x}"),
        )),
        None => Err(GraspError::field(file, field, format!("missing ({unit})"))),
    }
}

fn preset(file: &str, field: &str, name: &str) -> Result<FiveElement, GraspError> {
    MaterialPresets::shipped()
        .get(name)
        .map(|p| p.params)
        .map_err(|e| GraspError::field(file, field, e.to_string()))
}

/// Resolves `[scene]`; `base` is the trial file's folder.
pub fn resolve_scene(c: &SceneConfig, file: &str, base: &Path) -> Result<GraspScene, GraspError> {
    let fe = |field: &str, m: String| GraspError::field(file, field, m);
    finite3(file, "scene.base_xyz", &c.base_xyz)?;
    finite3(file, "scene.base_rpy", &c.base_rpy)?;
    if !(c.dt > 0.0 && c.dt <= 0.05) {
        return Err(fe(
            "scene.dt",
            format!("must be in (0, 0.05] s, got {}", c.dt),
        ));
    }
    if !(c.servo_bandwidth > 0.0 && c.servo_bandwidth.is_finite()) {
        return Err(fe(
            "scene.servo_bandwidth",
            format!("must be > 0 Hz, got {}", c.servo_bandwidth),
        ));
    }
    let hand_file = base.join(&c.hand);
    let urdf_text = std::fs::read_to_string(&hand_file).map_err(|e| {
        fe(
            "scene.hand",
            format!("cannot read {}: {e}", hand_file.display()),
        )
    })?;
    let hand_dir = hand_file
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    let hand = load_urdf_str(&urdf_text, &hand_file, &hand_dir, &LoadOptions::default()).map_err(
        |source| GraspError::Hand {
            file: file.to_string(),
            source,
        },
    )?;
    let given: Vec<(String, f64)> = c
        .initial_joints
        .iter()
        .map(|(k, v)| (k.clone(), *v))
        .collect();
    if let Some((k, v)) = given.iter().find(|(_, v)| !v.is_finite()) {
        return Err(fe(
            &format!("scene.initial_joints.{k}"),
            format!("must be finite, got {v}"),
        ));
    }
    let (initial_joints, _) = hand
        .joint_positions(&given)
        .map_err(|e| fe("scene.initial_joints", e.to_string()))?;
    let gripper_joints = match &c.gripper_joints {
        None => hand.actuated_joints().collect(),
        Some(names) => {
            let mut v = Vec::new();
            for (i, n) in names.iter().enumerate() {
                let j = hand.joint_index(n).ok_or_else(|| {
                    fe(
                        &format!("scene.gripper_joints[{i}]"),
                        format!("no joint '{n}' in {}", hand_file.display()),
                    )
                })?;
                if !hand.actuated_joints().any(|a| a == j) {
                    return Err(fe(
                        &format!("scene.gripper_joints[{i}]"),
                        format!("joint '{n}' is fixed or a mimic (not actuated)"),
                    ));
                }
                v.push(j);
            }
            v
        }
    };
    let tc = &c.table;
    if !tc.top.is_finite() {
        return Err(fe("scene.table.top", "must be finite (m)".into()));
    }
    for (k, v) in tc.size.iter().enumerate() {
        if !(*v > 0.0 && v.is_finite()) {
            return Err(fe(
                &format!("scene.table.size[{k}]"),
                format!("must be > 0 m, got {v}"),
            ));
        }
    }
    positive(file, "scene.table.thickness", Some(tc.thickness), "m")?;
    let o = &c.object;
    let position = o.position.unwrap_or([0.0, 0.0, tc.top]);
    finite3(file, "scene.object.position", &position)?;
    let (object, material_names) = build_object(o, file, base, position)?;
    let table = Table {
        top: tc.top,
        size: tc.size,
        thickness: tc.thickness,
        center_xy: [position[0], position[1]],
    };
    // friction
    let fr = &c.friction;
    let fingers_mu = fr
        .fingers
        .resolve()
        .map_err(|m| fe("scene.friction.fingers", m))?;
    let table_mu = fr
        .table
        .resolve()
        .map_err(|m| fe("scene.friction.table", m))?;
    for name in fr.links.keys() {
        if hand.link_index(name).is_none() {
            return Err(fe(
                &format!("scene.friction.links.{name}"),
                format!("no link '{name}' in {}", hand_file.display()),
            ));
        }
    }
    let mut finger_mu = Vec::new();
    for l in hand.links.iter().filter(|l| !l.collisions.is_empty()) {
        let mu = match fr.links.get(&l.name) {
            Some(m) => m
                .resolve()
                .map_err(|e| fe(&format!("scene.friction.links.{}", l.name), e))?,
            None => fingers_mu,
        };
        finger_mu.push((l.name.clone(), mu));
    }
    Ok(GraspScene {
        hand_file,
        urdf_text,
        hand,
        base_pose: pose_xyz_rpy(c.base_xyz, c.base_rpy),
        initial_joints,
        gripper_joints,
        mode: match c.mode {
            ModeConfig::Kinematic => SimMode::Kinematic,
            ModeConfig::Dynamic => SimMode::Dynamic,
        },
        dt: c.dt,
        servo_bandwidth: c.servo_bandwidth,
        object,
        material_names,
        table,
        finger_mu,
        table_mu,
    })
}

/// Region 1 (top material) for elements whose centroid's vertical
/// coordinate (component D − 1) lies above `z`.
fn split_regions<const D: usize>(mesh: &mut Mesh<D>, z: f64) {
    for e in 0..mesh.n_elements() {
        let c: f64 = mesh
            .element(e)
            .iter()
            .map(|&n| mesh.nodes[n][D - 1])
            .sum::<f64>()
            / (D + 1) as f64;
        mesh.regions[e] = usize::from(c > z);
    }
}

/// Moves the mesh so that the centre of its lowest extent sits at `p`.
fn place<const D: usize>(mesh: &mut Mesh<D>, p: &SVector<f64, D>) {
    let (lo, hi) = mesh.bounding_box();
    let mut shift = *p - (lo + hi) * 0.5;
    shift[D - 1] = p[D - 1] - lo[D - 1];
    for n in &mut mesh.nodes {
        *n += shift;
    }
}

fn build_object(
    o: &ObjectConfig,
    file: &str,
    base: &Path,
    position: [f64; 3],
) -> Result<(ObjectModel, Vec<String>), GraspError> {
    let fe = |field: &str, m: String| GraspError::field(file, field, m);
    let mut mats = vec![preset(file, "scene.object.material", &o.material)?];
    let mut names = vec![o.material.clone()];
    let split = match (&o.material_top, o.split_height) {
        (Some(t), Some(h)) => {
            mats.push(preset(file, "scene.object.material_top", t)?);
            names.push(t.clone());
            Some(positive(file, "scene.object.split_height", Some(h), "m")?)
        }
        (Some(_), None) => {
            return Err(fe(
                "scene.object.split_height",
                "required with material_top (m above the object's bottom)".into(),
            ))
        }
        (None, Some(_)) => {
            return Err(fe(
                "scene.object.material_top",
                "split_height is given but material_top is not".into(),
            ))
        }
        (None, None) => None,
    };
    positive(file, "scene.object.density", Some(o.density), "kg/m^3")?;
    if !(o.gravity >= 0.0 && o.gravity.is_finite()) {
        return Err(fe(
            "scene.object.gravity",
            format!("must be >= 0 m/s^2, got {}", o.gravity),
        ));
    }
    if o.segments < 8 {
        return Err(fe(
            "scene.object.segments",
            format!("must be >= 8, got {}", o.segments),
        ));
    }
    let densities = vec![o.density; mats.len()];
    let mesh_err = |field: &str, e: String| fe(field, e);
    match o.dimension {
        2 => {
            let pc = o.plane.as_ref().ok_or_else(|| {
                fe(
                    "scene.object.plane",
                    "required for dimension = 2 ({ point, normal, u })".into(),
                )
            })?;
            finite3(file, "scene.object.plane.point", &pc.point)?;
            finite3(file, "scene.object.plane.normal", &pc.normal)?;
            finite3(file, "scene.object.plane.u", &pc.u)?;
            let n = Vector3::from(pc.normal);
            if n.norm() == 0.0 || n.normalize().z.abs() > 1e-9 {
                return Err(fe(
                    "scene.object.plane.normal",
                    "must be a non-zero horizontal vector (the plane is vertical)".into(),
                ));
            }
            let plane = SlicePlane::new(Point3::from(pc.point), n, Vector3::from(pc.u))
                .ok_or_else(|| fe("scene.object.plane.u", "parallel to the normal".into()))?;
            if plane.v.z < 1.0 - 1e-9 {
                return Err(fe(
                    "scene.object.plane.u",
                    format!(
                        "normal × u must point up (+z) so that z is the 2D vertical axis; it is {:?}: flip u",
                        plane.v.into_inner().as_slice()
                    ),
                ));
            }
            let mut mesh = match o.shape {
                ObjectShape::Disc | ObjectShape::Semicircle => {
                    let r = positive(file, "scene.object.radius", o.radius, "m")?;
                    let outline = if o.shape == ObjectShape::Disc {
                        Outline::circle(Vector2::new(0.0, r), r, o.segments)
                    } else {
                        Outline::semicircle(r, o.segments)
                    }
                    .map_err(|e| mesh_err("scene.object.radius", e.to_string()))?;
                    let area = outline.area();
                    let max_area = match o.max_area {
                        Some(a) => positive(file, "scene.object.max_area", Some(a), "m^2")?,
                        None => area / 150.0,
                    };
                    let opts = PolygonMeshOptions {
                        max_area: Some(max_area),
                        ..Default::default()
                    };
                    mesh_polygon(&outline, &opts)
                        .map_err(|e| mesh_err("scene.object", e.to_string()))?
                }
                ObjectShape::Rectangle => {
                    let w = positive(file, "scene.object.width", o.width, "m")?;
                    let h = positive(file, "scene.object.height", o.height, "m")?;
                    let cells = o.cells.clone().unwrap_or(vec![8, 8]);
                    if cells.len() != 2 || cells.contains(&0) {
                        return Err(fe(
                            "scene.object.cells",
                            format!("2D rectangles need [nu, nv], each >= 1, got {cells:?}"),
                        ));
                    }
                    crate::mesh::structured::rectangle(
                        w,
                        h,
                        cells[0],
                        cells[1],
                        Default::default(),
                    )
                    .map_err(|e| mesh_err("scene.object", e.to_string()))?
                }
                ObjectShape::Mesh => {
                    let rel = o.mesh_file.as_ref().ok_or_else(|| {
                        fe(
                            "scene.object.mesh_file",
                            "required for shape = \"mesh\"".into(),
                        )
                    })?;
                    crate::trial::load_mesh_file(&base.join(rel))
                        .map_err(|e| mesh_err("scene.object.mesh_file", e))?
                }
                ObjectShape::Box => {
                    return Err(fe(
                        "scene.object.shape",
                        "\"box\" is 3D (set dimension = 3); 2D objects are disc, rectangle, semicircle or mesh".into(),
                    ))
                }
            };
            if let Some(h) = split {
                let lo = mesh.bounding_box().0[1];
                split_regions(&mut mesh, lo + h);
            }
            let p2 = plane.to_plane(&Point3::from(position));
            let d = plane.distance(&Point3::from(position));
            if d.abs() > 1e-9 {
                return Err(fe(
                    "scene.object.position",
                    format!("lies {d} m off the object's plane"),
                ));
            }
            place(&mut mesh, &Vector2::new(p2.x, position[2]));
            let options = ModelOptions {
                thickness: o.thickness,
                gravity: o.gravity,
                ..Default::default()
            };
            positive(file, "scene.object.thickness", Some(o.thickness), "m")?;
            let model = FeModel::new(mesh, mats, densities, options)
                .map_err(|e| fe("scene.object", e.to_string()))?;
            Ok((ObjectModel::Planar { model, plane }, names))
        }
        3 => {
            let mut mesh = match o.shape {
                ObjectShape::Box => {
                    let s = o.size.ok_or_else(|| {
                        fe(
                            "scene.object.size",
                            "required for shape = \"box\" ([x, y, z] m)".into(),
                        )
                    })?;
                    for (k, v) in s.iter().enumerate() {
                        positive(file, &format!("scene.object.size[{k}]"), Some(*v), "m")?;
                    }
                    let cells = o.cells.clone().unwrap_or(vec![8, 4, 8]);
                    if cells.len() != 3 || cells.contains(&0) {
                        return Err(fe(
                            "scene.object.cells",
                            format!("3D boxes need [nx, ny, nz], each >= 1, got {cells:?}"),
                        ));
                    }
                    crate::mesh::box3d::box_tets(s[0], s[1], s[2], cells[0], cells[1], cells[2])
                        .map_err(|e| mesh_err("scene.object", e.to_string()))?
                }
                ObjectShape::Mesh => {
                    let rel = o.mesh_file.as_ref().ok_or_else(|| {
                        fe(
                            "scene.object.mesh_file",
                            "required for shape = \"mesh\"".into(),
                        )
                    })?;
                    crate::mesh::gmsh::load_msh3(base.join(rel))
                        .map_err(|e| mesh_err("scene.object.mesh_file", e.to_string()))?
                        .0
                }
                _ => {
                    return Err(fe(
                        "scene.object.shape",
                        "3D objects are \"box\" or \"mesh\"".into(),
                    ))
                }
            };
            if let Some(h) = split {
                let lo = mesh.bounding_box().0[2];
                split_regions(&mut mesh, lo + h);
            }
            place(&mut mesh, &Vector3::from(position));
            let options = ModelOptions {
                gravity: o.gravity,
                ..Default::default()
            };
            let model = FeModel::new(mesh, mats, densities, options)
                .map_err(|e| fe("scene.object", e.to_string()))?;
            Ok((ObjectModel::Solid { model }, names))
        }
        d => Err(fe(
            "scene.object.dimension",
            format!("must be 2 or 3, got {d}"),
        )),
    }
}
