//! `rheograsp grasp FILE --out DIR [--bag] [--quiet]`.

use super::progress::LazyProgress;
use anyhow::Result;
use clap::Args;
use rheograsp::grasp::output::{write_grasp_outputs, BagObserver};
use rheograsp::grasp::script::{load_grasp_trial, run_grasp, GraspTrial};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct GraspArgs {
    /// Grasp trial file (see config/grasp/).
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

/// A loaded trial with where to write it.
pub struct GraspCommand {
    trial: GraspTrial,
    out: PathBuf,
    bag: bool,
    quiet: bool,
}

impl GraspArgs {
    pub fn resolve(self) -> Result<GraspCommand> {
        Ok(GraspCommand {
            trial: load_grasp_trial(&self.file)?,
            out: self.out,
            bag: self.bag,
            quiet: self.quiet,
        })
    }
}

pub fn run(cmd: GraspCommand) -> Result<()> {
    let GraspCommand {
        trial,
        out,
        bag,
        quiet,
    } = cmd;
    let mut progress = LazyProgress::new(quiet);
    std::fs::create_dir_all(&out)?;
    let staging_root = out.join(format!(".grasp.{}.tmp", std::process::id()));
    let staging = staging_root.join("bag");
    if bag {
        std::fs::create_dir_all(&staging_root)?;
    }
    let run = if bag {
        let mut obs = BagObserver::create(&staging)?;
        let r = run_grasp(&trial, &mut obs, |f| progress.update(f));
        match r {
            Ok(r) => {
                obs.finish()?;
                r
            }
            Err(e) => {
                drop(obs);
                let _ = std::fs::remove_dir_all(&staging_root);
                return Err(e.into());
            }
        }
    } else {
        run_grasp(&trial, &mut (), |f| progress.update(f))?
    };
    progress.finish();
    let written_result = write_grasp_outputs(&out, &trial, &run, bag.then_some(staging.as_path()));
    if bag {
        let _ = std::fs::remove_dir_all(&staging_root);
    }
    let written = written_result?;
    println!(
        "grasp '{}' ({}D, {} nodes, {} elements): {} steps of {} s in {:.3} s ({:.1}x real time)",
        trial.config.name,
        run.dimension,
        run.n_nodes,
        run.n_elements,
        run.steps,
        run.dt,
        run.wall_time,
        run.duration / run.wall_time.max(1e-12)
    );
    println!(
        "peak grip force {:.4} N, held {}, max slip {:.3} mm, residual dent {:.3} mm",
        run.peak_grip_force,
        run.held,
        run.max_slip * 1e3,
        run.residual_dent * 1e3
    );
    super::print_written(&written);
    Ok(())
}
