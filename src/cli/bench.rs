//! `rheograsp bench`: speed figures (the code is in `crate::bench`).

use crate::bench::{self, Grid2};
use anyhow::Result;
use clap::{Args, ValueEnum};
use rheograsp::trial::config::{load_trial, IntegratorKind};
use std::path::PathBuf;

/// Time integrator of the 2D trial timings.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorArg {
    /// Backward Euler with the exact exponential branch update.
    Implicit,
    /// Classical Runge–Kutta (the thesis's).
    Rk4,
}

impl From<IntegratorArg> for IntegratorKind {
    fn from(i: IntegratorArg) -> Self {
        match i {
            IntegratorArg::Implicit => IntegratorKind::Implicit,
            IntegratorArg::Rk4 => IntegratorKind::Rk4,
        }
    }
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Trial file to time (default: the shipped sweets material 1 dual-moduli trial).
    #[arg(long)]
    trial: Option<PathBuf>,
    /// Meshes to time, as NXxNY.
    #[arg(long, value_delimiter = ',', default_value = "4x4,8x8,16x16", value_parser = Grid2::parse)]
    meshes: Vec<Grid2>,
    /// Repetitions per mesh (the median is printed).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
    /// Integrator of the 2D trial timings.
    #[arg(long, value_enum, default_value_t = IntegratorArg::Implicit)]
    integrator: IntegratorArg,
    /// Skip the parameter-estimation timings.
    #[arg(long)]
    no_estimate: bool,
    /// Skip the contact-scene timings.
    #[arg(long)]
    no_contact: bool,
    /// Skip the hand-dynamics timings (HandSim::step of the shipped hands).
    #[arg(long)]
    no_hand: bool,
    /// Also time the 3D sweets slab (12x4x18 cells, 5184 tetrahedra) with
    /// the Cauchy, co-rotational and Green strain (about 1.5 min).
    #[arg(long)]
    fem3d: bool,
    /// Also time the grasp trials config/grasp/default.toml (2D, median of
    /// 5) and default-3d.toml (3D, 5400 tetrahedra, one run, about 5 s).
    #[arg(long)]
    grasp: bool,
    /// Also time rapier's FEM soft body on the same 3D slab and scene
    /// (build with `--features rapier-compare`); value = its step (s).
    #[arg(long)]
    rapier: Option<f64>,
}

/// What to time, resolved.
pub struct BenchPlan {
    trial: bench::TrialSweep,
    fem3d: bool,
    grasp: bool,
    rapier_dt: Option<f64>,
    estimate: bool,
    contact: bool,
    hand: bool,
}

impl BenchArgs {
    pub fn resolve(self) -> Result<BenchPlan> {
        let path = self
            .trial
            .unwrap_or_else(|| super::shipped_path("config/trials/sweets-1-dual.toml"));
        let mut trial = load_trial(&path)?;
        trial.config.integrator.name = self.integrator.into();
        if let Some(dt) = self.rapier {
            anyhow::ensure!(
                dt.is_finite() && dt > 0.0,
                "--rapier: expected a step > 0 s, got {dt}"
            );
        }
        Ok(BenchPlan {
            trial: bench::TrialSweep {
                integrator: self
                    .integrator
                    .to_possible_value()
                    .map(|v| v.get_name().to_string())
                    .unwrap_or_default(),
                path,
                trial,
                meshes: self.meshes,
                repeat: self.repeat as usize,
            },
            fem3d: self.fem3d,
            grasp: self.grasp,
            rapier_dt: self.rapier,
            estimate: !self.no_estimate,
            contact: !self.no_contact,
            hand: !self.no_hand,
        })
    }
}

pub fn run(plan: BenchPlan) -> Result<()> {
    bench::trial2d::run(&plan.trial)?;
    if plan.fem3d {
        bench::fem3d::run()?;
    }
    if plan.grasp {
        println!("grasp trials (kinematic hand, one thread):");
        for (file, repeat) in [
            ("config/grasp/default.toml", 5),
            ("config/grasp/default-3d.toml", 1),
        ] {
            let t = rheograsp::grasp::bench::time_grasp_trial(&super::shipped_path(file), repeat)?;
            println!(
                "  {:<12} {}D {:>5} nodes {:>5} elements {:>5} steps: {:.2} s simulated in {:.3} s = {:.1}x real time",
                t.name,
                t.dimension,
                t.nodes,
                t.elements,
                t.steps,
                t.duration,
                t.wall_time,
                t.real_time_factor()
            );
            println!(
                "  {:<12} World::step of the object: {:.1} us mean, {:.1} us without contact changes ({} of {} steps)",
                "",
                t.world_step * 1e6,
                t.world_step_quiet * 1e6,
                t.world_steps_quiet,
                t.steps
            );
        }
    }
    if let Some(dt) = plan.rapier_dt {
        bench::rapier::run(dt)?;
    }
    if plan.estimate {
        bench::estimate::run()?;
    }
    if plan.contact {
        bench::contact::run(&super::shipped_path("config/scenes"))?;
    }
    if plan.hand {
        bench::hand::run(&super::shipped_path("urdf"))?;
    }
    Ok(())
}
