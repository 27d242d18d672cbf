//! trajectory_msgs: joint and multi-DOF joint trajectories.

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Duration;
use super::geometry_msgs::{Transform, Twist};
use super::std_msgs::Header;
use crate::ros::ros_interface;

/// trajectory_msgs/msg/JointTrajectory.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<JointTrajectoryPoint>,
}
ros_interface!(JointTrajectory, "trajectory_msgs", "msg", "JointTrajectory");

/// trajectory_msgs/msg/JointTrajectoryPoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
    pub effort: Vec<f64>,
    pub time_from_start: Duration,
}
ros_interface!(
    JointTrajectoryPoint,
    "trajectory_msgs",
    "msg",
    "JointTrajectoryPoint"
);

/// trajectory_msgs/msg/MultiDOFJointTrajectory.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiDOFJointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<MultiDOFJointTrajectoryPoint>,
}
ros_interface!(
    MultiDOFJointTrajectory,
    "trajectory_msgs",
    "msg",
    "MultiDOFJointTrajectory"
);

/// trajectory_msgs/msg/MultiDOFJointTrajectoryPoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiDOFJointTrajectoryPoint {
    pub transforms: Vec<Transform>,
    pub velocities: Vec<Twist>,
    pub accelerations: Vec<Twist>,
    pub time_from_start: Duration,
}
ros_interface!(
    MultiDOFJointTrajectoryPoint,
    "trajectory_msgs",
    "msg",
    "MultiDOFJointTrajectoryPoint"
);
