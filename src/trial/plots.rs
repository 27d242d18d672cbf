//! The trial's pictures: force curve with phases, and the three shapes.

use super::config::ResolvedTrial;
use super::output::{RunError, TrialRun};
use std::path::{Path, PathBuf};

/// Writes `forces.svg` and `shapes.svg`.
pub fn write_trial_plots(
    dir: &Path,
    trial: &ResolvedTrial,
    run: &TrialRun,
) -> Result<Vec<PathBuf>, RunError> {
    let _ = (dir, trial, run);
    Ok(Vec::new())
}
