//! The ROS 2 node (`rheograsp node`): a simulated, graspable food item on
//! a ROS 2 graph, with ros2-client (RustDDS) on a tokio runtime.
//!
//! Layout, one idea per module:
//! - [`sim`]: the [`NodeSimulation`] trait, the boundary to the physics;
//! - [`physics`]: the physics thread that owns the simulation, with bounded
//!   channels in and out;
//! - [`ros`]: the DDS side (topics, service, diagnostics) and [`run_node`];
//! - [`actions`]: GripperCommand and FollowJointTrajectory servers;
//! - [`validate`], [`trajectory`]: checking and sampling commands;
//! - [`convert`]: snapshots to messages; [`qos`]: every endpoint's QoS;
//! - [`env`]: `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`,
//!   `ROS_LOCALHOST_ONLY`; [`config`]: `config/node.toml`;
//! - [`netns`]: the loopback-only check the tests and demos run first.

pub mod actions;
pub mod config;
pub mod convert;
pub mod env;
pub mod netns;
pub mod physics;
pub mod qos;
pub mod ros;
pub mod scene;
pub mod shm;
pub mod sim;
pub mod trajectory;
pub mod validate;

pub use config::{ClockMode, NodeConfig, NodeConfigError};
pub use env::{DiscoveryRange, RosEnvironment};
pub use physics::{HookContext, HookFactory, StepHook};
pub use ros::{run_node, NodeError, RunOptions};
pub use scene::{build_simulation, GraspNodeSim, SceneBuildError};
pub use sim::{
    FrameSpec, JointCommand, JointTarget, LinkContact, NodeSimulation, Rejected, Snapshot,
    StepFailed,
};
