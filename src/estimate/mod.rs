//! Parameter estimation from compression experiments (thesis chapter 5.2 and
//! 6.3): the three-step method and the dual-moduli extension.
//!
//! 1. **γ from the held shape** (Eq. 5.1): the held displacement of every
//!    marker is d · û(γ)(x0), d = v t_p the applied displacement and û the
//!    quasi-static unit field ([`fields`]); only γ changes it (Table 5.1).
//!    Minimized over γ ∈ (0, 0.5) by Levenberg–Marquardt on
//!    θ = logit(2γ) with the analytic dû/dγ, from each of
//!    `gamma_starts` (Table 6.4: 0.15, 0.25, 0.35).
//! 2. **Σc from force history and final shape** (Eq. 5.2 / 2.27): the whole
//!    object recovers along û, u(∞) = (∫₀^{t_r} F dt / (k(γ) Σc)) û, so
//!    Σc = ∫F dt / (k d∞), with d_final fitted by least squares to all
//!    markers' final displacements. Eq. 5.2 assumes the recovery is
//!    complete when the final photo is taken, and ∫F dt comes from the
//!    sampled force (trapezoid rule). With `refine_sum_c` (default, used
//!    with the Σc constraint) steps 2–3 are repeated with the calculated
//!    model of the current fit: d_final is scaled by s(∞)/s(t_recover), and
//!    the trapezoid integral gets the model's quadrature correction
//!    ∫F_model dt − trapezoid(F_model), until Σc changes by < 1e-9
//!    (a few passes; both corrections vanish for complete recovery and
//!    dense sampling).
//! 3. **Force fit** (Eq. 5.3) of (E1, E2, c1, c2), or of (E1, E2, c1) with
//!    c2 = Σc − c1 − c3, the model force being either calculated
//!    (F = k σ1D, Eqs. 5.4, 5.5; analytic Jacobian) or simulated (FE
//!    protocol, forward-difference Jacobian). Parameters are logs (positivity);
//!    the constrained c1 is S·sigmoid(θ), S = Σc − c3, so 0 < c1, c2.
//!    Multi-start from the thesis's initial points (Tables 6.5–6.8).
//! 4. **Dual moduli** (5.2.5, Eqs. 5.6, 5.7): the force-fit c's are
//!    c_load; c_unload (logs) is fitted to the final markers with the switch
//!    at release, then c = (c_load + c_unload)/2, α = (c_load − c_unload)/2.
//!    The final shape is s(t_final) û, one scalar, so only one combination
//!    of (c1_unload, c2_unload) is determined; LM starts at c_unload = c_load
//!    and stops at the nearest point of that curve (reported).
//!
//! Canonical order: the two Maxwell branches are interchangeable; every
//! result is reported with branch 1 the **slower** one (smaller E/c), as in
//! the thesis's tables.

pub mod bench;
pub mod calc;
pub mod experiment;
pub mod fields;
pub mod lsq;
mod plots;
pub mod sim;
pub mod synth;

use calc::Push;
use experiment::{Experiment, ExperimentError};
use fields::{Interpolator, QuasiStatic};
use lsq::{minimize, LsqOutcome, LsqSettings};
use nalgebra::DMatrix;
use serde::Serialize;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::material::{FiveElement, MaterialPresets};

/// Errors of the estimation.
#[derive(Debug, thiserror::Error)]
pub enum EstimateError {
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    #[error("estimate option '{field}': {message}")]
    Option {
        field: &'static str,
        message: String,
    },
    #[error("model of the experiment: {0}")]
    Model(String),
    #[error("numerical failure: {0}")]
    Numerical(String),
    #[error("simulation failed: {0}")]
    Simulation(String),
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

/// How the model force of step 3 is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ForceMethod {
    /// Closed form F = k(γ) σ1D(t) (Eqs. 5.4, 5.5) (default).
    #[default]
    Calc,
    /// Iterated FE protocol simulation (5.2.3).
    Sim,
}

/// Whether the force fit keeps Σc from step 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Constraint {
    /// c2 = Σc − c1 − c3 (thesis 6.3.3).
    SumC,
    /// All of E1, E2, c1, c2 free (thesis 6.3.4) (default).
    #[default]
    None,
}

