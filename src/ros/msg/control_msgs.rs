//! control_msgs (5.x, as released for Jazzy): `GripperCommand` message,
//! the `GripperCommand` and `FollowJointTrajectory` actions, and the
//! tolerances of the latter.
//!
//! An action `A` has three parts, each a message type of its own:
//! `A_Goal`, `A_Result`, `A_Feedback` (type names
//! `control_msgs/action/A_Goal`, ...). ros2-client's `ActionServer<G, R, F>`
//! takes these three and builds the DDS types of the goal, result and
//! feedback topics and services from `action_type_name()`.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Duration;
use super::std_msgs::Header;
use super::trajectory_msgs::{
    JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint,
};
use crate::ros::ros_interface;

/// control_msgs/msg/GripperCommand.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GripperCommand {
    /// Target gap (m) or joint position.
    pub position: f64,
    /// Effort limit (N); 0 or negative: none.
    pub max_effort: f64,
}
ros_interface!(GripperCommand, "control_msgs", "msg", "GripperCommand");

/// control_msgs/action/GripperCommand goal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GripperCommandGoal {
    pub command: GripperCommand,
}
ros_interface!(
    GripperCommandGoal,
    "control_msgs",
    "action",
    "GripperCommand_Goal"
);

/// control_msgs/action/GripperCommand result.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GripperCommandResult {
    /// Gap (m).
    pub position: f64,
    /// Effort (N).
    pub effort: f64,
    /// True iff the gripper exerts max effort and does not move.
    pub stalled: bool,
    /// True iff the position reached the commanded set point.
    pub reached_goal: bool,
}
ros_interface!(
    GripperCommandResult,
    "control_msgs",
    "action",
    "GripperCommand_Result"
);

/// control_msgs/action/GripperCommand feedback (same fields as the result).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GripperCommandFeedback {
    pub position: f64,
    pub effort: f64,
    pub stalled: bool,
    pub reached_goal: bool,
}
ros_interface!(
    GripperCommandFeedback,
    "control_msgs",
    "action",
    "GripperCommand_Feedback"
);

/// The ros2-client action type name of control_msgs/action/GripperCommand.
pub fn gripper_command_action_type_name() -> ros2_client::ActionTypeName {
    ros2_client::ActionTypeName::new("control_msgs", "GripperCommand")
}

/// control_msgs/msg/JointTolerance: 0 = unspecified, -1 = no limit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTolerance {
    pub name: String,
    /// rad or m.
    pub position: f64,
    /// rad/s or m/s.
    pub velocity: f64,
    /// rad/s² or m/s².
    pub acceleration: f64,
}
ros_interface!(JointTolerance, "control_msgs", "msg", "JointTolerance");

/// control_msgs/msg/JointComponentTolerance (multi-DOF joints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointComponentTolerance {
    pub joint_name: String,
    /// One of the component constants.
    pub component: u16,
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
}
ros_interface!(
    JointComponentTolerance,
    "control_msgs",
    "msg",
    "JointComponentTolerance"
);

impl JointComponentTolerance {
    pub const X_AXIS: u16 = 1;
    pub const Y_AXIS: u16 = 2;
    pub const Z_AXIS: u16 = 3;
    pub const TRANSLATION: u16 = 4;
    pub const ROTATION: u16 = 5;
}

/// control_msgs/action/FollowJointTrajectory goal.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryGoal {
    pub trajectory: JointTrajectory,
    pub multi_dof_trajectory: MultiDOFJointTrajectory,
    pub path_tolerance: Vec<JointTolerance>,
    pub component_path_tolerance: Vec<JointComponentTolerance>,
    pub goal_tolerance: Vec<JointTolerance>,
    pub component_goal_tolerance: Vec<JointComponentTolerance>,
    pub goal_time_tolerance: Duration,
}
ros_interface!(
    FollowJointTrajectoryGoal,
    "control_msgs",
    "action",
    "FollowJointTrajectory_Goal"
);

/// control_msgs/action/FollowJointTrajectory result.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryResult {
    /// One of the error code constants.
    pub error_code: i32,
    pub error_string: String,
}
ros_interface!(
    FollowJointTrajectoryResult,
    "control_msgs",
    "action",
    "FollowJointTrajectory_Result"
);

impl FollowJointTrajectoryResult {
    pub const SUCCESSFUL: i32 = 0;
    pub const INVALID_GOAL: i32 = -1;
    pub const INVALID_JOINTS: i32 = -2;
    pub const OLD_HEADER_TIMESTAMP: i32 = -3;
    pub const PATH_TOLERANCE_VIOLATED: i32 = -4;
    pub const GOAL_TOLERANCE_VIOLATED: i32 = -5;
}

/// control_msgs/action/FollowJointTrajectory feedback.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryFeedback {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub desired: JointTrajectoryPoint,
    pub actual: JointTrajectoryPoint,
    pub error: JointTrajectoryPoint,
    pub multi_dof_joint_names: Vec<String>,
    pub multi_dof_desired: MultiDOFJointTrajectoryPoint,
    pub multi_dof_actual: MultiDOFJointTrajectoryPoint,
    pub multi_dof_error: MultiDOFJointTrajectoryPoint,
}
ros_interface!(
    FollowJointTrajectoryFeedback,
    "control_msgs",
    "action",
    "FollowJointTrajectory_Feedback"
);

/// The ros2-client action type name of control_msgs/action/FollowJointTrajectory.
pub fn follow_joint_trajectory_action_type_name() -> ros2_client::ActionTypeName {
    ros2_client::ActionTypeName::new("control_msgs", "FollowJointTrajectory")
}
