//! ROS 2 Jazzy message types, one module per package. Field names, types
//! and order follow the `.msg` files in `defs/` exactly; constants of the
//! `.msg` files are associated constants.

pub mod action_msgs;
pub mod builtin_interfaces;
pub mod control_msgs;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod std_srvs;
pub mod tf2_msgs;
pub mod trajectory_msgs;
pub mod unique_identifier_msgs;
pub mod visualization_msgs;
