//! std_msgs: `Header`, `String`, `ColorRGBA`.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use crate::ros::ros_interface;

/// std_msgs/msg/Header: time stamp and frame of stamped data.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: std::string::String,
}
ros_interface!(Header, "std_msgs", "msg", "Header");

impl Header {
    /// A header at `stamp_ns` (ns) in frame `frame_id`.
    pub fn new(stamp_ns: i64, frame_id: impl Into<std::string::String>) -> Self {
        Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: frame_id.into(),
        }
    }
}

/// std_msgs/msg/String (used by `/robot_description`).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct String {
    pub data: std::string::String,
}
ros_interface!(String, "std_msgs", "msg", "String");

/// std_msgs/msg/ColorRGBA, components in [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRGBA {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}
ros_interface!(ColorRGBA, "std_msgs", "msg", "ColorRGBA");
