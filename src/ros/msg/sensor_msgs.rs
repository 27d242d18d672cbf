//! sensor_msgs: `JointState`, `PointField`, `PointCloud2`, `CompressedImage`.

use serde::{Deserialize, Serialize};

use super::std_msgs::Header;
use crate::ros::ros_interface;

/// sensor_msgs/msg/JointState: positions (rad or m), velocities (rad/s or
/// m/s), efforts (N m or N) by joint name; each array has the length of
/// `name` or is empty.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
ros_interface!(JointState, "sensor_msgs", "msg", "JointState");

/// sensor_msgs/msg/PointField: one field of a `PointCloud2` point.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointField {
    pub name: String,
    /// Byte offset from the start of the point.
    pub offset: u32,
    /// One of the datatype constants.
    pub datatype: u8,
    /// Number of elements.
    pub count: u32,
}
ros_interface!(PointField, "sensor_msgs", "msg", "PointField");

impl PointField {
    pub const INT8: u8 = 1;
    pub const UINT8: u8 = 2;
    pub const INT16: u8 = 3;
    pub const UINT16: u8 = 4;
    pub const INT32: u8 = 5;
    pub const UINT32: u8 = 6;
    pub const FLOAT32: u8 = 7;
    pub const FLOAT64: u8 = 8;
}

/// sensor_msgs/msg/PointCloud2: points as a binary blob described by `fields`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub fields: Vec<PointField>,
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// `row_step * height` bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    pub is_dense: bool,
}
ros_interface!(PointCloud2, "sensor_msgs", "msg", "PointCloud2");

/// sensor_msgs/msg/CompressedImage (a field of `visualization_msgs/Marker`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}
ros_interface!(CompressedImage, "sensor_msgs", "msg", "CompressedImage");
