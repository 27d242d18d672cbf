//! action_msgs: goal info and status. ros2-client's action client and
//! server carry their own copies of these; these are for bags and tests.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use super::unique_identifier_msgs::UUID;
use crate::ros::ros_interface;

/// action_msgs/msg/GoalInfo.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GoalInfo {
    pub goal_id: UUID,
    /// When the goal was accepted.
    pub stamp: Time,
}
ros_interface!(GoalInfo, "action_msgs", "msg", "GoalInfo");

/// action_msgs/msg/GoalStatus.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GoalStatus {
    pub goal_info: GoalInfo,
    /// One of the `STATUS_*` constants.
    pub status: i8,
}
ros_interface!(GoalStatus, "action_msgs", "msg", "GoalStatus");

impl GoalStatus {
    pub const STATUS_UNKNOWN: i8 = 0;
    pub const STATUS_ACCEPTED: i8 = 1;
    pub const STATUS_EXECUTING: i8 = 2;
    pub const STATUS_CANCELING: i8 = 3;
    pub const STATUS_SUCCEEDED: i8 = 4;
    pub const STATUS_CANCELED: i8 = 5;
    pub const STATUS_ABORTED: i8 = 6;
}

/// action_msgs/msg/GoalStatusArray.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GoalStatusArray {
    pub status_list: Vec<GoalStatus>,
}
ros_interface!(GoalStatusArray, "action_msgs", "msg", "GoalStatusArray");
