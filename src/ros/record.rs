//! Recording a simulation as a ROS 2 bag: one call per recorded frame turns
//! the simulator's state into the messages the node publishes, on the same
//! topics, so that `ros2 bag play` of a trial looks like the live node in
//! RViz or Foxglove.
//!
//! | topic | type | QoS |
//! |---|---|---|
//! | `/clock` | rosgraph_msgs/msg/Clock | clock (best effort, keep last 1) |
//! | `/joint_states` | sensor_msgs/msg/JointState (only if there are joints) | default |
//! | `/tf` | tf2_msgs/msg/TFMessage | default (keep last 100 as tf2_ros) |
//! | `/tf_static` | tf2_msgs/msg/TFMessage | transient local |
//! | `/rheograsp/contact/<link>` | geometry_msgs/msg/WrenchStamped | default |
//! | `/rheograsp/support_wrench` | geometry_msgs/msg/WrenchStamped | default |
//! | `/rheograsp/mesh` | visualization_msgs/msg/Marker (TRIANGLE_LIST) | default |
//! | `/rheograsp/nodes` | sensor_msgs/msg/PointCloud2 (x, y, z float32, contact uint8) | sensor data |
//!
//! The mesh, the nodes and the support wrench are in the object frame
//! ([`RecorderOptions::object_frame`], the world frame unless set). A frame
//! without node positions records no `/rheograsp/mesh` and
//! `/rheograsp/nodes` (to record the shape less often than the forces).
//!
//! Stamps are simulation time: `stamp_ns = start_ns + round(t · 1e9)`,
//! the same in headers, `/clock` and the bag's receive times, so a replay
//! with `ros2 bag play --clock` and `use_sim_time` is consistent.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::bag::{BagError, BagOptions, BagWriter, Qos, Topic};
use super::msg::builtin_interfaces::Time;
use super::msg::geometry_msgs::{
    Point, Pose, Quaternion, Transform, TransformStamped, Vector3, Wrench, WrenchStamped,
};
use super::msg::rosgraph_msgs::Clock;
use super::msg::sensor_msgs::{JointState, PointCloud2, PointField};
use super::msg::std_msgs::{ColorRGBA, Header};
use super::msg::tf2_msgs::TFMessage;
use super::msg::visualization_msgs::Marker;

/// Bytes per point of the `/rheograsp/nodes` cloud: x, y, z float32 at
/// 0, 4, 8, contact uint8 at 12, 3 bytes of padding.
pub const NODE_POINT_STEP: u32 = 16;

/// The point fields of the `/rheograsp/nodes` cloud.
pub fn node_cloud_fields() -> Vec<PointField> {
    let f = |name: &str, offset, datatype| PointField {
        name: name.to_string(),
        offset,
        datatype,
        count: 1,
    };
    vec![
        f("x", 0, PointField::FLOAT32),
        f("y", 4, PointField::FLOAT32),
        f("z", 8, PointField::FLOAT32),
        f("contact", 12, PointField::UINT8),
    ]
}

/// A `PointCloud2` of node positions (m, frame `frame_id`) with a contact
/// flag per node (`contact` empty: all 0).
pub fn node_cloud(header: Header, positions: &[[f64; 3]], contact: &[bool]) -> PointCloud2 {
    let n = positions.len();
    let mut data = Vec::with_capacity(n * NODE_POINT_STEP as usize);
    for (i, p) in positions.iter().enumerate() {
        for c in p {
            data.extend_from_slice(&(*c as f32).to_le_bytes());
        }
        data.push(u8::from(contact.get(i).copied().unwrap_or(false)));
        data.extend_from_slice(&[0, 0, 0]);
    }
    PointCloud2 {
        header,
        height: 1,
        width: n as u32,
        fields: node_cloud_fields(),
        is_bigendian: false,
        point_step: NODE_POINT_STEP,
        row_step: NODE_POINT_STEP * n as u32,
        data,
        is_dense: true,
    }
}

