//! The kinematic tree of a hand: links with their inertia and collision
//! shapes, joints with their origin, axis, limits and mimic coupling.
//!
//! Frames follow the URDF: a joint's frame `J` is its `<origin>` in the
//! parent link's frame (`X_PJ`); the child link's frame coincides with `J`
//! at joint value 0 and moves with the joint, so `X_PC(q) = X_PJ · M(q)`
//! with `M(q)` a rotation by `q` about the axis (revolute, continuous) or a
//! translation by `q · axis` (prismatic).

use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};

/// A hand loaded from URDF (see [`crate::hand::load`]).
#[derive(Debug, Clone)]
pub struct HandModel {
    /// `<robot name>`.
    pub name: String,
    /// The URDF file it came from (for messages), if any.
    pub source: PathBuf,
    /// Index of the root link in [`Self::links`].
    pub root: usize,
    /// Links in file order.
    pub links: Vec<Link>,
    /// Joints in file order.
    pub joints: Vec<Joint>,
    /// Joint indices ordered so that a joint's parent link is posed before it
    /// (breadth-first from the root).
    pub topological_order: Vec<usize>,
}

/// One `<link>`.
#[derive(Debug, Clone)]
pub struct Link {
    pub name: String,
    /// `<inertial>`, if given.
    pub inertial: Option<Inertial>,
    /// `<collision>` shapes.
    pub collisions: Vec<Collision>,
    /// The joint whose child this link is (None for the root).
    pub parent_joint: Option<usize>,
    /// Joints whose parent this link is.
    pub child_joints: Vec<usize>,
}

/// Mass properties of a link: mass (kg), centre of mass frame in the link
/// frame (`X_LI`), rotational inertia about the centre of mass in that
/// frame (kg m²).
#[derive(Debug, Clone)]
pub struct Inertial {
    pub mass: f64,
    pub x_li: Isometry3<f64>,
    pub inertia: Matrix3<f64>,
}

/// One `<collision>`: a convex shape posed in its link's frame (`X_LC`).
#[derive(Debug, Clone)]
pub struct Collision {
    pub name: Option<String>,
    pub x_lc: Isometry3<f64>,
    pub shape: CollisionShape,
}

/// Collision geometry, in the shape's own frame (URDF conventions:
/// cylinders and capsules along z, centred at the origin).
#[derive(Debug, Clone)]
pub enum CollisionShape {
    /// Full edge lengths (m).
    Box { size: Vector3<f64> },
    /// Radius and length (m) along z.
    Cylinder { radius: f64, length: f64 },
    /// Radius (m).
    Sphere { radius: f64 },
    /// Radius and length of the cylindrical part (m) along z (URDF 1.2 / SDF).
    Capsule { radius: f64, length: f64 },
    /// A mesh, kept as its convex hull (already scaled).
    Mesh {
        /// The file the mesh came from.
        file: PathBuf,
        /// `scale` attribute (1 1 1 if none).
        scale: Vector3<f64>,
        /// Hull vertices in the shape frame (m).
        vertices: Vec<Point3<f64>>,
        /// Hull triangles (outward, counter-clockwise).
        triangles: Vec<[u32; 3]>,
    },
}

impl CollisionShape {
    /// The name used in JSON output: box, cylinder, sphere, capsule, mesh.
    pub fn kind(&self) -> &'static str {
        match self {
            CollisionShape::Box { .. } => "box",
            CollisionShape::Cylinder { .. } => "cylinder",
            CollisionShape::Sphere { .. } => "sphere",
            CollisionShape::Capsule { .. } => "capsule",
            CollisionShape::Mesh { .. } => "mesh",
        }
    }

    /// Size parameters as in the URDF: box `[x, y, z]`, cylinder and capsule
    /// `[radius, length]`, sphere `[radius]`, mesh its `scale`.
    pub fn size(&self) -> Vec<f64> {
        match self {
            CollisionShape::Box { size } => size.iter().copied().collect(),
            CollisionShape::Cylinder { radius, length }
            | CollisionShape::Capsule { radius, length } => vec![*radius, *length],
            CollisionShape::Sphere { radius } => vec![*radius],
            CollisionShape::Mesh { scale, .. } => scale.iter().copied().collect(),
        }
    }
}

/// Joint types a hand may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    Continuous,
    Prismatic,
}

impl JointKind {
    /// The URDF `type` attribute.
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Fixed => "fixed",
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }

    /// Whether the joint rotates (revolute or continuous).
    pub fn is_rotational(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous)
    }
}

/// `<limit>`: position range (m or rad; ±∞ for a continuous joint or an
/// omitted URDF 1.2 bound), velocity (m/s or rad/s) and effort (N or N m)
/// limits (∞ when omitted in URDF 1.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

/// `<mimic>`: `q = multiplier · q_leader + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    /// Index of the leader joint.
    pub leader: usize,
    pub multiplier: f64,
    pub offset: f64,
}

/// One `<joint>`.
#[derive(Debug, Clone)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Parent link index.
    pub parent: usize,
    /// Child link index.
    pub child: usize,
    /// `<origin>`: the joint frame in the parent link frame.
    pub x_pj: Isometry3<f64>,
    /// `<axis>`, normalised, in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// `<limit>` (None for fixed joints and continuous joints without one).
    pub limits: Option<JointLimits>,
    /// `<mimic>`.
    pub mimic: Option<Mimic>,
    /// `<dynamics damping>` (N s/m or N m s/rad), 0 if absent.
    pub damping: f64,
}

