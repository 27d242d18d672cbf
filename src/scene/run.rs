//! The result of a 2D scene run, from the scene scenario
//! ([`crate::scenario::scene`]) driving a [`crate::world::World`].

use super::config::SceneSetup;
use crate::scenario::observe::ScenarioObserver;
use crate::scenario::scene::{run_contact_scene_observed, ContactRun, SceneSnapshot};
use crate::world::WorldError;

pub use crate::contact::contacts::RemeshEvent;

/// One node in contact (2D).
pub type Contact = crate::contact::contacts::Contact<2>;

/// Everything a 2D scene run produces (rows [Fx, Fy, Mz] and poses
/// [x, y, θ]; see [`ContactRun`]).
pub type SceneResult = ContactRun<2>;

/// A snapshot of a 2D scene: label, time, triangles (flat node ids),
/// node positions.
pub type Snapshot = SceneSnapshot<2>;

/// Runs a scene. `progress(fraction)` is called now and then.
pub fn run_scene(setup: &SceneSetup, progress: impl FnMut(f64)) -> Result<SceneResult, WorldError> {
    run_scene_observed(setup, progress, &mut ())
}

/// [`run_scene`] with an observer of every step (a ROS 2 bag).
pub fn run_scene_observed(
    setup: &SceneSetup,
    progress: impl FnMut(f64),
    observer: &mut impl ScenarioObserver<2>,
) -> Result<SceneResult, WorldError> {
    run_contact_scene_observed(
        &setup.model,
        &setup.instruments,
        &setup.interface_pairs,
        &setup.params(),
        progress,
        observer,
    )
}
