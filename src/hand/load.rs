//! URDF → [`HandModel`], with urdf-rs doing the parsing.
//!
//! urdf-rs reports what serde reports (“unknown variant `ball`”, “invalid
//! float literal”) without saying which joint or attribute, and accepts
//! trees that are not trees. So the file is first read with roxmltree
//! (which knows line numbers) and checked element by element — joint
//! types, every number attribute of `origin`, `axis`, `limit`, `mimic`,
//! `dynamics`, `mass`, `inertia` and the geometries, required attributes —
//! then parsed by urdf-rs (`urdf_rs::read_from_string`; its ROS helpers,
//! which call `rospack` and panic without ROS, are never used), then the
//! tree (one root, no cycle, one parent per link), the mimic couplings
//! (leader exists, is not fixed, no mimic cycle) and the meshes (resolved
//! by [`super::resolve`], read by [`super::mesh`]) are checked. Every error
//! names the file, the element and, where known, the line.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use super::error::HandError;
use super::mesh::load_convex_mesh;
use super::model::*;
use super::resolve::PackageResolver;

/// Where to look for meshes.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Resolves `package://NAME/...` (see [`PackageResolver`]).
    pub packages: PackageResolver,
}

/// Reads a URDF file (see the module docs for what is checked).
pub fn load_urdf_file(path: &Path, options: &LoadOptions) -> Result<HandModel, HandError> {
    let text = std::fs::read_to_string(path).map_err(|source| HandError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_urdf_str(&text, path, &base, options)
}

/// Reads URDF text; `file` names it in messages, relative mesh paths are
/// taken from `base_dir`.
pub fn load_urdf_str(
    text: &str,
    file: &Path,
    base_dir: &Path,
    options: &LoadOptions,
) -> Result<HandModel, HandError> {
    let pre = precheck(text, file)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| HandError::Urdf {
        file: file.to_path_buf(),
        message: e.to_string(),
    })?;
    build(robot, &pre, file, base_dir, options)
}

/// What the XML pass learned that urdf-rs does not keep.
struct Precheck {
    /// Joint name → (line, has `<limit>`).
    joints: HashMap<String, (u32, bool)>,
    /// Link name → has `<inertial>`.
    links_with_inertial: HashMap<String, bool>,
}

fn line_of(doc: &roxmltree::Document, node: roxmltree::Node) -> u32 {
    doc.text_pos_at(node.range().start).row
}

/// "joint `j` <limit>" for messages.
fn describe(node: roxmltree::Node) -> String {
    let mut owner = String::new();
    for a in node.ancestors() {
        let tag = a.tag_name().name();
        if tag == "joint" || tag == "link" {
            owner = format!("{tag} `{}`", a.attribute("name").unwrap_or("?"));
            if a == node {
                return owner;
            }
            break;
        }
    }
    let tag = node.tag_name().name();
    if owner.is_empty() {
        format!("<{tag}>")
    } else {
        format!("{owner} <{tag}>")
    }
}