/// Options of [`estimate`].
#[derive(Debug, Clone, Serialize)]
pub struct EstimateOptions {
    /// Model force of step 3: calc (default) or sim.
    pub method: ForceMethod,
    /// Σc constraint in step 3: none (default) or sum-c.
    pub constraint: Constraint,
    /// Fit c_unload to the final shape (dual moduli, 5.2.5). Default false.
    pub dual: bool,
    /// Initial values of γ for step 1, each in (0, 0.5). Default [0.15, 0.25, 0.35] (Table 6.4).
    pub gamma_starts: Vec<f64>,
    /// Initial points (E1, E2, c1, c2) (Pa, Pa, Pa·s, Pa·s), each > 0, of the
    /// force fit; c2 is ignored with the Σc constraint (c1 is clamped into
    /// (0.02, 0.98)·(Σc − c3)). None (default): Tables 6.7/6.8 (free) or
    /// 6.5/6.6 (constrained).
    pub starts: Option<Vec<[f64; 4]>>,
    /// Use at most this many start points (≥ 1). Default: all.
    pub max_starts: Option<usize>,
    /// Relative objective tolerance of LM (≥ 0). Default 1e-10.
    pub ftol: f64,
    /// Relative parameter tolerance of LM (≥ 0). Default 1e-8 (thesis 1e-6).
    pub xtol: f64,
    /// LM evaluation budget factor: patience · (n + 1) residual evaluations (≥ 1). Default 100.
    pub patience: usize,
    /// Implicit-integrator step of the simulation-based fit (s), > 0. Default 0.2.
    pub sim_dt: f64,
    /// Refine Eq. 5.2 with the fitted model (incomplete recovery at the
    /// final photo, quadrature error of ∫F dt; see the module docs). Default true.
    pub refine_sum_c: bool,
    /// Bounds (Pa) of E1, E2 in the fits, 0 < lo < hi. Default [0.1, 1e9].
    pub e_bounds: [f64; 2],
    /// Bounds (Pa·s) of c1, c2 (and c_unload) in the fits, 0 < lo < hi. Default [0.1, 1e13].
    pub c_bounds: [f64; 2],
    /// Name of the written preset. Default "estimated".
    pub preset_name: String,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        Self {
            method: ForceMethod::Calc,
            constraint: Constraint::None,
            dual: false,
            gamma_starts: vec![0.15, 0.25, 0.35],
            starts: None,
            max_starts: None,
            ftol: 1e-10,
            xtol: 1e-8,
            patience: 100,
            sim_dt: 0.2,
            refine_sum_c: true,
            e_bounds: [0.1, 1e9],
            c_bounds: [0.1, 1e13],
            preset_name: "estimated".into(),
        }
    }
}

/// Tables 6.7/6.8 initial points (E1, E2, c1, c2).
pub const FREE_STARTS: [[f64; 4]; 3] = [
    [4e4, 7e4, 9e6, 6e5],
    [3e4, 8e4, 9e6, 7e5],
    [2e3, 3e4, 4e5, 5e6],
];
/// Tables 6.5/6.6 initial points (E1, E2, c1; c2 from Σc).
pub const SUMC_STARTS: [[f64; 4]; 5] = [
    [4e4, 6e4, 8e6, 0.0],
    [8e4, 6e4, 4e6, 0.0],
    [3e4, 8e4, 9e6, 0.0],
    [2e3, 3e4, 4e5, 0.0],
    [6e5, 4e5, 2e5, 0.0],
];

impl EstimateOptions {
    pub fn validate(&self) -> Result<(), EstimateError> {
        let bad = |field, message: String| Err(EstimateError::Option { field, message });
        if self.gamma_starts.is_empty() {
            return bad("gamma_starts", "needs at least one value".into());
        }
        if let Some(g) = self.gamma_starts.iter().find(|g| !(**g > 0.0 && **g < 0.5)) {
            return bad("gamma_starts", format!("{g} is not in (0, 0.5)"));
        }
        if let Some(s) = &self.starts {
            if s.is_empty() {
                return bad("starts", "needs at least one point".into());
            }
            for p in s {
                let n = if self.constraint == Constraint::SumC {
                    3
                } else {
                    4
                };
                if p[..n].iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                    return bad(
                        "starts",
                        format!("{p:?}: E1, E2, c1, c2 must be finite and > 0"),
                    );
                }
            }
        }
        if self.max_starts == Some(0) {
            return bad("max_starts", "must be >= 1".into());
        }
        if !(self.ftol >= 0.0 && self.xtol >= 0.0) {
            return bad("ftol/xtol", "must be >= 0".into());
        }
        if self.patience == 0 {
            return bad("patience", "must be >= 1".into());
        }
        for (field, b) in [("e_bounds", self.e_bounds), ("c_bounds", self.c_bounds)] {
            if !(b[0] > 0.0 && b[1] > b[0] && b[1].is_finite()) {
                return bad(field, format!("{b:?}: need 0 < lo < hi < inf"));
            }
        }
        if !(self.sim_dt > 0.0 && self.sim_dt.is_finite()) {
            return bad("sim_dt", format!("must be > 0 s, got {}", self.sim_dt));
        }
        Ok(())
    }

    /// (E, c) bounds as log boxes.
    pub fn bounds(&self) -> (LogBox, LogBox) {
        (
            LogBox {
                lo: self.e_bounds[0],
                hi: self.e_bounds[1],
            },
            LogBox {
                lo: self.c_bounds[0],
                hi: self.c_bounds[1],
            },
        )
    }

    fn lsq(&self) -> LsqSettings {
        LsqSettings {
            ftol: self.ftol,
            xtol: self.xtol,
            patience: self.patience,
            fd_step: 1e-6,
            stepbound: 100.0,
        }
    }
}

