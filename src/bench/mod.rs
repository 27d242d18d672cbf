//! Speed benchmarks of `rheograsp bench`: each module times one kind of run
//! through the library's public functions and prints a table of figures
//! (wall time, real-time factor, peak RSS). Build in release mode for
//! meaningful figures.

pub mod contact;
pub mod estimate;
pub mod fem3d;
pub mod hand;
pub mod rapier;
pub mod trial2d;

use rheograsp::trial::ResolvedTrial;
use std::path::PathBuf;

/// A structured 2D mesh size `NX x NY` (cells).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid2 {
    pub nx: usize,
    pub ny: usize,
}

impl Grid2 {
    /// Parses `NXxNY` (both ≥ 1), e.g. `8x8`.
    pub fn parse(s: &str) -> Result<Self, String> {
        s.split_once('x')
            .and_then(|(a, b)| Some((a.parse::<usize>().ok()?, b.parse::<usize>().ok()?)))
            .filter(|&(nx, ny)| nx >= 1 && ny >= 1)
            .map(|(nx, ny)| Grid2 { nx, ny })
            .ok_or_else(|| format!("expected NXxNY such as 4x4, got \"{s}\""))
    }
}

impl std::fmt::Display for Grid2 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.nx, self.ny)
    }
}

/// A 2D trial timed on several meshes.
pub struct TrialSweep {
    /// The trial file (for the header line).
    pub path: PathBuf,
    pub trial: ResolvedTrial,
    /// The `--integrator` spelling (for the header line).
    pub integrator: String,
    pub meshes: Vec<Grid2>,
    /// Runs per mesh, ≥ 1; the median wall time is printed.
    pub repeat: usize,
}

/// Peak resident set size in MB as a table cell ("n/a" when unknown).
fn rss_mb(kib: Option<u64>) -> String {
    kib.map(|k| format!("{:.0}", k as f64 / 1024.0))
        .unwrap_or_else(|| "n/a".into())
}
