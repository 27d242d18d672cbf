//! Grasping a rheological object with a robot hand: the coupled simulation
//! [`GraspSim`] (a [`crate::hand::HandSim`] and a free FE object on a table
//! in a [`crate::world::World`]), scripted grasp trials
//! (`rheograsp grasp`), parameter sweeps (`rheograsp batch`) and their
//! outputs.
//!
//! * [`config`] — the trial file (TOML);
//! * [`scene`] — the resolved scene ([`GraspScene`]);
//! * [`fingers`] — finger collision shapes as instruments, pose and wrench maps;
//! * [`sim`] — the coupled step and its staggering;
//! * [`surface`] — surface facets, rigid-motion removal, dents;
//! * [`script`] — the timed script and the trial run with its metrics;
//! * [`output`] — summary.json, CSV, plots, shapes, the ROS 2 bag;
//! * [`batch`] — cartesian sweeps over a trial;
//! * [`bench`] — real-time factors of trials.

// GraspError carries file names and the world's and hand's errors by value;
// it is built only on the (cold) error path.
#![allow(clippy::result_large_err)]

pub mod batch;
pub mod bench;
pub mod config;
pub mod error;
pub mod fingers;
pub mod output;
pub mod scene;
pub mod script;
pub mod sim;
pub mod surface;

pub use config::GraspTrialConfig;
pub use error::GraspError;
pub use scene::{resolve_scene, GraspScene, ObjectModel};

pub use script::{load_grasp_trial, run_grasp, GraspRun, GraspTrial};
pub use sim::GraspSim;