/// The estimated parameters (SI units) — `report.json` `"estimate"`.
#[derive(Debug, Clone, Copy, Serialize)]
#[allow(non_snake_case)]
pub struct Estimate {
    pub gamma: f64,
    pub E1: f64,
    pub E2: f64,
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub alpha1: f64,
    pub alpha2: f64,
    /// Σc = c1 + c2 + c3 of the loading moduli (Pa·s).
    pub sum_c: f64,
}

impl Estimate {
    pub fn material(&self) -> FiveElement {
        FiveElement {
            gamma: self.gamma,
            E1: self.E1,
            E2: self.E2,
            c1: self.c1,
            c2: self.c2,
            c3: self.c3,
            alpha1: self.alpha1,
            alpha2: self.alpha2,
        }
    }
}

/// One start of an optimization.
#[derive(Debug, Clone, Serialize)]
pub struct StartReport {
    /// Initial point, named, SI.
    pub initial: Value,
    /// Final point, named, SI (canonical branch order for force fits).
    pub result: Value,
    /// Final objective Σ r² (m² for shapes, N² for forces).
    pub objective: f64,
    pub iterations: usize,
    pub evaluations: usize,
    /// Wall time (s).
    pub wall_time: f64,
    pub termination: String,
    /// Objective per iteration.
    pub history: Vec<f64>,
}

/// Everything an estimation produced.
#[derive(Debug, Clone, Serialize)]
pub struct EstimateReport {
    pub experiment: String,
    pub options: EstimateOptions,
    pub estimate: Estimate,
    /// Step details (γ search, Σc, force fit, dual) and fit quality.
    pub steps: Value,
    pub fit: Value,
    /// Total wall time (s).
    pub wall_time: f64,
    #[serde(skip)]
    pub plot: PlotData,
}

/// Data for the pictures.
#[derive(Debug, Clone, Default)]
pub struct PlotData {
    pub t: Vec<f64>,
    pub force_measured: Vec<f64>,
    pub force_fitted: Vec<f64>,
    /// Force of the other fit (constrained / free), for comparison.
    pub force_alt: Option<(String, Vec<f64>)>,
    pub held_measured: Vec<[f64; 2]>,
    pub held_fitted: Vec<[f64; 2]>,
    pub final_measured: Vec<[f64; 2]>,
    pub final_fitted: Vec<[f64; 2]>,
    /// (label, objective per iteration) for each start of each optimization.
    pub convergence: Vec<(String, Vec<f64>)>,
    pub t_push: f64,
    pub t_release: f64,
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}
fn logit(p: f64) -> f64 {
    (p / (1.0 - p)).ln()
}

/// Sorts the branches into canonical order: branch 1 the slower (smaller
/// E/c). `extra` (e.g. c_unload) is permuted along.
pub fn canonical(p: [f64; 4], extra: Option<[f64; 2]>) -> ([f64; 4], Option<[f64; 2]>) {
    if p[0] / p[2] <= p[1] / p[3] {
        (p, extra)
    } else {
        ([p[1], p[0], p[3], p[2]], extra.map(|e| [e[1], e[0]]))
    }
}

fn named4(p: &[f64; 4]) -> Value {
    json!({"E1": p[0], "E2": p[1], "c1": p[2], "c2": p[3]})
}

/// Step 1 result.
#[derive(Debug, Clone)]
pub struct GammaFit {
    pub gamma: f64,
    pub objective: f64,
    pub starts: Vec<StartReport>,
}