/// A TRIANGLE_LIST marker of a surface: three points per triangle, in
/// `header.frame_id`, one color.
pub fn surface_marker(
    header: Header,
    ns: &str,
    id: i32,
    positions: &[[f64; 3]],
    triangles: &[[usize; 3]],
    color: ColorRGBA,
) -> Marker {
    let points = triangles
        .iter()
        .flat_map(|t| t.iter().map(|&i| Point::from(positions[i])))
        .collect();
    Marker {
        header,
        ns: ns.to_string(),
        id,
        type_: Marker::TRIANGLE_LIST,
        action: Marker::ADD,
        pose: Pose::default(),
        scale: Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        },
        color,
        points,
        ..Default::default()
    }
}

/// A wrench on one link (or the support) at a frame.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkWrench {
    /// Link name; the topic is `/rheograsp/contact/<name>` (characters other
    /// than letters, digits and `_` become `_`).
    pub link: String,
    /// Frame the force and torque are expressed in (the link, as the node
    /// publishes them, or the world).
    pub frame_id: String,
    /// Force (N) on the link from the object.
    pub force: [f64; 3],
    /// Torque (N m) about the frame's origin.
    pub torque: [f64; 3],
}

/// A pose of `child` in `parent` (m, quaternion x, y, z, w).
#[derive(Clone, Debug, PartialEq)]
pub struct FramePose {
    pub parent: String,
    pub child: String,
    pub translation: [f64; 3],
    pub rotation_xyzw: [f64; 4],
}

/// Joint positions (rad or m), velocities and efforts (N m or N) by name;
/// each array has the length of `names` or is empty.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointSample {
    pub names: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

/// One recorded instant of a simulation.
#[derive(Clone, Copy, Debug)]
pub struct SimFrame<'a> {
    /// Simulation time (s), ≥ 0.
    pub t: f64,
    /// Node positions (m) in the world frame. 2D objects: the caller places
    /// the plane in 3D (see [`slab_surface`]).
    pub node_positions: &'a [[f64; 3]],
    /// Per-node contact flags (same length as the nodes, or empty).
    pub node_contact: &'a [bool],
    /// Surface triangles (node indices, outward counter-clockwise).
    pub surface_triangles: &'a [[usize; 3]],
    /// Contact wrench per instrument link.
    pub wrenches: &'a [LinkWrench],
    /// What a force plate under the object reads (N, N m; the object frame).
    pub support_wrench: Option<[f64; 6]>,
    pub joints: &'a JointSample,
    /// Moving frames for `/tf` (link poses).
    pub transforms: &'a [FramePose],
}

/// Options of a [`BagRecorder`].
#[derive(Clone, Debug)]
pub struct RecorderOptions {
    /// The fixed frame. Default `"world"`.
    pub world_frame: String,
    /// The frame of node positions, the mesh and the support wrench (a
    /// frame the caller places with TF). Default `None`: the world frame.
    pub object_frame: Option<String>,
    /// Added to the simulation time for every stamp (ns). Default 0.
    pub start_ns: u64,
    /// Color of the surface marker. Default a light dough color.
    pub mesh_color: ColorRGBA,
    /// Options of the bag file.
    pub bag: BagOptions,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            world_frame: "world".to_string(),
            object_frame: None,
            start_ns: 0,
            mesh_color: ColorRGBA {
                r: 0.93,
                g: 0.80,
                b: 0.62,
                a: 1.0,
            },
            bag: BagOptions::default(),
        }
    }
}

/// Errors of recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error(transparent)]
    Bag(#[from] BagError),
    #[error("bag frame at t = {t} s: {what}")]
    BadFrame { t: f64, what: String },
}

/// Writes [`SimFrame`]s into a ROS 2 bag (see the module docs for topics).
pub struct BagRecorder {
    bag: BagWriter,
    options: RecorderOptions,
    clock: Topic<Clock>,
    joint_states: Option<Topic<JointState>>,
    tf: Topic<TFMessage>,
    mesh: Topic<Marker>,
    nodes: Topic<PointCloud2>,
    support: Topic<WrenchStamped>,
    contacts: HashMap<String, Topic<WrenchStamped>>,
    frames: u64,
    last_t: f64,
}

/// `name` as a topic token: letters, digits and `_` kept, others `_`; a
/// leading digit gets a `_` prefix.
pub fn topic_token(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    while s.contains("__") {
        s = s.replace("__", "_");
    }
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, 'l');
    }
    s
}

