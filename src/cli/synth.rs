//! `rheograsp synth TRIAL --out EXPERIMENT`: a synthetic compression
//! experiment from a simulated trial.

use anyhow::{Context, Result};
use clap::Args;
use rheograsp::estimate::experiment::write_experiment;
use rheograsp::estimate::synth::{parse_grid, synthesize, SynthOptions};
use rheograsp::trial::config::load_trial;
use rheograsp::trial::ResolvedTrial;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Trial file.
    trial: PathBuf,
    /// Experiment folder to write.
    #[arg(long)]
    out: PathBuf,
    /// Standard deviation of Gaussian noise on the force (N).
    #[arg(long, default_value_t = 0.0)]
    noise_force: f64,
    /// Standard deviation of Gaussian noise on marker coordinates (m).
    #[arg(long, default_value_t = 0.0)]
    noise_markers: f64,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Marker grid NXxNY.
    #[arg(long, default_value = "5x5")]
    markers: String,
    /// Force sampling interval (s); default: the trial's sample interval.
    #[arg(long)]
    force_interval: Option<f64>,
    /// Recovery time before the final photo (s); default: the trial's.
    #[arg(long)]
    t_recover: Option<f64>,
    /// Experiment name.
    #[arg(long)]
    name: Option<String>,
}

/// Validated options and the loaded trial.
pub struct SynthCommand {
    trial_file: PathBuf,
    trial: ResolvedTrial,
    options: SynthOptions,
    out: PathBuf,
}

impl SynthArgs {
    pub fn resolve(self) -> Result<SynthCommand> {
        let options = SynthOptions {
            noise_force: self.noise_force,
            noise_markers: self.noise_markers,
            seed: self.seed,
            markers: parse_grid(&self.markers).context("--markers")?,
            force_interval: self.force_interval,
            t_recover: self.t_recover,
            name: self.name,
        };
        options.validate()?;
        Ok(SynthCommand {
            trial: load_trial(&self.trial)?,
            trial_file: self.trial,
            options,
            out: self.out,
        })
    }
}

pub fn run(cmd: SynthCommand) -> Result<()> {
    let exp = synthesize(&cmd.trial, &cmd.options)?;
    let written = write_experiment(&cmd.out, &exp)?;
    println!(
        "synthetic experiment from {} (seed {}):",
        cmd.trial_file.display(),
        cmd.options.seed
    );
    for p in written {
        println!("  {}", p.display());
    }
    Ok(())
}