/// Step 1 (Eq. 5.1): γ from the held markers, from each start value.
pub fn fit_gamma(
    exp: &Experiment,
    qs: &QuasiStatic,
    interp: &Interpolator,
    starts: &[f64],
    settings: &LsqSettings,
) -> Result<GammaFit, EstimateError> {
    let d = exp.applied_displacement();
    let meas: Vec<[f64; 2]> = exp.markers.iter().map(|m| m.held_displacement()).collect();
    let gamma_of = |th: f64| 0.5 * sigmoid(th);
    let resid = |x: &[f64]| -> Option<Vec<f64>> {
        let f = qs.field(gamma_of(x[0]), false).ok()?;
        let v = interp.eval(&f.u);
        Some(
            v.iter()
                .zip(&meas)
                .flat_map(|(a, b)| [d * a[0] - b[0], d * a[1] - b[1]])
                .collect(),
        )
    };
    let jac = |x: &[f64]| -> Option<DMatrix<f64>> {
        let g = gamma_of(x[0]);
        let f = qs.field(g, true).ok()?;
        let dv = interp.eval(f.du.as_ref()?);
        let dg = 0.5 * sigmoid(x[0]) * (1.0 - sigmoid(x[0]));
        let col: Vec<f64> = dv
            .iter()
            .flat_map(|a| [d * a[0] * dg, d * a[1] * dg])
            .collect();
        Some(DMatrix::from_column_slice(col.len(), 1, &col))
    };
    let mut reports = Vec::new();
    let mut best: Option<LsqOutcome> = None;
    for &g0 in starts {
        let out = minimize(&[logit(2.0 * g0)], &resid, Some(&jac), settings);
        reports.push(StartReport {
            initial: json!({"gamma": g0}),
            result: json!({"gamma": gamma_of(out.x[0])}),
            objective: out.objective,
            iterations: out.iterations,
            evaluations: out.evaluations,
            wall_time: out.wall_time,
            termination: out.termination.clone(),
            history: out.history.iter().map(|h| h.objective).collect(),
        });
        if best.as_ref().is_none_or(|b| out.objective < b.objective) {
            best = Some(out);
        }
    }
    let best = best.ok_or_else(|| EstimateError::Numerical("no γ start".into()))?;
    if !best.objective.is_finite() {
        return Err(EstimateError::Numerical(
            "the held-shape objective is not finite at any start".into(),
        ));
    }
    Ok(GammaFit {
        gamma: gamma_of(best.x[0]),
        objective: best.objective,
        starts: reports,
    })
}

/// Step-3 result.
#[derive(Debug, Clone)]
pub struct ForceFit {
    /// Best point (E1, E2, c1, c2), canonical order.
    pub params: [f64; 4],
    pub objective: f64,
    pub starts: Vec<StartReport>,
}

/// Force samples used by the fit: t ≤ t_release.
fn fit_samples(exp: &Experiment) -> (Vec<f64>, Vec<f64>) {
    let tr = exp.protocol.t_release() * (1.0 + 1e-9) + 1e-12;
    exp.t
        .iter()
        .zip(&exp.force)
        .filter(|(t, _)| **t <= tr)
        .map(|(t, f)| (*t, *f))
        .unzip()
}

/// Bounded logarithmic coordinate: p = exp(ln lo + (ln hi − ln lo) σ(x)),
/// so lo < p < hi for every real x (bounds by log-parameters).
#[derive(Debug, Clone, Copy)]
pub struct LogBox {
    pub lo: f64,
    pub hi: f64,
}

impl LogBox {
    fn span(&self) -> f64 {
        self.hi.ln() - self.lo.ln()
    }
    pub fn to_param(&self, x: f64) -> f64 {
        (self.lo.ln() + self.span() * sigmoid(x)).exp()
    }
    pub fn from_param(&self, p: f64) -> f64 {
        logit(((p.ln() - self.lo.ln()) / self.span()).clamp(1e-9, 1.0 - 1e-9))
    }
    /// d ln p / dx.
    pub fn dlog(&self, x: f64) -> f64 {
        let s = sigmoid(x);
        self.span() * s * (1.0 - s)
    }
}

/// Parameter map of the force fit: optimizer coordinates ↔ (E1, E2, c1, c2).
#[derive(Clone, Copy)]
enum Coords {
    Free(LogBox, LogBox),
    /// (E box, S = Σc − c3, lower bound of c): c1 = lo + (S − 2 lo) σ(x), c2 = S − c1.
    SumC(LogBox, f64, f64),
}