fn precheck(text: &str, file: &Path) -> Result<Precheck, HandError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| HandError::Xml {
        file: file.to_path_buf(),
        message: e.to_string(),
    })?;
    let robot = doc.root_element();
    if robot.tag_name().name() != "robot" {
        return Err(HandError::Missing {
            file: file.to_path_buf(),
            line: line_of(&doc, robot),
            element: format!("<{}>", robot.tag_name().name()),
            what: "the top element of a URDF must be <robot>".into(),
        });
    }
    let missing = |node: roxmltree::Node, what: String| HandError::Missing {
        file: file.to_path_buf(),
        line: line_of(&doc, node),
        element: describe(node),
        what,
    };
    let mut joints = HashMap::new();
    let mut links = HashMap::new();
    for node in robot.children().filter(|n| n.is_element()) {
        match node.tag_name().name() {
            "link" => {
                let name = node
                    .attribute("name")
                    .ok_or_else(|| missing(node, "a <link> needs a `name`".into()))?;
                let has_inertial = node.children().any(|c| c.has_tag_name("inertial"));
                if links.insert(name.to_string(), has_inertial).is_some() {
                    return Err(HandError::DuplicateName {
                        file: file.to_path_buf(),
                        kind: "link",
                        name: name.into(),
                    });
                }
            }
            "joint" => {
                let name = node
                    .attribute("name")
                    .ok_or_else(|| missing(node, "a <joint> needs a `name`".into()))?;
                let line = line_of(&doc, node);
                let kind = node.attribute("type").ok_or_else(|| {
                    missing(
                        node,
                        "a <joint> needs a `type` (fixed, revolute, continuous or prismatic)"
                            .into(),
                    )
                })?;
                match kind {
                    "fixed" | "revolute" | "continuous" | "prismatic" => {}
                    "floating" | "planar" | "spherical" => {
                        return Err(HandError::UnsupportedJointType {
                            file: file.to_path_buf(),
                            line,
                            joint: name.into(),
                            kind: kind.into(),
                        })
                    }
                    other => {
                        return Err(HandError::UnknownJointType {
                            file: file.to_path_buf(),
                            line,
                            joint: name.into(),
                            kind: other.into(),
                        })
                    }
                }
                for role in ["parent", "child"] {
                    let el = node.children().find(|c| c.has_tag_name(role));
                    if el.and_then(|e| e.attribute("link")).is_none() {
                        return Err(missing(node, format!("needs <{role} link=\"...\"/>")));
                    }
                }
                let limit = node.children().find(|c| c.has_tag_name("limit"));
                if matches!(kind, "revolute" | "prismatic") {
                    let Some(limit) = limit else {
                        return Err(missing(node, format!(
                            "a {kind} joint needs <limit lower=\"..\" upper=\"..\" effort=\"..\" velocity=\"..\"/>"
                        )));
                    };
                    let v12 = robot
                        .attribute("version")
                        .is_some_and(|v| v.trim() >= "1.2");
                    if !v12 {
                        for a in ["effort", "velocity"] {
                            if limit.attribute(a).is_none() {
                                return Err(missing(
                                    limit,
                                    format!("needs `{a}` (before URDF 1.2 it is required)"),
                                ));
                            }
                        }
                    }
                }
                if let Some(m) = node.children().find(|c| c.has_tag_name("mimic")) {
                    if m.attribute("joint").is_none() {
                        return Err(missing(m, "needs `joint` (the leader joint's name)".into()));
                    }
                }
                if joints
                    .insert(name.to_string(), (line, limit.is_some()))
                    .is_some()
                {
                    return Err(HandError::DuplicateName {
                        file: file.to_path_buf(),
                        kind: "joint",
                        name: name.into(),
                    });
                }
            }
            _ => {}
        }
    }
    // Every number, with the element and attribute it belongs to.
    for node in robot.descendants().filter(|n| n.is_element()) {
        let attrs: &[(&str, usize)] = match node.tag_name().name() {
            "origin" => &[("xyz", 3), ("rpy", 3), ("quat_xyzw", 4)],
            "axis" => &[("xyz", 3)],
            "limit" => &[("lower", 1), ("upper", 1), ("effort", 1), ("velocity", 1)],
            "mimic" => &[("multiplier", 1), ("offset", 1)],
            "dynamics" => &[("damping", 1), ("friction", 1)],
            "mass" => &[("value", 1)],
            "inertia" => &[
                ("ixx", 1),
                ("ixy", 1),
                ("ixz", 1),
                ("iyy", 1),
                ("iyz", 1),
                ("izz", 1),
            ],
            "box" => &[("size", 3)],
            "cylinder" | "capsule" => &[("radius", 1), ("length", 1)],
            "sphere" => &[("radius", 1)],
            "mesh" => &[("scale", 3)],
            _ => &[],
        };
        for &(attr, n) in attrs {
            let Some(value) = node.attribute(attr) else {
                continue;
            };
            let parts: Vec<&str> = value.split_whitespace().collect();
            let ok = parts.len() == n
                && parts
                    .iter()
                    .all(|p| p.parse::<f64>().is_ok_and(|v| v.is_finite()));
            if !ok {
                return Err(HandError::BadNumber {
                    file: file.to_path_buf(),
                    line: line_of(&doc, node),
                    element: describe(node),
                    attribute: attr.into(),
                    value: value.into(),
                    expected: if n == 1 {
                        "one finite number".into()
                    } else {
                        format!("{n} finite numbers separated by spaces")
                    },
                });
            }
        }
        let required: &[&str] = match node.tag_name().name() {
            "box" => &["size"],
            "cylinder" | "capsule" => &["radius", "length"],
            "sphere" => &["radius"],
            "mesh" => &["filename"],
            "mass" => &["value"],
            _ => &[],
        };
        for a in required {
            if node.attribute(*a).is_none() {
                return Err(missing(node, format!("needs `{a}`")));
            }
        }
    }
    Ok(Precheck {
        joints,
        links_with_inertial: links,
    })
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

