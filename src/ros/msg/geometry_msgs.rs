//! geometry_msgs: vectors, points, poses, transforms, wrenches, twists.

use serde::{Deserialize, Serialize};

use super::std_msgs::Header;
use crate::ros::ros_interface;

/// geometry_msgs/msg/Vector3.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_interface!(Vector3, "geometry_msgs", "msg", "Vector3");

impl From<[f64; 3]> for Vector3 {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Vector3 { x, y, z }
    }
}

/// geometry_msgs/msg/Point (m).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}
ros_interface!(Point, "geometry_msgs", "msg", "Point");

impl From<[f64; 3]> for Point {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Point { x, y, z }
    }
}

/// geometry_msgs/msg/Quaternion (x, y, z, w); the `.msg` default is the
/// identity (w = 1), and so is `Default`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}
ros_interface!(Quaternion, "geometry_msgs", "msg", "Quaternion");

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// geometry_msgs/msg/Pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}
ros_interface!(Pose, "geometry_msgs", "msg", "Pose");

/// geometry_msgs/msg/Transform.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}
ros_interface!(Transform, "geometry_msgs", "msg", "Transform");

/// geometry_msgs/msg/TransformStamped: the pose of `child_frame_id` in
/// `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    pub header: Header,
    pub child_frame_id: String,
    pub transform: Transform,
}
ros_interface!(TransformStamped, "geometry_msgs", "msg", "TransformStamped");

/// geometry_msgs/msg/Wrench: force (N) and torque (N m).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}
ros_interface!(Wrench, "geometry_msgs", "msg", "Wrench");

/// geometry_msgs/msg/WrenchStamped.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}
ros_interface!(WrenchStamped, "geometry_msgs", "msg", "WrenchStamped");

/// geometry_msgs/msg/Twist: linear (m/s) and angular (rad/s) velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}
ros_interface!(Twist, "geometry_msgs", "msg", "Twist");