impl Coords {
    fn to_params(self, x: &[f64]) -> [f64; 4] {
        match self {
            Coords::Free(e, c) => [
                e.to_param(x[0]),
                e.to_param(x[1]),
                c.to_param(x[2]),
                c.to_param(x[3]),
            ],
            Coords::SumC(e, s, lo) => {
                let c1 = lo + (s - 2.0 * lo) * sigmoid(x[2]);
                [e.to_param(x[0]), e.to_param(x[1]), c1, s - c1]
            }
        }
    }
    fn to_coords(self, p: &[f64; 4]) -> Vec<f64> {
        match self {
            Coords::Free(e, c) => vec![
                e.from_param(p[0]),
                e.from_param(p[1]),
                c.from_param(p[2]),
                c.from_param(p[3]),
            ],
            Coords::SumC(e, s, lo) => vec![
                e.from_param(p[0]),
                e.from_param(p[1]),
                logit(((p[2] - lo) / (s - 2.0 * lo)).clamp(0.02, 0.98)),
            ],
        }
    }
    /// Jacobian of the force w.r.t. x from the gradient w.r.t. (ln E, ln c).
    fn chain(self, x: &[f64], g: &[f64; 4]) -> Vec<f64> {
        match self {
            Coords::Free(e, c) => vec![
                g[0] * e.dlog(x[0]),
                g[1] * e.dlog(x[1]),
                g[2] * c.dlog(x[2]),
                g[3] * c.dlog(x[3]),
            ],
            Coords::SumC(e, s, lo) => {
                let p = self.to_params(x);
                let f = sigmoid(x[2]);
                let ds = (s - 2.0 * lo) * f * (1.0 - f);
                vec![
                    g[0] * e.dlog(x[0]),
                    g[1] * e.dlog(x[1]),
                    (g[2] / p[2] - g[3] / p[3]) * ds,
                ]
            }
        }
    }
}

/// Step 3 (Eq. 5.3): force fit by `method`, free or with Σc (`sum_c`).
#[allow(clippy::too_many_arguments)]
pub fn fit_force(
    exp: &Experiment,
    push: &Push,
    gamma: f64,
    sum_c: Option<f64>,
    method: ForceMethod,
    starts: &[[f64; 4]],
    settings: &LsqSettings,
    sim_dt: f64,
    bounds: (LogBox, LogBox),
) -> Result<ForceFit, EstimateError> {
    let (ts, fs) = fit_samples(exp);
    let (eb, cb) = bounds;
    let coords = match sum_c {
        None => Coords::Free(eb, cb),
        Some(sc) => {
            let s = sc - push.c3;
            if !(s > 4.0 * cb.lo && s.is_finite()) {
                return Err(EstimateError::Numerical(format!(
                    "Σc = {sc} Pa s from step 2 is not larger than c3 = {} Pa s; the final shape shows no residual deformation to fit",
                    push.c3
                )));
            }
            Coords::SumC(eb, s, cb.lo)
        }
    };
    let simf = match method {
        ForceMethod::Sim => Some(sim::SimForce::new(exp, gamma, sim_dt, ts.clone())?),
        ForceMethod::Calc => None,
    };
    let resid = |x: &[f64]| -> Option<Vec<f64>> {
        let p = coords.to_params(x);
        match &simf {
            None => Some(
                ts.iter()
                    .zip(&fs)
                    .map(|(&t, &f)| calc::force(push, &p, t) - f)
                    .collect(),
            ),
            Some(s) => {
                let m = s.force(&p).ok()?;
                Some(m.iter().zip(&fs).map(|(a, b)| a - b).collect())
            }
        }
    };
    let jac = |x: &[f64]| -> Option<DMatrix<f64>> {
        let p = coords.to_params(x);
        let n = x.len();
        let mut m = DMatrix::zeros(ts.len(), n);
        for (i, &t) in ts.iter().enumerate() {
            let (_, g) = calc::force_and_log_gradient(push, &p, t);
            for (k, v) in coords.chain(x, &g).into_iter().enumerate() {
                m[(i, k)] = v;
            }
        }
        Some(m)
    };
    let mut reports = Vec::new();
    let mut best: Option<([f64; 4], f64)> = None;
    for s in starts {
        let mut p0 = *s;
        if let Coords::SumC(_, sv, _) = coords {
            p0[2] = p0[2].clamp(0.02 * sv, 0.98 * sv);
            p0[3] = sv - p0[2];
        }
        let x0 = coords.to_coords(&p0);
        let out = match method {
            ForceMethod::Calc => minimize(&x0, &resid, Some(&jac), settings),
            ForceMethod::Sim => minimize(&x0, &resid, None, settings),
        };
        let (p, _) = canonical(coords.to_params(&out.x), None);
        let mut init = named4(&p0);
        let mut res = named4(&p);
        if let Some(sc) = sum_c {
            init["sum_c"] = json!(sc);
            res["sum_c"] = json!(sc);
        }
        reports.push(StartReport {
            initial: init,
            result: res,
            objective: out.objective,
            iterations: out.iterations,
            evaluations: out.evaluations,
            wall_time: out.wall_time,
            termination: out.termination.clone(),
            history: out.history.iter().map(|h| h.objective).collect(),
        });
        if out.objective.is_finite() && best.is_none_or(|b| out.objective < b.1) {
            best = Some((p, out.objective));
        }
    }
    let (params, objective) = best.ok_or_else(|| {
        EstimateError::Numerical(
            "the force fit failed from every start (non-finite objective)".into(),
        )
    })?;
    Ok(ForceFit {
        params,
        objective,
        starts: reports,
    })
}

