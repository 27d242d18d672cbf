//! `rheograsp trial FILE [--out DIR] [--quiet]`.

use super::progress::LazyProgress;
use anyhow::Result;
use clap::Args;
use rheograsp::trial::config::load_trial;
use rheograsp::trial::output::{run_trial, run_trial_3d, write_outputs, TrialRun};
use rheograsp::trial::ResolvedTrial;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct TrialArgs {
    /// Trial file (see config/trials/).
    file: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// A loaded and validated trial with where to write it.
pub struct TrialCommand {
    trial: ResolvedTrial,
    out: PathBuf,
    quiet: bool,
}

impl TrialArgs {
    pub fn resolve(self) -> Result<TrialCommand> {
        Ok(TrialCommand {
            trial: load_trial(&self.file)?,
            out: self.out,
            quiet: self.quiet,
        })
    }
}

pub fn run(cmd: TrialCommand) -> Result<()> {
    let TrialCommand { trial, out, quiet } = cmd;
    let mut progress = LazyProgress::new(quiet);
    if trial.config.object.dimension == 3 {
        let run = run_trial_3d(&trial, |f| progress.update(f))?;
        progress.finish();
        report(&trial, &run, &out)
    } else {
        let run = run_trial(&trial, |f| progress.update(f))?;
        progress.finish();
        report(&trial, &run, &out)
    }
}

fn report<const D: usize>(trial: &ResolvedTrial, run: &TrialRun<D>, out: &Path) -> Result<()> {
    let written = write_outputs(out, trial, run)?;
    let r = &run.result;
    println!(
        "trial '{}' ({}D, {:?} strain): {} nodes, {} elements, {} steps in {:.3} s",
        trial.config.name,
        D,
        trial.model_options.strain,
        run.model.mesh.n_nodes(),
        run.model.mesh.n_elements(),
        r.steps,
        run.wall_time
    );
    println!(
        "peak bottom force {:.4} N, at end of hold {:.4} N, residual top-centre dent {:.4} mm",
        r.peak_bottom_force,
        r.bottom_force_end_of_hold,
        r.residual_top_center * 1e3
    );
    let is_vtu = |p: &&PathBuf| p.extension().is_some_and(|e| e == "vtu");
    let others: Vec<PathBuf> = written.iter().filter(|p| !is_vtu(p)).cloned().collect();
    super::print_written(&others);
    println!(
        "  {} ({} .vtu snapshots)",
        out.join("shapes/").display(),
        written.iter().filter(is_vtu).count()
    );
    Ok(())
}
