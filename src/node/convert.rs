//! Snapshots to ROS 2 messages (pure functions, tested without DDS).

use super::sim::{FrameSpec, LinkContact, Snapshot};
use crate::ros::msg::builtin_interfaces::Time;
use crate::ros::msg::geometry_msgs::{
    Point, Pose, Quaternion, Transform, TransformStamped, Vector3, Wrench, WrenchStamped,
};
use crate::ros::msg::sensor_msgs::{JointState, PointCloud2, PointField};
use crate::ros::msg::std_msgs::{ColorRGBA, Header};
use crate::ros::msg::tf2_msgs::TFMessage;
use crate::ros::msg::visualization_msgs::Marker;
use nalgebra::{Isometry3, Vector3 as V3};

/// Header with a stamp in ns and a frame id.
pub fn header(stamp_ns: i64, frame_id: &str) -> Header {
    Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: frame_id.to_string(),
    }
}

fn vec3(v: &V3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// geometry_msgs/Transform of an isometry.
pub fn transform(x: &Isometry3<f64>) -> Transform {
    let q = x.rotation.quaternion();
    Transform {
        translation: vec3(&x.translation.vector),
        rotation: Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    }
}

/// `/joint_states`.
pub fn joint_state(snap: &Snapshot, names: &[String], stamp_ns: i64) -> JointState {
    JointState {
        header: header(stamp_ns, ""),
        name: names.to_vec(),
        position: snap.joint_position.clone(),
        velocity: snap.joint_velocity.clone(),
        effort: snap.joint_effort.clone(),
    }
}

/// `/tf` (moving frames) from a snapshot.
pub fn tf_moving(snap: &Snapshot, frames: &[FrameSpec], prefix: &str, stamp_ns: i64) -> TFMessage {
    let transforms = frames
        .iter()
        .filter(|f| f.fixed.is_none())
        .zip(&snap.moving_transforms)
        .map(|(f, x)| TransformStamped {
            header: header(stamp_ns, &format!("{prefix}{}", f.parent)),
            child_frame_id: format!("{prefix}{}", f.child),
            transform: transform(x),
        })
        .collect();
    TFMessage { transforms }
}

/// `/tf_static` (fixed frames).
pub fn tf_static(frames: &[FrameSpec], prefix: &str, stamp_ns: i64) -> TFMessage {
    let transforms = frames
        .iter()
        .filter_map(|f| {
            f.fixed.as_ref().map(|x| TransformStamped {
                header: header(stamp_ns, &format!("{prefix}{}", f.parent)),
                child_frame_id: format!("{prefix}{}", f.child),
                transform: transform(x),
            })
        })
        .collect();
    TFMessage { transforms }
}

/// `/rheograsp/contact/<link>`: the wrench on the link from the object,
/// expressed in the link frame (force rotated by `R_LW`, torque about the
/// link origin rotated likewise).
pub fn contact_wrench(c: &LinkContact, frame_id: &str, stamp_ns: i64) -> WrenchStamped {
    let r_lw = c.X_WL.rotation.inverse();
    WrenchStamped {
        header: header(stamp_ns, frame_id),
        wrench: Wrench {
            force: vec3(&(r_lw * c.f_W)),
            torque: vec3(&(r_lw * c.tau_W)),
        },
    }
}

/// `/rheograsp/support_wrench` in the world frame.
pub fn support_wrench(snap: &Snapshot, world_frame: &str, stamp_ns: i64) -> WrenchStamped {
    WrenchStamped {
        header: header(stamp_ns, world_frame),
        wrench: Wrench {
            force: vec3(&snap.support_force_W),
            torque: vec3(&snap.support_torque_W),
        },
    }
}

/// `/rheograsp/mesh`: a TRIANGLE_LIST marker of the deformed surface in
/// the world frame, three points per triangle; nodes touching a link are
/// coloured red, the others a sweets beige (per-vertex colours).
pub fn mesh_marker(snap: &Snapshot, world_frame: &str, stamp_ns: i64) -> Marker {
    let tris = &snap.surface_triangles;
    let mut points = Vec::with_capacity(tris.len() * 3);
    let mut colors = Vec::with_capacity(tris.len() * 3);
    let free = ColorRGBA {
        r: 0.93,
        g: 0.84,
        b: 0.68,
        a: 1.0,
    };
    let touching = ColorRGBA {
        r: 0.85,
        g: 0.1,
        b: 0.1,
        a: 1.0,
    };
    for t in tris.iter() {
        for &i in t {
            let p = snap.node_positions[i as usize];
            points.push(Point {
                x: p[0],
                y: p[1],
                z: p[2],
            });
            colors.push(if snap.node_contact[i as usize] {
                touching
            } else {
                free
            });
        }
    }
    Marker {
        header: header(stamp_ns, world_frame),
        ns: "rheograsp".into(),
        id: 0,
        type_: Marker::TRIANGLE_LIST,
        action: Marker::ADD,
        pose: Pose {
            position: Point::default(),
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
        scale: Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        },
        color: free,
        points,
        colors,
        ..Default::default()
    }
}

/// Bytes per point of `/rheograsp/nodes`: x, y, z float32 and contact
/// uint8, padded to 16.
pub const NODE_POINT_STEP: u32 = 16;

/// `/rheograsp/nodes`: PointCloud2 (height 1) with float32 `x`, `y`, `z`
/// (offsets 0, 4, 8) and uint8 `contact` (offset 12, 1 = touching),
/// little endian, world frame.
pub fn node_cloud(snap: &Snapshot, world_frame: &str, stamp_ns: i64) -> PointCloud2 {
    let n = snap.node_positions.len();
    let mut data = vec![0u8; n * NODE_POINT_STEP as usize];
    for (k, (p, c)) in snap
        .node_positions
        .iter()
        .zip(&snap.node_contact)
        .enumerate()
    {
        let o = k * NODE_POINT_STEP as usize;
        for (d, v) in p.iter().enumerate() {
            data[o + 4 * d..o + 4 * d + 4].copy_from_slice(&(*v as f32).to_le_bytes());
        }
        data[o + 12] = u8::from(*c);
    }
    let field = |name: &str, offset, datatype| PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    };
    PointCloud2 {
        header: header(stamp_ns, world_frame),
        height: 1,
        width: n as u32,
        fields: vec![
            field("x", 0, PointField::FLOAT32),
            field("y", 4, PointField::FLOAT32),
            field("z", 8, PointField::FLOAT32),
            field("contact", 12, PointField::UINT8),
        ],
        is_bigendian: false,
        point_step: NODE_POINT_STEP,
        row_step: NODE_POINT_STEP * n as u32,
        data,
        is_dense: true,
    }
}