/// Dual step result.
#[derive(Debug, Clone)]
pub struct DualFit {
    pub c_unload: [f64; 2],
    pub objective: f64,
    pub start: StartReport,
}

/// Dual step (Eq. 5.6): c_unload from the final markers, loading branches `p`.
pub fn fit_dual(
    exp: &Experiment,
    push: &Push,
    p: &[f64; 4],
    uhat: &[[f64; 2]],
    settings: &LsqSettings,
    cb: LogBox,
) -> Result<DualFit, EstimateError> {
    let meas: Vec<[f64; 2]> = exp.markers.iter().map(|m| m.final_displacement()).collect();
    let trec = exp.protocol.t_recover;
    let resid = |x: &[f64]| -> Option<Vec<f64>> {
        let cu = [
            x[0].exp().clamp(cb.lo, cb.hi),
            x[1].exp().clamp(cb.lo, cb.hi),
        ];
        let s = calc::final_displacement(push, p, cu, trec)?;
        Some(
            uhat.iter()
                .zip(&meas)
                .flat_map(|(a, b)| [s * a[0] - b[0], s * a[1] - b[1]])
                .collect(),
        )
    };
    let x0 = [p[2].ln(), p[3].ln()];
    // plain log coordinates with a small initial trust region: the problem
    // is rank one (see the module docs), LM walks from c_load to the
    // nearest point of the solution curve
    let st = LsqSettings {
        stepbound: 0.1,
        ..*settings
    };
    let out = minimize(&x0, &resid, None, &st);
    if !out.objective.is_finite() {
        return Err(EstimateError::Numerical(format!(
            "the dual-moduli final-shape fit failed ({}, at c_unload = {:?})",
            out.termination,
            [out.x[0].exp(), out.x[1].exp()]
        )));
    }
    let cu = [
        out.x[0].exp().clamp(cb.lo, cb.hi),
        out.x[1].exp().clamp(cb.lo, cb.hi),
    ];
    Ok(DualFit {
        c_unload: cu,
        objective: out.objective,
        start: StartReport {
            initial: json!({"c1_unload": p[2], "c2_unload": p[3]}),
            result: json!({"c1_unload": cu[0], "c2_unload": cu[1]}),
            objective: out.objective,
            iterations: out.iterations,
            evaluations: out.evaluations,
            wall_time: out.wall_time,
            termination: out.termination,
            history: out.history.iter().map(|h| h.objective).collect(),
        },
    })
}

fn rms(a: &[f64]) -> f64 {
    if a.is_empty() {
        0.0
    } else {
        (a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64).sqrt()
    }
}

fn marker_rms(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
        .collect();
    rms(&d)
}

/// Least-squares scale s minimizing Σ‖s û_m − Δ_m‖².
fn scale_fit(uhat: &[[f64; 2]], disp: &[[f64; 2]]) -> f64 {
    let num: f64 = uhat
        .iter()
        .zip(disp)
        .map(|(a, b)| a[0] * b[0] + a[1] * b[1])
        .sum();
    let den: f64 = uhat.iter().map(|a| a[0] * a[0] + a[1] * a[1]).sum();
    num / den
}

