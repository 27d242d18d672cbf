//! unique_identifier_msgs: `UUID` (action goal ids).

use serde::{Deserialize, Serialize};

use crate::ros::ros_interface;

/// unique_identifier_msgs/msg/UUID: 16 bytes, a fixed array (no length on
/// the wire).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct UUID {
    pub uuid: [u8; 16],
}
ros_interface!(UUID, "unique_identifier_msgs", "msg", "UUID");
