//! Scenes (thesis chapter 4): an object — uniform, layered or remeshed —
//! touched by any number of rigid instruments on scripted paths. See
//! [`run`] for the time loop and [`config`] for the TOML format.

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
pub use run::{run_scene, Contact, RemeshEvent, RunError, SceneResult, Snapshot};
pub mod run3d;
