//! `rheograsp trial FILE [--out DIR] [--bag] [--quiet]`.

use super::progress::LazyProgress;
use anyhow::Result;
use clap::Args;
use rheograsp::output::atomic::StagedDir;
use rheograsp::ros::scenario::ScenarioBag;
use rheograsp::scenario::observe::ScenarioObserver;
use rheograsp::trial::config::load_trial;
use rheograsp::trial::output::{
    build_model, build_model_3d, run_model_observed, write_outputs, TrialRun,
};
use rheograsp::trial::ResolvedTrial;
use rheograsp::world::{Dim, DimOps};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct TrialArgs {
    /// Trial file (see config/trials/).
    file: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Also write a ROS 2 bag folder DIR/bag (ros2 bag play, Foxglove).
    #[arg(long)]
    bag: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// A loaded and validated trial with where to write it.
pub struct TrialCommand {
    trial: ResolvedTrial,
    out: PathBuf,
    bag: bool,
    quiet: bool,
}

impl TrialArgs {
    pub fn resolve(self) -> Result<TrialCommand> {
        Ok(TrialCommand {
            trial: load_trial(&self.file)?,
            out: self.out,
            bag: self.bag,
            quiet: self.quiet,
        })
    }
}

pub fn run(cmd: TrialCommand) -> Result<()> {
    let TrialCommand {
        trial,
        out,
        bag,
        quiet,
    } = cmd;
    if trial.config.object.dimension == 3 {
        let model = build_model_3d(&trial)?;
        run_and_report(&trial, model, &out, bag, quiet)
    } else {
        let model = build_model(&trial)?;
        run_and_report(&trial, model, &out, bag, quiet)
    }
}

/// Runs the trial (recording a bag into a staging folder if asked), writes
/// the outputs, then moves the finished bag to `out/bag`: with an error
/// anywhere nothing of the bag is left.
fn run_and_report<const D: usize>(
    trial: &ResolvedTrial,
    model: rheograsp::fem::FeModel<D>,
    out: &Path,
    bag: bool,
    quiet: bool,
) -> Result<()>
where
    Dim<D>: DimOps<D>,
    ScenarioBag: ScenarioObserver<D>,
{
    let mut progress = LazyProgress::new(quiet);
    if !bag {
        let run = run_model_observed(trial, model, |f| progress.update(f), &mut ())?;
        progress.finish();
        let written = write_outputs(out, trial, &run)?;
        return report(trial, &run, out, written);
    }
    std::fs::create_dir_all(out)?;
    let staged = StagedDir::new(out, "bag")?;
    let mut recorder = ScenarioBag::create(staged.dir())?;
    let run = run_model_observed(trial, model, |f| progress.update(f), &mut recorder)?;
    progress.finish();
    recorder.finish()?;
    let mut written = write_outputs(out, trial, &run)?;
    written.push(staged.install(&out.join("bag"))?);
    report(trial, &run, out, written)
}

fn report<const D: usize>(
    trial: &ResolvedTrial,
    run: &TrialRun<D>,
    out: &Path,
    written: Vec<PathBuf>,
) -> Result<()> {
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
