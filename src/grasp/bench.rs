//! Speed of grasp trials: real-time factor (simulated / wall time) of a
//! trial file, the median of `repeat` runs on one thread, for
//! `rheograsp bench --grasp`.

use super::error::GraspError;
use super::script::{load_grasp_trial, run_grasp};
use std::path::Path;

/// Timing of one trial.
#[derive(Debug, Clone)]
pub struct GraspTiming {
    pub name: String,
    pub dimension: usize,
    pub nodes: usize,
    pub elements: usize,
    pub steps: usize,
    /// Simulated time (s).
    pub duration: f64,
    /// Median wall time (s).
    pub wall_time: f64,
    /// Mean wall time (s) of one `World::step` of the object without a
    /// contact onset or loss, and the number of such steps (the run of
    /// the median wall time).
    pub world_step_quiet: f64,
    pub world_steps_quiet: usize,
    /// Mean wall time (s) of one `World::step`, every step.
    pub world_step: f64,
}

impl GraspTiming {
    /// Simulated seconds per wall second.
    pub fn real_time_factor(&self) -> f64 {
        self.duration / self.wall_time.max(1e-12)
    }
}

/// Times `path` `repeat` (≥ 1) times.
pub fn time_grasp_trial(path: &Path, repeat: usize) -> Result<GraspTiming, GraspError> {
    let trial = load_grasp_trial(path)?;
    let mut runs = Vec::new();
    for _ in 0..repeat.max(1) {
        runs.push(run_grasp(&trial, &mut (), |_| {})?);
    }
    runs.sort_by(|a, b| a.wall_time.total_cmp(&b.wall_time));
    let r = &runs[runs.len() / 2];
    let w = r.world_step_time;
    Ok(GraspTiming {
        name: trial.config.name.clone(),
        dimension: r.dimension,
        nodes: r.n_nodes,
        elements: r.n_elements,
        steps: r.steps,
        duration: r.duration,
        wall_time: r.wall_time,
        world_step_quiet: w.quiet_mean(),
        world_steps_quiet: w.quiet_steps,
        world_step: w.total / w.steps.max(1) as f64,
    })
}
