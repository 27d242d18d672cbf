//! Scenes (thesis chapter 4): an object — uniform, layered or remeshed —
//! touched by any number of rigid instruments on scripted paths. The run is
//! the scene scenario ([`crate::scenario::scene`]) driving a
//! [`crate::world::World`]; [`config`] is the TOML format, [`run`] the 2D
//! result, [`run3d`] the 3D file format and result.

pub mod config;
pub mod output;
pub mod run;

pub use config::{
    load_scene, resolve_scene, KappaRule, SceneConfig, SceneError, SceneSettings, SceneSetup,
};
pub use output::{
    contact_benchmark, run_scene_file, run_setup, summary_json, write_scene_outputs, ContactBench,
    SceneRun,
};
pub use run::{run_scene, Contact, RemeshEvent, SceneResult, Snapshot};
pub mod run3d;