fn build(
    robot: urdf_rs::Robot,
    pre: &Precheck,
    file: &Path,
    base_dir: &Path,
    options: &LoadOptions,
) -> Result<HandModel, HandError> {
    let f = || file.to_path_buf();
    if robot.links.is_empty() {
        return Err(HandError::NoLinks { file: f() });
    }
    let link_index: HashMap<&str, usize> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    let joint_index: HashMap<&str, usize> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();

    let mut links = Vec::with_capacity(robot.links.len());
    for l in &robot.links {
        let inertial = if pre
            .links_with_inertial
            .get(&l.name)
            .copied()
            .unwrap_or(false)
        {
            let i = &l.inertial.inertia;
            let m = l.inertial.mass.value;
            if m < 0.0 {
                return Err(HandError::Invalid {
                    file: f(),
                    element: format!("link `{}` <mass>", l.name),
                    what: format!("mass {m} kg is negative"),
                });
            }
            Some(Inertial {
                mass: m,
                x_li: pose(&l.inertial.origin),
                inertia: Matrix3::new(
                    i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
                ),
            })
        } else {
            None
        };
        let mut collisions = Vec::new();
        for c in &l.collision {
            let element = format!("link `{}` <collision>", l.name);
            let positive = |what: &str, v: f64| {
                if v > 0.0 && v.is_finite() {
                    Ok(v)
                } else {
                    Err(HandError::Invalid {
                        file: f(),
                        element: element.clone(),
                        what: format!("{what} must be > 0, got {v}"),
                    })
                }
            };
            let shape = match &c.geometry {
                urdf_rs::Geometry::Box { size } => {
                    for (k, v) in size.iter().enumerate() {
                        positive(&format!("box size[{k}]"), *v)?;
                    }
                    CollisionShape::Box {
                        size: Vector3::new(size[0], size[1], size[2]),
                    }
                }
                urdf_rs::Geometry::Cylinder { radius, length } => CollisionShape::Cylinder {
                    radius: positive("cylinder radius", *radius)?,
                    length: positive("cylinder length", *length)?,
                },
                urdf_rs::Geometry::Capsule { radius, length } => CollisionShape::Capsule {
                    radius: positive("capsule radius", *radius)?,
                    length: positive("capsule length", *length)?,
                },
                urdf_rs::Geometry::Sphere { radius } => CollisionShape::Sphere {
                    radius: positive("sphere radius", *radius)?,
                },
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let scale = scale
                        .map(|s| Vector3::new(s[0], s[1], s[2]))
                        .unwrap_or_else(|| Vector3::repeat(1.0));
                    if scale.iter().any(|s| *s == 0.0) {
                        return Err(HandError::Invalid {
                            file: f(),
                            element,
                            what: format!(
                                "mesh scale {scale:?} has a zero entry (a flat mesh has no hull)"
                            ),
                        });
                    }
                    let path = options
                        .packages
                        .resolve(filename, base_dir)
                        .map_err(|e| e.into_error(file, &l.name, filename))?;
                    let (vertices, triangles) = load_convex_mesh(&path, &scale, &l.name)?;
                    CollisionShape::Mesh {
                        file: path,
                        scale,
                        vertices,
                        triangles,
                    }
                }
            };
            collisions.push(Collision {
                name: c.name.clone(),
                x_lc: pose(&c.origin),
                shape,
            });
        }
        links.push(Link {
            name: l.name.clone(),
            inertial,
            collisions,
            parent_joint: None,
            child_joints: Vec::new(),
        });
    }

    let mut joints = Vec::with_capacity(robot.joints.len());
    for (ji, j) in robot.joints.iter().enumerate() {
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            ref other => {
                return Err(HandError::UnsupportedJointType {
                    file: f(),
                    line: pre.joints.get(&j.name).map_or(0, |p| p.0),
                    joint: j.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                })
            }
        };
        let lookup = |role: &'static str, name: &str| {
            link_index
                .get(name)
                .copied()
                .ok_or_else(|| HandError::UnknownLink {
                    file: f(),
                    joint: j.name.clone(),
                    role,
                    link: name.into(),
                })
        };
        let parent = lookup("parent", &j.parent.link)?;
        let child = lookup("child", &j.child.link)?;
        if parent == child {
            return Err(HandError::Cycle {
                file: f(),
                cycle: format!(
                    "`{}` (parent and child are both `{}`)",
                    j.name, j.child.link
                ),
            });
        }
        if let Some(first) = links[child].parent_joint {
            let first: &Joint = &joints[first];
            return Err(HandError::TwoParents {
                file: f(),
                link: j.child.link.clone(),
                first: first.name.clone(),
                second: j.name.clone(),
            });
        }
        links[child].parent_joint = Some(ji);
        links[parent].child_joints.push(ji);
        let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
        let axis = if kind == JointKind::Fixed {
            Unit::new_normalize(if a.norm() > 0.0 { a } else { Vector3::x() })
        } else {
            Unit::try_new(a, 1e-12).ok_or_else(|| HandError::Invalid {
                file: f(),
                element: format!("joint `{}` <axis>", j.name),
                what: "the axis is zero".into(),
            })?
        };
        let has_limit = pre.joints.get(&j.name).is_some_and(|p| p.1);
        let limits = match kind {
            JointKind::Fixed => None,
            JointKind::Continuous if !has_limit => None,
            _ => {
                let l = &j.limit;
                let (lower, upper) = if kind == JointKind::Continuous {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (l.lower, l.upper)
                };
                if lower > upper {
                    return Err(HandError::Invalid {
                        file: f(),
                        element: format!("joint `{}` <limit>", j.name),
                        what: format!("lower {lower} > upper {upper}"),
                    });
                }
                if l.effort < 0.0 || l.velocity < 0.0 {
                    return Err(HandError::Invalid {
                        file: f(),
                        element: format!("joint `{}` <limit>", j.name),
                        what: format!(
                            "effort ({}) and velocity ({}) must be >= 0",
                            l.effort, l.velocity
                        ),
                    });
                }
                Some(JointLimits {
                    lower,
                    upper,
                    velocity: l.velocity,
                    effort: l.effort,
                })
            }
        };
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent,
            child,
            x_pj: pose(&j.origin),
            axis,
            limits,
            mimic: None,
            damping: j.dynamics.as_ref().map_or(0.0, |d| d.damping),
        });
    }
    // Mimics (the leader may come later in the file).
    for (ji, j) in robot.joints.iter().enumerate() {
        let Some(m) = &j.mimic else { continue };
        if joints[ji].kind == JointKind::Fixed {
            continue; // a fixed joint has nothing to follow with
        }
        let leader =
            *joint_index
                .get(m.joint.as_str())
                .ok_or_else(|| HandError::MimicOfMissingJoint {
                    file: f(),
                    joint: j.name.clone(),
                    leader: m.joint.clone(),
                })?;
        if joints[leader].kind == JointKind::Fixed {
            return Err(HandError::MimicOfFixedJoint {
                file: f(),
                joint: j.name.clone(),
                leader: m.joint.clone(),
            });
        }
        joints[ji].mimic = Some(Mimic {
            leader,
            multiplier: m.multiplier.unwrap_or(1.0),
            offset: m.offset.unwrap_or(0.0),
        });
    }
    for start in 0..joints.len() {
        let mut seen = vec![start];
        let mut k = start;
        while let Some(m) = joints[k].mimic {
            k = m.leader;
            if let Some(pos) = seen.iter().position(|&s| s == k) {
                let mut names: Vec<&str> = seen[pos..]
                    .iter()
                    .map(|&s| joints[s].name.as_str())
                    .collect();
                names.push(&joints[k].name);
                return Err(HandError::MimicCycle {
                    file: f(),
                    cycle: names.join(" -> "),
                });
            }
            seen.push(k);
        }
    }

    // The tree: one root, everything reachable from it.
    let roots: Vec<usize> = (0..links.len())
        .filter(|&i| links[i].parent_joint.is_none())
        .collect();
    let cycle_from = |start: usize| -> String {
        let mut seen = Vec::new();
        let mut l = start;
        while let Some(ji) = links[l].parent_joint {
            if let Some(pos) = seen.iter().position(|&s| s == ji) {
                let names: Vec<String> = seen[pos..]
                    .iter()
                    .map(|&s: &usize| format!("`{}`", joints[s].name))
                    .collect();
                return names.join(", ");
            }
            seen.push(ji);
            l = joints[ji].parent;
        }
        String::new()
    };
    let root = match roots.as_slice() {
        [] => {
            return Err(HandError::NoRoot {
                file: f(),
                cycle: cycle_from(0),
            })
        }
        [r] => *r,
        many => {
            return Err(HandError::TwoRoots {
                file: f(),
                roots: many
                    .iter()
                    .map(|&i| format!("`{}`", links[i].name))
                    .collect::<Vec<_>>()
                    .join(", "),
            })
        }
    };
    let mut order = Vec::with_capacity(joints.len());
    let mut reached = vec![false; links.len()];
    reached[root] = true;
    let mut queue = vec![root];
    let mut k = 0;
    while k < queue.len() {
        for &ji in &links[queue[k]].child_joints {
            order.push(ji);
            let c = joints[ji].child;
            reached[c] = true;
            queue.push(c);
        }
        k += 1;
    }
    if let Some(un) = reached.iter().position(|r| !r) {
        return Err(HandError::Cycle {
            file: f(),
            cycle: cycle_from(un),
        });
    }
    Ok(HandModel {
        name: robot.name,
        source: PathBuf::from(file),
        root,
        links,
        joints,
        topological_order: order,
    })
}