impl Joint {
    /// `M(q)`: the child frame in the joint frame at value `q`.
    pub fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Fixed => Isometry3::identity(),
            JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&self.axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(self.axis.into_inner() * q),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// `q` clamped to the position limits (unchanged without limits).
    pub fn clamp(&self, q: f64) -> f64 {
        match self.limits {
            Some(l) => q.clamp(l.lower, l.upper),
            None => q,
        }
    }
}

/// A joint value that was changed before use (for warnings).
#[derive(Debug, Clone, PartialEq)]
pub struct Clamped {
    pub joint: String,
    pub given: f64,
    pub used: f64,
}

impl HandModel {
    /// Index of a link by name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Joints that carry a position of their own: not fixed, not mimic.
    pub fn actuated_joints(&self) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.kind != JointKind::Fixed && j.mimic.is_none())
            .map(|(i, _)| i)
    }

    /// The value of every joint from values given for some of them, as
    /// robot_state_publisher does: a joint not given sits at 0 clamped to
    /// its limits; a given value outside the limits is clamped (reported in
    /// the second result); a mimic joint is `multiplier · q_leader + offset`
    /// of its leader's final value, *not* clamped to its own limits (chains
    /// of mimics are followed); fixed joints are 0.
    ///
    /// Errors: an unknown joint name, a value for a fixed joint. A value
    /// given for a mimic joint is ignored (reported as clamped to the mimic
    /// value), as robot_state_publisher ignores mimic joints in joint_states.
    pub fn joint_positions(
        &self,
        given: &[(String, f64)],
    ) -> Result<(Vec<f64>, Vec<Clamped>), super::HandError> {
        let mut q = vec![0.0; self.joints.len()];
        let mut set = vec![None; self.joints.len()];
        for (name, value) in given {
            let i = self
                .joint_index(name)
                .ok_or_else(|| super::HandError::UnknownJoint {
                    hand: self.name.clone(),
                    joint: name.clone(),
                    known: self
                        .joints
                        .iter()
                        .filter(|j| j.kind != JointKind::Fixed)
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
            if self.joints[i].kind == JointKind::Fixed {
                return Err(super::HandError::FixedJointValue {
                    joint: name.clone(),
                });
            }
            set[i] = Some(*value);
        }
        let mut clamped = Vec::new();
        for i in self.actuated_joints() {
            let j = &self.joints[i];
            let given = set[i].unwrap_or(0.0);
            q[i] = j.clamp(given);
            if set[i].is_some() && q[i] != given {
                clamped.push(Clamped {
                    joint: j.name.clone(),
                    given,
                    used: q[i],
                });
            }
        }
        self.apply_mimics(&mut q);
        for (i, j) in self.joints.iter().enumerate() {
            if let (Some(g), Some(_)) = (set[i], j.mimic) {
                if g != q[i] {
                    clamped.push(Clamped {
                        joint: j.name.clone(),
                        given: g,
                        used: q[i],
                    });
                }
            }
        }
        Ok((q, clamped))
    }

    /// Overwrites every mimic joint's value with `multiplier · q_leader +
    /// offset`, following chains (the loader has ruled out cycles).
    pub fn apply_mimics(&self, q: &mut [f64]) {
        for i in 0..self.joints.len() {
            if self.joints[i].mimic.is_some() {
                q[i] = self.mimic_value(i, q);
            }
        }
    }

    fn mimic_value(&self, i: usize, q: &[f64]) -> f64 {
        match self.joints[i].mimic {
            None => q[i],
            Some(m) => m.multiplier * self.mimic_value(m.leader, q) + m.offset,
        }
    }

    /// `d q_i / d q_leader-root` and the root actuated joint of a mimic
    /// chain: `(root, gain)` with `q_i = gain · q_root + const`.
    pub fn mimic_root(&self, i: usize) -> (usize, f64) {
        match self.joints[i].mimic {
            None => (i, 1.0),
            Some(m) => {
                let (r, g) = self.mimic_root(m.leader);
                (r, g * m.multiplier)
            }
        }
    }

    /// Forward kinematics: every link's pose in the root link's frame
    /// (`X_RL`, index = link index), at joint values `q` (index = joint
    /// index; use [`Self::joint_positions`] to fill them).
    pub fn forward_kinematics(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut x_rl = vec![Isometry3::identity(); self.links.len()];
        for &ji in &self.topological_order {
            let j = &self.joints[ji];
            x_rl[j.child] = x_rl[j.parent] * j.x_pj * j.motion(q[ji]);
        }
        x_rl
    }

    /// Total mass (kg) of the links with an `<inertial>`.
    pub fn total_mass(&self) -> f64 {
        self.links
            .iter()
            .filter_map(|l| l.inertial.as_ref().map(|i| i.mass))
            .sum()
    }

    /// Links in the subtree below joint `ji` (its child and descendants).
    pub fn subtree_links(&self, ji: usize) -> Vec<usize> {
        let mut out = vec![self.joints[ji].child];
        let mut k = 0;
        while k < out.len() {
            for &c in &self.links[out[k]].child_joints {
                out.push(self.joints[c].child);
            }
            k += 1;
        }
        out
    }
}