impl BagRecorder {
    /// Starts a bag at `dir` (which must not exist).
    pub fn create(dir: impl AsRef<Path>, options: RecorderOptions) -> Result<Self, RecordError> {
        let mut bag = BagWriter::create_with(dir, options.bag.clone())?;
        let mut tf_qos = Qos::default_profile();
        tf_qos.depth = 100;
        Ok(BagRecorder {
            clock: bag.add_topic("/clock", Qos::clock())?,
            joint_states: None,
            tf: bag.add_topic("/tf", tf_qos)?,
            mesh: bag.add_topic("/rheograsp/mesh", Qos::default_profile())?,
            nodes: bag.add_topic("/rheograsp/nodes", Qos::sensor_data())?,
            support: bag.add_topic("/rheograsp/support_wrench", Qos::default_profile())?,
            contacts: HashMap::new(),
            bag,
            options,
            frames: 0,
            last_t: f64::NEG_INFINITY,
        })
    }

    fn stamp_ns(&self, t: f64) -> u64 {
        self.options.start_ns + (t * 1e9).round() as u64
    }

    fn header(&self, stamp_ns: u64, frame: &str) -> Header {
        Header {
            stamp: Time::from_nanos(stamp_ns as i64),
            frame_id: frame.to_string(),
        }
    }

    /// Writes fixed frames once on `/tf_static` (transient local), at `t`.
    pub fn write_static_transforms(
        &mut self,
        t: f64,
        transforms: &[FramePose],
    ) -> Result<(), RecordError> {
        let topic = self
            .bag
            .add_topic::<TFMessage>("/tf_static", Qos::transient_local())?;
        let ns = self.stamp_ns(t);
        let msg = self.tf_message(ns, transforms);
        self.bag.write(&topic, ns, &msg)?;
        Ok(())
    }

    fn tf_message(&self, ns: u64, transforms: &[FramePose]) -> TFMessage {
        TFMessage {
            transforms: transforms
                .iter()
                .map(|f| TransformStamped {
                    header: self.header(ns, &f.parent),
                    child_frame_id: f.child.clone(),
                    transform: Transform {
                        translation: Vector3::from(f.translation),
                        rotation: Quaternion {
                            x: f.rotation_xyzw[0],
                            y: f.rotation_xyzw[1],
                            z: f.rotation_xyzw[2],
                            w: f.rotation_xyzw[3],
                        },
                    },
                })
                .collect(),
        }
    }

    fn check(&self, f: &SimFrame) -> Result<(), RecordError> {
        let bad = |what: String| Err(RecordError::BadFrame { t: f.t, what });
        if !f.t.is_finite() || f.t < 0.0 {
            return bad("the time must be finite and ≥ 0".into());
        }
        if f.t < self.last_t {
            return bad(format!("time goes back from {} s", self.last_t));
        }
        let n = f.node_positions.len();
        if !f.node_contact.is_empty() && f.node_contact.len() != n {
            return bad(format!(
                "{} contact flags for {n} nodes",
                f.node_contact.len()
            ));
        }
        if let Some(tri) = f
            .surface_triangles
            .iter()
            .find(|t| t.iter().any(|&i| i >= n))
        {
            return bad(format!(
                "surface triangle {tri:?} indexes past the {n} nodes"
            ));
        }
        let j = f.joints;
        for (what, len) in [
            ("position", j.position.len()),
            ("velocity", j.velocity.len()),
            ("effort", j.effort.len()),
        ] {
            if len != 0 && len != j.names.len() {
                return bad(format!(
                    "{len} joint {what} values for {} joint names",
                    j.names.len()
                ));
            }
        }
        Ok(())
    }

