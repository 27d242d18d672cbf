//! Timing of the three speed goals on a synthetic red-08 clay experiment
//! (Table 6.1 geometry and protocol, Table 6.9 parameters, 4 × 4 mesh).

use super::experiment::Experiment;
use super::fields::{Interpolator, QuasiStatic};
use super::synth::{synthesize, SynthOptions};
use super::{calc::Push, fit_force, fit_gamma, EstimateError, ForceMethod, FREE_STARTS};
use crate::trial::config::{resolve, TrialConfig};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Trial text of the benchmark experiment.
pub const BENCH_TRIAL: &str = r#"
name = "bench-clay-red-08"
[object]
width = 0.0605
height = 0.06
thickness = 0.0105
mass = 0.04336
mesh = [4, 4]
[material]
preset = "clay-red-08-sumc"
[protocol]
push = "top"
velocity = 0.0005
displacement = 0.008
t_push = 16.1
t_hold = 304.78
t_recover = 300.0
[output]
sample_interval = 1.0
"#;

/// Results of [`run_bench`].
#[derive(Debug, Clone, Serialize)]
pub struct EstimateBench {
    /// γ estimation from 0.15, 0.25, 0.35 (s, total) and iterations per start.
    pub gamma_seconds: f64,
    pub gamma_iterations: Vec<usize>,
    /// Calculation-based free fit: ms per start (mean over the 3 Table 6.8 starts, `repeat` times).
    pub calc_ms_per_start: f64,
    pub calc_iterations: Vec<usize>,
    /// Simulation-based free fit of four parameters on 4 × 4: s per start (one start), if run.
    pub sim_seconds_per_start: Option<f64>,
    pub sim_iterations: Option<usize>,
}

/// The benchmark experiment (noise-free, force at 1 s).
pub fn bench_experiment() -> Result<Experiment, EstimateError> {
    let cfg: TrialConfig =
        toml::from_str(BENCH_TRIAL).map_err(|e| EstimateError::Model(e.to_string()))?;
    let trial =
        resolve(cfg, "<bench>", Path::new(".")).map_err(|e| EstimateError::Model(e.to_string()))?;
    synthesize(&trial, &SynthOptions::default()).map_err(|e| EstimateError::Model(e.to_string()))
}

/// Times γ estimation, the calc-based fit per start and (if `sim`) one
/// simulation-based start. `repeat` ≥ 1 repeats the calc fits.
pub fn run_bench(sim: bool, repeat: usize) -> Result<EstimateBench, EstimateError> {
    let exp = bench_experiment()?;
    let opts = super::EstimateOptions::default();
    let settings = opts.lsq();
    let t0 = Instant::now();
    let qs = QuasiStatic::new(&exp)?;
    let x0: Vec<[f64; 2]> = exp.markers.iter().map(|m| m.x0).collect();
    let interp = Interpolator::new(&qs.model, &x0)?;
    let g = fit_gamma(&exp, &qs, &interp, &opts.gamma_starts, &settings)?;
    let gamma_seconds = t0.elapsed().as_secs_f64();
    let field = qs.field(g.gamma, false)?;
    let p = &exp.protocol;
    let push = Push {
        v: p.velocity,
        t_push: p.t_push,
        t_hold: p.t_hold,
        k: field.k,
        c3: exp.model.c3,
    };
    let t1 = Instant::now();
    let mut iters = Vec::new();
    let reps = repeat.max(1);
    for _ in 0..reps {
        let f = fit_force(
            &exp,
            &push,
            g.gamma,
            None,
            ForceMethod::Calc,
            &FREE_STARTS,
            &settings,
            opts.sim_dt,
            opts.bounds(),
        )?;
        iters = f.starts.iter().map(|s| s.iterations).collect();
    }
    let calc_ms_per_start = 1e3 * t1.elapsed().as_secs_f64() / (reps * FREE_STARTS.len()) as f64;
    let (mut ss, mut si) = (None, None);
    if sim {
        let t2 = Instant::now();
        let f = fit_force(
            &exp,
            &push,
            g.gamma,
            None,
            ForceMethod::Sim,
            &FREE_STARTS[..1],
            &settings,
            opts.sim_dt,
            opts.bounds(),
        )?;
        ss = Some(t2.elapsed().as_secs_f64());
        si = Some(f.starts[0].iterations);
    }
    Ok(EstimateBench {
        gamma_seconds,
        gamma_iterations: g.starts.iter().map(|s| s.iterations).collect(),
        calc_ms_per_start,
        calc_iterations: iters,
        sim_seconds_per_start: ss,
        sim_iterations: si,
    })
}
