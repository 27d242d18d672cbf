//! Shared memory for co-located planners (iceoryx2, IPC service type).
//!
//! Three services, named from [`ShmConfig::prefix`] (default `rheograsp`):
//!
//! | service | pattern | payload | direction |
//! |---|---|---|---|
//! | `<prefix>/state` | publish–subscribe | [`StateSample`] | node → planners, one per physics step |
//! | `<prefix>/state/event` | event | – | notified after each state sample |
//! | `<prefix>/command` | publish–subscribe | [`CommandSample`] | planners → node |
//!
//! The node side is [`StatePublisher`] and [`CommandSubscriber`]; a Rust
//! planner uses [`StateSubscriber`] and [`CommandPublisher`]. The Python side
//! (`launch_scripts/iceoryx2_*.py`, PyPI `iceoryx2` 0.10.0, the same release as
//! the crate) mirrors the payloads with ctypes.
//!
//! iceoryx2 ports of the `ipc::Service` type are not `Send`: create them on the
//! thread that uses them (the physics thread for the node side).
//!
//! This module is middleware: the physics library does not depend on it.

pub mod bench;
mod client;
mod command;
mod config;
mod layout;
mod node;
mod state;

pub use client::{CommandPublisher, StateSubscriber};
pub use command::{validate_command, CommandRejection, CommandSubscriber, RejectCounts};
pub use config::{ShmConfig, ShmError};
pub use layout::{
    command_layout, state_layout, CommandSample, FieldLayout, StateSample, COMMAND_MODE_POSITION,
    COMMAND_SAMPLE_SIZE, MAX_JOINTS, MAX_LINKS, MAX_NODES, STATE_FLAG_CONTACT, STATE_SAMPLE_SIZE,
};
pub use node::{cleanup_dead_nodes, CleanupReport};
pub use state::StatePublisher;