/// The whole estimation (steps 1–3 and optionally the dual step).
pub fn estimate(exp: &Experiment, opts: &EstimateOptions) -> Result<EstimateReport, EstimateError> {
    let start = Instant::now();
    opts.validate()?;
    exp.validate()?;
    let settings = opts.lsq();
    let qs = QuasiStatic::new(exp)?;
    let x0: Vec<[f64; 2]> = exp.markers.iter().map(|m| m.x0).collect();
    let interp = Interpolator::new(&qs.model, &x0)?;

    // Step 1
    let t1 = Instant::now();
    let gfit = fit_gamma(exp, &qs, &interp, &opts.gamma_starts, &settings)?;
    let gamma_time = t1.elapsed().as_secs_f64();
    let gamma = gfit.gamma;
    let field = qs.field(gamma, false)?;
    let uhat = interp.eval(&field.u);
    let pr = &exp.protocol;
    let push = Push {
        v: pr.velocity,
        t_push: pr.t_push,
        t_hold: pr.t_hold,
        k: field.k,
        c3: exp.model.c3,
    };
    if field.k.is_nan() || field.k <= 0.0 {
        return Err(EstimateError::Numerical(format!(
            "force factor k(γ) = {} is not positive",
            field.k
        )));
    }

    // Step 2
    let disp_final: Vec<[f64; 2]> = exp.markers.iter().map(|m| m.final_displacement()).collect();
    let disp_held: Vec<[f64; 2]> = exp.markers.iter().map(|m| m.held_displacement()).collect();
    let d_final = scale_fit(&uhat, &disp_final);
    let integral = calc::force_integral(&exp.t, &exp.force, pr.t_release());
    let sum_c_raw = integral / (field.k * d_final);
    if !(sum_c_raw.is_finite() && sum_c_raw > 0.0) {
        return Err(EstimateError::Numerical(format!(
            "step 2: Σc = ∫F dt / (k d_final) = {integral} / ({} · {d_final}) is not positive; the final markers show no residual dent",
            field.k
        )));
    }

    let all_starts: Vec<[f64; 4]> = match (&opts.starts, opts.constraint) {
        (Some(s), _) => s.clone(),
        (None, Constraint::None) => FREE_STARTS.to_vec(),
        (None, Constraint::SumC) => SUMC_STARTS.to_vec(),
    };
    let n_st = opts
        .max_starts
        .unwrap_or(all_starts.len())
        .min(all_starts.len());
    let starts = &all_starts[..n_st];

    // Σc refined with the calculated model (recovery, quadrature)
    let mut sum_c = sum_c_raw;
    let mut factor = 1.0;
    let mut integral_used = integral;
    let mut passes = Vec::new();
    if opts.constraint == Constraint::SumC && opts.refine_sum_c {
        let (ts, _) = fit_samples(exp);
        for _ in 0..10 {
            let f = fit_force(
                exp,
                &push,
                gamma,
                Some(sum_c),
                ForceMethod::Calc,
                starts,
                &settings,
                opts.sim_dt,
                opts.bounds(),
            )?;
            let p = f.params;
            let s_inf = calc::final_displacement(&push, &p, [p[2], p[3]], f64::INFINITY);
            let s_fin = calc::final_displacement(&push, &p, [p[2], p[3]], pr.t_recover);
            let (Some(si), Some(sf)) = (s_inf, s_fin) else {
                break;
            };
            let fac = si / sf;
            let model: Vec<f64> = ts.iter().map(|&t| calc::force(&push, &p, t)).collect();
            let quad = calc::model_force_integral(&push, &p)
                - calc::force_integral(&ts, &model, pr.t_release());
            let new = (integral + quad) / (field.k * d_final * fac);
            if !(new.is_finite() && new > 0.0) {
                break;
            }
            passes.push(json!({"sum_c": sum_c, "recovery_factor": fac, "quadrature_correction": quad, "next_sum_c": new}));
            let done = ((new - sum_c) / sum_c).abs() < 1e-9;
            sum_c = new;
            factor = fac;
            integral_used = integral + quad;
            if done {
                break;
            }
        }
    }

    // Step 3
    let t3 = Instant::now();
    let constraint_sc = (opts.constraint == Constraint::SumC).then_some(sum_c);
    let ffit = fit_force(
        exp,
        &push,
        gamma,
        constraint_sc,
        opts.method,
        starts,
        &settings,
        opts.sim_dt,
        opts.bounds(),
    )?;
    let force_time = t3.elapsed().as_secs_f64();
    let p = ffit.params;

    // Dual step
    let dfit = if opts.dual {
        Some(fit_dual(exp, &push, &p, &uhat, &settings, opts.bounds().1)?)
    } else {
        None
    };
    let c_unload = dfit.as_ref().map(|d| d.c_unload).unwrap_or([p[2], p[3]]);
    let est = Estimate {
        gamma,
        E1: p[0],
        E2: p[1],
        c1: 0.5 * (p[2] + c_unload[0]),
        c2: 0.5 * (p[3] + c_unload[1]),
        c3: push.c3,
        alpha1: 0.5 * (p[2] - c_unload[0]),
        alpha2: 0.5 * (p[3] - c_unload[1]),
        sum_c: p[2] + p[3] + push.c3,
    };

    // Fit quality
    let (ts, fs) = fit_samples(exp);
    let f_fit: Vec<f64> = match opts.method {
        ForceMethod::Calc => ts.iter().map(|&t| calc::force(&push, &p, t)).collect(),
        ForceMethod::Sim => sim::SimForce::new(exp, gamma, opts.sim_dt, ts.clone())?.force(&p)?,
    };
    let f_res: Vec<f64> = f_fit.iter().zip(&fs).map(|(a, b)| a - b).collect();
    let d = exp.applied_displacement();
    let held_fit: Vec<[f64; 2]> = uhat.iter().map(|a| [d * a[0], d * a[1]]).collect();
    let s_model = calc::final_displacement(&push, &p, c_unload, pr.t_recover).unwrap_or(f64::NAN);
    let s_model_inf =
        calc::final_displacement(&push, &p, c_unload, f64::INFINITY).unwrap_or(f64::NAN);
    let final_fit: Vec<[f64; 2]> = uhat
        .iter()
        .map(|a| [s_model * a[0], s_model * a[1]])
        .collect();
    let fit = json!({
        "force_rms": rms(&f_res),
        "force_objective": f_res.iter().map(|v| v * v).sum::<f64>(),
        "force_peak_measured": fs.iter().cloned().fold(f64::MIN, f64::max),
        "held_rms": marker_rms(&held_fit, &disp_held),
        "final_rms": marker_rms(&final_fit, &disp_final),
        "top_residual_measured": d_final,
        "top_residual_model": s_model,
        "top_residual_model_infinite_recovery": s_model_inf,
        "top_residual_rel_error": (s_model - d_final) / d_final,
    });
    let to_pos = |dd: &[[f64; 2]]| -> Vec<[f64; 2]> {
        x0.iter()
            .zip(dd)
            .map(|(a, b)| [a[0] + b[0], a[1] + b[1]])
            .collect()
    };

    let mut convergence = Vec::new();
    for (i, s) in gfit.starts.iter().enumerate() {
        convergence.push((format!("gamma start {}", i + 1), s.history.clone()));
    }
    for (i, s) in ffit.starts.iter().enumerate() {
        convergence.push((format!("force start {}", i + 1), s.history.clone()));
    }
    if let Some(df) = &dfit {
        convergence.push(("dual (final shape)".into(), df.start.history.clone()));
    }
    let steps = json!({
        "gamma": {
            "gamma": gamma,
            "objective": gfit.objective,
            "wall_time": gamma_time,
            "starts": gfit.starts,
        },
        "sum_c": {
            "force_integral": integral,
            "k": field.k,
            "d_final_measured": d_final,
            "sum_c_eq_5_2": sum_c_raw,
            "force_integral_refined": integral_used,
            "recovery_factor": factor,
            "sum_c": sum_c,
            "passes": passes,
        },
        "force_fit": {
            "method": opts.method,
            "constraint": opts.constraint,
            "samples": ts.len(),
            "objective": ffit.objective,
            "wall_time": force_time,
            "wall_time_per_start": force_time / ffit.starts.len().max(1) as f64,
            "starts": ffit.starts,
            "best": named4(&p),
        },
        "dual": dfit.as_ref().map(|df| json!({
            "c_load": [p[2], p[3]],
            "c_unload": df.c_unload,
            "objective": df.objective,
            "start": df.start,
            "note": "the final shape is s(t_final)·û: one scalar, so one combination of (c1_unload, c2_unload) is determined; LM started at c_unload = c_load",
        })),
    });
    let plot = PlotData {
        t: ts,
        force_measured: fs,
        force_fitted: f_fit,
        force_alt: None,
        held_measured: exp.markers.iter().map(|m| m.held).collect(),
        held_fitted: to_pos(&held_fit),
        final_measured: exp.markers.iter().map(|m| m.fin).collect(),
        final_fitted: to_pos(&final_fit),
        convergence,
        t_push: pr.t_push,
        t_release: pr.t_release(),
    };
    Ok(EstimateReport {
        experiment: exp.name.clone(),
        options: opts.clone(),
        estimate: est,
        steps,
        fit,
        wall_time: start.elapsed().as_secs_f64(),
        plot,
    })
}

