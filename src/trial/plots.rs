//! The trial's pictures: `forces.svg` (bottom and pusher force with the
//! push, hold and recovery phases shaded) and `shapes.svg` (initial, held and
//! final meshes overlaid).

use super::config::ResolvedTrial;
use super::output::{RunError, TrialRun};
use crate::output::plot::{write_force_plot, write_shapes_plot};
use std::path::{Path, PathBuf};

/// Writes `forces.svg` and, for 2D objects, `shapes.svg` into `dir` (3D
/// shapes go to the VTK series).
pub fn write_trial_plots<const D: usize>(
    dir: &Path,
    trial: &ResolvedTrial,
    run: &TrialRun<D>,
) -> Result<Vec<PathBuf>, RunError> {
    let p = &trial.config.protocol;
    let r = &run.result;
    let perr = |path: &Path, e: crate::output::plot::PlotError| RunError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let phases = vec![
        ("push".to_string(), 0.0, p.t_push),
        ("hold".to_string(), p.t_push, p.t_release()),
        ("recover".to_string(), p.t_release(), p.total_time()),
    ]
    .into_iter()
    .filter(|(_, a, b)| b > a)
    .collect::<Vec<_>>();
    let forces = dir.join("forces.svg");
    write_force_plot(
        &forces,
        &r.t,
        &r.bottom_force,
        &r.pusher_force,
        &phases,
        &format!(
            "{}: force on the bottom and of the pusher",
            trial.config.name
        ),
    )
    .map_err(|e| perr(&forces, e))?;
    if D != 2 {
        return Ok(vec![forces]);
    }
    let tris: Vec<[usize; 3]> = run
        .model
        .mesh
        .element_iter()
        .map(|e| [e[0], e[1], e[2]])
        .collect();
    let shapes: Vec<(String, Vec<[f64; 2]>)> = r
        .shapes
        .iter()
        .filter(|(n, _, _)| n == "initial" || n == "held" || n == "final")
        .map(|(n, t, pos)| {
            (
                format!("{n} (t = {t:.1} s)"),
                pos.iter().map(|q| [q[0], q[1]]).collect(),
            )
        })
        .collect();
    let shapes_path = dir.join("shapes.svg");
    write_shapes_plot(
        &shapes_path,
        &format!("{}: initial, held and final shapes", trial.config.name),
        &tris,
        &shapes,
    )
    .map_err(|e| perr(&shapes_path, e))?;
    Ok(vec![forces, shapes_path])
}
