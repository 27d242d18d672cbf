//! `rheograsp estimate EXPERIMENT`: fit material parameters (thesis 5.2).

use anyhow::Result;
use clap::{Args, ValueEnum};
use rheograsp::estimate::experiment::{load_experiment, Experiment};
use rheograsp::estimate::{estimate, write_estimate_outputs};
use rheograsp::estimate::{Constraint, EstimateOptions, ForceMethod};
use std::path::PathBuf;

/// Step-3 force model.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum MethodArg {
    /// Closed form (Eqs. 5.4, 5.5).
    Calc,
    /// Iterated FE simulation of the protocol (5.2.3).
    Sim,
}

impl From<MethodArg> for ForceMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Calc => ForceMethod::Calc,
            MethodArg::Sim => ForceMethod::Sim,
        }
    }
}

/// Constraint on the force fit.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConstraintArg {
    /// Σc from the final shape (Eq. 5.2, thesis 6.3.3).
    SumC,
    /// All of E1, E2, c1, c2 free (thesis 6.3.4).
    None,
}

impl From<ConstraintArg> for Constraint {
    fn from(c: ConstraintArg) -> Self {
        match c {
            ConstraintArg::SumC => Constraint::SumC,
            ConstraintArg::None => Constraint::None,
        }
    }
}

#[derive(Args, Debug)]
pub struct EstimateArgs {
    /// Experiment folder (experiment.toml, force.csv, markers.csv).
    experiment: PathBuf,
    /// Output folder: preset TOML, report.json, pictures.
    #[arg(long, default_value = "out/estimate")]
    out: PathBuf,
    /// Step-3 force model.
    #[arg(long, value_enum, default_value_t = MethodArg::Calc)]
    method: MethodArg,
    /// Whether the force fit keeps Σc from the final shape.
    #[arg(long, value_enum, default_value_t = ConstraintArg::None)]
    constraint: ConstraintArg,
    /// Also fit c_unload to the final shape (dual moduli, Eqs. 5.6, 5.7).
    #[arg(long)]
    dual: bool,
    /// Use at most this many of the start points.
    #[arg(long)]
    starts: Option<usize>,
    /// Name of the written preset.
    #[arg(long, default_value = "estimated")]
    name: String,
    /// Largest step of the simulation-based fit (s).
    #[arg(long, default_value_t = 0.2)]
    sim_dt: f64,
}

/// Validated options and the loaded experiment.
pub struct EstimateCommand {
    experiment: Experiment,
    options: EstimateOptions,
    out: PathBuf,
    /// The spellings of `--method` / `--constraint`, for the summary line.
    method: MethodArg,
    constraint: ConstraintArg,
}

impl EstimateArgs {
    pub fn resolve(self) -> Result<EstimateCommand> {
        let options = EstimateOptions {
            method: self.method.into(),
            constraint: self.constraint.into(),
            dual: self.dual,
            max_starts: self.starts,
            preset_name: self.name,
            sim_dt: self.sim_dt,
            ..EstimateOptions::default()
        };
        options.validate()?;
        Ok(EstimateCommand {
            experiment: load_experiment(&self.experiment)?,
            options,
            out: self.out,
            method: self.method,
            constraint: self.constraint,
        })
    }
}

fn spelling(v: impl ValueEnum) -> String {
    v.to_possible_value()
        .map(|p| p.get_name().to_string())
        .unwrap_or_default()
}

pub fn run(cmd: EstimateCommand) -> Result<()> {
    let report = estimate(&cmd.experiment, &cmd.options)?;
    let written = write_estimate_outputs(&cmd.out, &report)?;
    let e = &report.estimate;
    println!(
        "estimate ({}, constraint {}{}) in {:.3} s:",
        spelling(cmd.method),
        spelling(cmd.constraint),
        if cmd.options.dual {
            ", dual moduli"
        } else {
            ""
        },
        report.wall_time
    );
    println!(
        "  gamma {:.4}  E1 {:.4e} Pa  E2 {:.4e} Pa  c1 {:.4e} Pa s  c2 {:.4e} Pa s  c3 {:.1} Pa s",
        e.gamma, e.E1, e.E2, e.c1, e.c2, e.c3
    );
    println!(
        "  alpha1 {:.4e}  alpha2 {:.4e}  sum_c {:.4e} Pa s",
        e.alpha1, e.alpha2, e.sum_c
    );
    if let Some(f) = report.fit.get("force_rms") {
        println!("  force rms {f} N");
    }
    if let Some(f) = report.fit.get("top_residual_rel_error") {
        println!("  final-shape top residual relative error {f}");
    }
    super::print_written(&written);
    Ok(())
}