/// Writes `<preset_name>.toml` (a one-preset file that a trial accepts as
/// `[material] file = "..."`), `report.json`, `force.svg`, `markers.svg`,
/// `convergence.svg` into `dir` (created if missing), each whole or not at all.
pub fn write_estimate_outputs(
    dir: &Path,
    report: &EstimateReport,
) -> Result<Vec<PathBuf>, EstimateError> {
    std::fs::create_dir_all(dir).map_err(|e| EstimateError::Write {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let werr = |e: ExperimentError| match e {
        ExperimentError::Write { path, message } => EstimateError::Write { path, message },
        other => EstimateError::Experiment(other),
    };
    let mut out = Vec::new();
    let name = &report.options.preset_name;
    let toml = MaterialPresets::to_toml(
        name,
        &format!("estimated from experiment '{}'", report.experiment),
        &format!(
            "rheograsp estimate (method {:?}, constraint {:?}, dual {})",
            report.options.method, report.options.constraint, report.options.dual
        ),
        &report.estimate.material(),
    );
    out.push(
        experiment::write_atomic(dir, &format!("{name}.toml"), toml.as_bytes()).map_err(werr)?,
    );
    let json = serde_json::to_vec_pretty(report).map_err(|e| EstimateError::Write {
        path: dir.join("report.json").display().to_string(),
        message: e.to_string(),
    })?;
    out.push(experiment::write_atomic(dir, "report.json", &json).map_err(werr)?);
    out.extend(plots::write_plots(dir, report)?);
    Ok(out)
}
