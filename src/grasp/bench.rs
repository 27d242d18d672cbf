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
    let mut walls = Vec::new();
    let mut last = None;
    for _ in 0..repeat.max(1) {
        let r = run_grasp(&trial, &mut (), |_| {})?;
        walls.push(r.wall_time);
        last = Some(r);
    }
    walls.sort_by(f64::total_cmp);
    let r = last.expect("at least one run");
    Ok(GraspTiming {
        name: trial.config.name.clone(),
        dimension: r.dimension,
        nodes: r.n_nodes,
        elements: r.n_elements,
        steps: r.steps,
        duration: r.duration,
        wall_time: walls[walls.len() / 2],
    })
}
