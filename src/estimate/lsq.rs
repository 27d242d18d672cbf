//! Levenberg–Marquardt least squares (the `levenberg-marquardt` crate, a
//! MINPACK-style trust-region LM) over closures, with a recorded convergence
//! history: one entry per Jacobian evaluation, i.e. per accepted iterate.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use serde::Serialize;
use std::cell::RefCell;
use std::time::Instant;

/// Residual function: parameters → residuals (None = not computable there).
pub type ResidualFn<'a> = dyn Fn(&[f64]) -> Option<Vec<f64>> + 'a;
/// Jacobian function: parameters → m × n Jacobian of the residuals.
pub type JacobianFn<'a> = dyn Fn(&[f64]) -> Option<DMatrix<f64>> + 'a;

/// One point of a convergence history.
#[derive(Debug, Clone, Serialize)]
pub struct HistoryPoint {
    /// Iteration number (0 = initial point).
    pub iteration: usize,
    /// Objective Σ r² at that iterate.
    pub objective: f64,
    /// Parameters (in the optimizer's coordinates, e.g. logs) at that iterate.
    pub x: Vec<f64>,
}

/// Outcome of one minimization.
#[derive(Debug, Clone, Serialize)]
pub struct LsqOutcome {
    pub x0: Vec<f64>,
    pub x: Vec<f64>,
    /// Final objective Σ r² (not ½ Σ r²).
    pub objective: f64,
    /// Iterations (Jacobian evaluations − 1, accepted steps).
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
    /// Termination reason (text of the crate's `TerminationReason`).
    pub termination: String,
    pub success: bool,
    /// Wall time (s).
    pub wall_time: f64,
    pub history: Vec<HistoryPoint>,
}

/// Settings of the LM runs.
#[derive(Debug, Clone, Copy)]
pub struct LsqSettings {
    /// Relative tolerance on the objective (thesis: 1e-6 on E, here default 1e-10), ≥ 0.
    pub ftol: f64,
    /// Relative tolerance on the parameters (thesis 1e-6), ≥ 0.
    pub xtol: f64,
    /// Residual evaluations allowed = patience · (n + 1).
    pub patience: usize,
    /// Forward-difference step for a numerical Jacobian (in parameter units).
    pub fd_step: f64,
    /// Initial trust-region radius factor (crate `stepbound`), > 0. Default 100.
    pub stepbound: f64,
}

impl Default for LsqSettings {
    fn default() -> Self {
        Self {
            ftol: 1e-10,
            xtol: 1e-8,
            patience: 100,
            fd_step: 1e-6,
            stepbound: 100.0,
        }
    }
}

struct Problem<'a> {
    x: DVector<f64>,
    r: Option<DVector<f64>>,
    resid: &'a ResidualFn<'a>,
    jac: Option<&'a JacobianFn<'a>>,
    fd_step: f64,
    history: RefCell<Vec<HistoryPoint>>,
    evals: RefCell<usize>,
}

impl Problem<'_> {
    fn eval(&self, x: &[f64]) -> Option<DVector<f64>> {
        *self.evals.borrow_mut() += 1;
        let r = (self.resid)(x)?;
        if r.iter().all(|v| v.is_finite()) {
            Some(DVector::from_vec(r))
        } else {
            None
        }
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
        self.r = self.eval(x.as_slice());
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.r.clone()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r = self.r.as_ref()?;
        {
            let mut h = self.history.borrow_mut();
            let it = h.len();
            h.push(HistoryPoint {
                iteration: it,
                objective: r.norm_squared(),
                x: self.x.as_slice().to_vec(),
            });
        }
        if let Some(j) = self.jac {
            let m = j(self.x.as_slice())?;
            return m.iter().all(|v| v.is_finite()).then_some(m);
        }
        let n = self.x.len();
        let mut m = DMatrix::zeros(r.len(), n);
        for k in 0..n {
            let mut xp = self.x.as_slice().to_vec();
            let h = self.fd_step * xp[k].abs().max(1.0);
            xp[k] += h;
            let rp = self.eval(&xp)?;
            for i in 0..r.len() {
                m[(i, k)] = (rp[i] - r[i]) / h;
            }
        }
        Some(m)
    }
}

/// Minimizes Σ r(x)² from `x0` by Levenberg–Marquardt. `jac` = None uses
/// forward differences.
pub fn minimize(
    x0: &[f64],
    resid: &ResidualFn<'_>,
    jac: Option<&JacobianFn<'_>>,
    settings: &LsqSettings,
) -> LsqOutcome {
    let start = Instant::now();
    let mut p = Problem {
        x: DVector::from_column_slice(x0),
        r: None,
        resid,
        jac,
        fd_step: settings.fd_step,
        history: RefCell::new(Vec::new()),
        evals: RefCell::new(0),
    };
    p.r = p.eval(x0);
    let lm = LevenbergMarquardt::new()
        .with_ftol(settings.ftol)
        .with_xtol(settings.xtol)
        .with_patience(settings.patience)
        .with_stepbound(settings.stepbound);
    let (p, report) = lm.minimize(p);
    let x = p.x.as_slice().to_vec();
    let objective =
        p.r.as_ref()
            .map(|r| r.norm_squared())
            .unwrap_or(f64::INFINITY);
    let mut history = p.history.into_inner();
    if history.last().is_none_or(|h| h.x != x) {
        let it = history.len();
        history.push(HistoryPoint {
            iteration: it,
            objective,
            x: x.clone(),
        });
    }
    LsqOutcome {
        x0: x0.to_vec(),
        x,
        objective,
        iterations: history.len().saturating_sub(1),
        evaluations: p.evals.into_inner(),
        termination: format!("{:?}", report.termination),
        success: report.termination.was_successful(),
        wall_time: start.elapsed().as_secs_f64(),
        history,
    }
}
