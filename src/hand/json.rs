//! The JSON description of a posed hand printed by `rheograsp hand`.
//!
//! ```text
//! {"root", "joints": [{"name", "type", "parent", "child", "axis",
//!   "limits": {"lower", "upper", "velocity", "effort"} | null,
//!   "mimic": {"joint", "multiplier", "offset"} | null, "position"}],
//!  "links": [{"name", "pose": {"xyz", "quat_xyzw"},
//!   "collisions": [{"shape", "size", "pose"}]}]}
//! ```
//!
//! Poses are in the root link's frame. Units: m, rad. Unbounded limits
//! (continuous joints, omitted URDF 1.2 bounds) are `null`. `axis` is the
//! joint axis in the joint frame, normalised. Collision `size`: box edge
//! lengths, `[radius, length]` of cylinders and capsules, `[radius]` of
//! spheres, the `scale` of meshes (which also carry `"file"` and the hull's
//! `"hull_vertices"`).

use nalgebra::Isometry3;
use serde::Serialize;

use super::model::{CollisionShape, HandModel};

/// `{"xyz": [x, y, z], "quat_xyzw": [x, y, z, w]}`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PoseJson {
    pub xyz: [f64; 3],
    pub quat_xyzw: [f64; 4],
}

impl From<&Isometry3<f64>> for PoseJson {
    fn from(x: &Isometry3<f64>) -> Self {
        let t = x.translation.vector;
        let q = x.rotation.coords; // (i, j, k, w)
        PoseJson {
            xyz: [t.x, t.y, t.z],
            quat_xyzw: [q[0], q[1], q[2], q[3]],
        }
    }
}

#[derive(Debug, Serialize)]
pub struct LimitsJson {
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    pub velocity: Option<f64>,
    pub effort: Option<f64>,
}

#[derive(Debug, Serialize)]
pub struct MimicJson {
    pub joint: String,
    pub multiplier: f64,
    pub offset: f64,
}

#[derive(Debug, Serialize)]
pub struct JointJson {
    pub name: String,
    #[serde(rename = "type")]
    pub kind: &'static str,
    pub parent: String,
    pub child: String,
    pub axis: [f64; 3],
    pub limits: Option<LimitsJson>,
    pub mimic: Option<MimicJson>,
    pub position: f64,
}

#[derive(Debug, Serialize)]
pub struct CollisionJson {
    pub shape: &'static str,
    pub size: Vec<f64>,
    pub pose: PoseJson,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hull_vertices: Option<usize>,
}

#[derive(Debug, Serialize)]
pub struct LinkJson {
    pub name: String,
    pub pose: PoseJson,
    pub collisions: Vec<CollisionJson>,
}

#[derive(Debug, Serialize)]
pub struct HandJson {
    pub root: String,
    pub joints: Vec<JointJson>,
    pub links: Vec<LinkJson>,
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The description of `model` at joint values `q` (all joints, index =
/// joint index, mimics already applied).
pub fn hand_json(model: &HandModel, q: &[f64]) -> HandJson {
    let x_rl = model.forward_kinematics(q);
    let joints = model
        .joints
        .iter()
        .zip(q)
        .map(|(j, &q)| JointJson {
            name: j.name.clone(),
            kind: j.kind.name(),
            parent: model.links[j.parent].name.clone(),
            child: model.links[j.child].name.clone(),
            axis: [j.axis.x, j.axis.y, j.axis.z],
            limits: j.limits.map(|l| LimitsJson {
                lower: finite(l.lower),
                upper: finite(l.upper),
                velocity: finite(l.velocity),
                effort: finite(l.effort),
            }),
            mimic: j.mimic.map(|m| MimicJson {
                joint: model.joints[m.leader].name.clone(),
                multiplier: m.multiplier,
                offset: m.offset,
            }),
            position: q,
        })
        .collect();
    let links = model
        .links
        .iter()
        .zip(&x_rl)
        .map(|(l, x)| LinkJson {
            name: l.name.clone(),
            pose: x.into(),
            collisions: l
                .collisions
                .iter()
                .map(|c| {
                    let (file, hull) = match &c.shape {
                        CollisionShape::Mesh { file, vertices, .. } => {
                            (Some(file.display().to_string()), Some(vertices.len()))
                        }
                        _ => (None, None),
                    };
                    CollisionJson {
                        shape: c.shape.kind(),
                        size: c.shape.size(),
                        pose: (&(x * c.x_lc)).into(),
                        name: c.name.clone(),
                        file,
                        hull_vertices: hull,
                    }
                })
                .collect(),
        })
        .collect();
    HandJson {
        root: model.links[model.root].name.clone(),
        joints,
        links,
    }
}
