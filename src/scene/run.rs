//! The result of a 2D scene run, from the scene scenario
//! ([`crate::scenario::scene`]) driving a [`crate::world::World`].

use super::config::SceneSetup;
use crate::fem::{FeModel, State};
use crate::scenario::observe::ScenarioObserver;
use crate::scenario::scene::run_contact_scene_observed;
use crate::world::WorldError;

pub use crate::contact::contacts::RemeshEvent;

/// One node in contact (2D).
pub type Contact = crate::contact::contacts::Contact<2>;

/// A snapshot: label, time, mesh triangles, node positions.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub label: String,
    pub t: f64,
    pub triangles: Vec<[usize; 3]>,
    pub positions: Vec<[f64; 2]>,
}

/// Everything a scene run produces.
#[derive(Debug, Clone)]
pub struct SceneResult {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Bottom (fixed nodes) force, compressive positive (N); 0 if no fixed bottom.
    pub bottom_force: Vec<f64>,
    /// Per sample, per instrument: [Fx, Fy, torque] — the force of the
    /// instrument on the object (N) and its moment about the instrument's
    /// reference point (N·m, counter-clockwise positive).
    pub instrument_forces: Vec<Vec<[f64; 3]>>,
    /// Per sample, per instrument: number of nodes in contact.
    pub contact_counts: Vec<Vec<usize>>,
    /// Per sample, per instrument: pose [x, y, angle].
    pub poses: Vec<Vec<[f64; 3]>>,
    pub snapshots: Vec<Snapshot>,
    /// Per instrument: first onset and last loss (s); loss None if still
    /// in contact at the end (or never touched).
    pub onset: Vec<Option<f64>>,
    pub loss: Vec<Option<f64>>,
    /// Every (time, node, instrument, true = onset / false = loss) event.
    pub events: Vec<(f64, usize, usize, bool)>,
    /// Time at which κ switched to −1, if it did; number of switches.
    pub kappa_switch: Option<f64>,
    pub kappa_switches: usize,
    /// Largest depth of any node inside any instrument at any step end (m).
    pub max_penetration: f64,
    /// Largest |u_a − u_b| over the layer interface pairs at any step end (m).
    pub max_interface_gap: f64,
    pub steps: usize,
    pub solves: usize,
    pub remeshes: Vec<RemeshEvent>,
    pub final_state: State,
    pub final_model: FeModel<2>,
    /// Seconds of wall time of the loop.
    pub wall_time: f64,
    /// KKT factorizations performed.
    pub factorizations: usize,
}

fn row3(v: &[f64]) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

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
    let r = run_contact_scene_observed(
        &setup.model,
        &setup.instruments,
        &setup.interface_pairs,
        &setup.params(),
        progress,
        observer,
    )?;
    Ok(SceneResult {
        t: r.t,
        bottom_force: r.bottom_force,
        instrument_forces: r
            .instrument_forces
            .iter()
            .map(|row| row.iter().map(|v| row3(v)).collect())
            .collect(),
        contact_counts: r.contact_counts,
        poses: r
            .poses
            .iter()
            .map(|row| row.iter().map(|v| row3(v)).collect())
            .collect(),
        snapshots: r
            .snapshots
            .into_iter()
            .map(|s| Snapshot {
                label: s.label,
                t: s.t,
                triangles: s.elements.chunks(3).map(|e| [e[0], e[1], e[2]]).collect(),
                positions: s.positions.iter().map(|p| [p.x, p.y]).collect(),
            })
            .collect(),
        onset: r.onset,
        loss: r.loss,
        events: r.events,
        kappa_switch: r.kappa_switch,
        kappa_switches: r.kappa_switches,
        max_penetration: r.max_penetration,
        max_interface_gap: r.max_interface_gap,
        steps: r.steps,
        solves: r.solves,
        remeshes: r.remeshes,
        final_state: r.final_state,
        final_model: r.final_model,
        wall_time: r.wall_time,
        factorizations: r.factorizations,
    })
}