    /// Writes one frame: `/clock`, `/joint_states` (if any joints), `/tf`
    /// (if any transforms), one `/rheograsp/contact/<link>` per wrench,
    /// `/rheograsp/support_wrench` (if given), `/rheograsp/mesh` and
    /// `/rheograsp/nodes` (if any nodes).
    pub fn record(&mut self, f: &SimFrame) -> Result<(), RecordError> {
        self.check(f)?;
        let ns = self.stamp_ns(f.t);
        let world = self
            .options
            .object_frame
            .clone()
            .unwrap_or_else(|| self.options.world_frame.clone());
        self.bag.write(
            &self.clock.clone(),
            ns,
            &Clock {
                clock: Time::from_nanos(ns as i64),
            },
        )?;
        if !f.joints.names.is_empty() {
            let topic = match &self.joint_states {
                Some(t) => t.clone(),
                None => {
                    let t = self
                        .bag
                        .add_topic::<JointState>("/joint_states", Qos::default_profile())?;
                    self.joint_states = Some(t.clone());
                    t
                }
            };
            let js = JointState {
                header: self.header(ns, ""),
                name: f.joints.names.clone(),
                position: f.joints.position.clone(),
                velocity: f.joints.velocity.clone(),
                effort: f.joints.effort.clone(),
            };
            self.bag.write(&topic, ns, &js)?;
        }
        if !f.transforms.is_empty() {
            let tf = self.tf_message(ns, f.transforms);
            self.bag.write(&self.tf.clone(), ns, &tf)?;
        }
        for w in f.wrenches {
            let topic = match self.contacts.get(&w.link) {
                Some(t) => t.clone(),
                None => {
                    let name = format!("/rheograsp/contact/{}", topic_token(&w.link));
                    let t = self
                        .bag
                        .add_topic::<WrenchStamped>(&name, Qos::default_profile())?;
                    self.contacts.insert(w.link.clone(), t.clone());
                    t
                }
            };
            let msg = WrenchStamped {
                header: self.header(ns, &w.frame_id),
                wrench: Wrench {
                    force: Vector3::from(w.force),
                    torque: Vector3::from(w.torque),
                },
            };
            self.bag.write(&topic, ns, &msg)?;
        }
        if let Some(s) = f.support_wrench {
            let msg = WrenchStamped {
                header: self.header(ns, &world),
                wrench: Wrench {
                    force: Vector3::from([s[0], s[1], s[2]]),
                    torque: Vector3::from([s[3], s[4], s[5]]),
                },
            };
            self.bag.write(&self.support.clone(), ns, &msg)?;
        }
        if !f.node_positions.is_empty() {
            let marker = surface_marker(
                self.header(ns, &world),
                "rheograsp",
                0,
                f.node_positions,
                f.surface_triangles,
                self.options.mesh_color,
            );
            self.bag.write(&self.mesh.clone(), ns, &marker)?;
            let cloud = node_cloud(self.header(ns, &world), f.node_positions, f.node_contact);
            self.bag.write(&self.nodes.clone(), ns, &cloud)?;
        }
        self.frames += 1;
        self.last_t = f.t;
        Ok(())
    }

    /// Frames recorded so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Finishes the bag; returns its folder.
    pub fn finish(self) -> Result<PathBuf, RecordError> {
        Ok(self.bag.finish()?)
    }
}

/// A closed surface for a 2D object of thickness `thickness` (m): the 2D
/// mesh triangles as front (+n·h/2) and back (−n·h/2) faces plus a side
/// wall of two triangles per boundary edge. The plane has origin `origin`
/// and in-plane axes `ex`, `ey` (unit, orthogonal; n = ex × ey). Returns the
/// 3D positions (front nodes 0..n, back nodes n..2n) and the triangles.
pub fn slab_surface(
    positions_2d: &[[f64; 2]],
    triangles_2d: &[[usize; 3]],
    boundary_edges: &[(usize, usize)],
    origin: [f64; 3],
    ex: [f64; 3],
    ey: [f64; 3],
    thickness: f64,
) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let n = [
        ex[1] * ey[2] - ex[2] * ey[1],
        ex[2] * ey[0] - ex[0] * ey[2],
        ex[0] * ey[1] - ex[1] * ey[0],
    ];
    let h = 0.5 * thickness;
    let np = positions_2d.len();
    let mut pos = Vec::with_capacity(2 * np);
    for side in [h, -h] {
        for p in positions_2d {
            pos.push(std::array::from_fn(|k| {
                origin[k] + p[0] * ex[k] + p[1] * ey[k] + side * n[k]
            }));
        }
    }
    let mut tris = Vec::with_capacity(2 * triangles_2d.len() + 2 * boundary_edges.len());
    for t in triangles_2d {
        tris.push(*t);
        tris.push([t[0] + np, t[2] + np, t[1] + np]);
    }
    for &(a, b) in boundary_edges {
        // Edge a→b runs counter-clockwise around the 2D region: the outward
        // side is to its right.
        tris.push([a, a + np, b + np]);
        tris.push([a, b + np, b]);
    }
    (pos, tris)
}
