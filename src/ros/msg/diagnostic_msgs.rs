//! diagnostic_msgs: `DiagnosticArray`, `DiagnosticStatus`, `KeyValue`.

use serde::{Deserialize, Serialize};

use super::std_msgs::Header;
use crate::ros::ros_interface;

/// diagnostic_msgs/msg/DiagnosticArray (`/diagnostics`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}
ros_interface!(DiagnosticArray, "diagnostic_msgs", "msg", "DiagnosticArray");

/// diagnostic_msgs/msg/DiagnosticStatus.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// `OK`, `WARN`, `ERROR` or `STALE` (`byte` in the `.msg`: one octet).
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}
ros_interface!(
    DiagnosticStatus,
    "diagnostic_msgs",
    "msg",
    "DiagnosticStatus"
);

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// diagnostic_msgs/msg/KeyValue.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}
ros_interface!(KeyValue, "diagnostic_msgs", "msg", "KeyValue");

impl KeyValue {
    pub fn new(key: impl Into<String>, value: impl ToString) -> Self {
        KeyValue {
            key: key.into(),
            value: value.to_string(),
        }
    }
}
