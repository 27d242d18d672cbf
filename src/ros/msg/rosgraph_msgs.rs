//! rosgraph_msgs: `Clock` (`/clock`).

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use crate::ros::ros_interface;

/// rosgraph_msgs/msg/Clock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Clock {
    pub clock: Time,
}
ros_interface!(Clock, "rosgraph_msgs", "msg", "Clock");
