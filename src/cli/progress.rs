//! A progress bar for long runs.

use indicatif::{ProgressBar, ProgressStyle};
use std::time::{Duration, Instant};

/// A progress bar on stderr that appears only once a run has taken > 1 s.
pub struct LazyProgress {
    start: Instant,
    bar: Option<ProgressBar>,
    quiet: bool,
}

impl LazyProgress {
    /// A bar that never shows when `quiet`.
    pub fn new(quiet: bool) -> Self {
        Self {
            start: Instant::now(),
            bar: None,
            quiet,
        }
    }

    /// Sets the completed fraction (0..=1).
    pub fn update(&mut self, frac: f64) {
        if self.quiet {
            return;
        }
        if self.bar.is_none() && self.start.elapsed() > Duration::from_secs(1) {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent}% (eta {eta})")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            self.bar = Some(bar);
        }
        if let Some(b) = &self.bar {
            b.set_position((frac.clamp(0.0, 1.0) * 1000.0) as u64);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
