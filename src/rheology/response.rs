//! Exact time stepping of parallel models.
//!
//! Under strain control every Maxwell branch of a parallel model obeys
//! σ̇_i + r_i σ_i = E_i ε̇ (Eq. 2.15). Over a step of length h with constant
//! strain rate ε̇ this has the exact solution
//!
//! ```text
//!   σ_i(t+h) = e^{−h/τ_i} σ_i(t) + E_i τ_i (1 − e^{−h/τ_i}) ε̇,   τ_i = c_i/E_i,
//! ```
//!
//! so a piecewise-linear strain history ([`StrainHistory`]) is integrated
//! without discretization error. The total stress is
//! σ = Σ_i σ_i + c_{n+1} ε̇ (type 1) or Σ_i σ_i (type 2).
//!
//! Under stress control with σ = 0 (recovery after release) a parallel type 1
//! model obeys ε̇ = −Σ_i σ_i / c_{n+1}, σ̇_i = E_i ε̇ − r_i σ_i. With
//! y_i = σ_i/√E_i this is ẏ = −K y, K = diag(r) + √E √Eᵀ / c_{n+1} symmetric
//! positive definite, solved exactly by its eigen-decomposition
//! ([`ParallelType1::recover`]).

use super::elements::maxwell_step;
use super::generalized::{ParallelType1, ParallelType2};
use super::{check_finite, check_nonnegative, RheologyError};
use nalgebra::{DVector, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// A piecewise-linear strain history: knots `times` (s, strictly increasing,
/// finite) and `strains` (dimensionless, finite), linear in between.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StrainHistory {
    times: Vec<f64>,
    strains: Vec<f64>,
}

impl StrainHistory {
    /// History from knots. Errors on length mismatch, fewer than one knot,
    /// non-finite values or non-increasing times.
    pub fn new(times: Vec<f64>, strains: Vec<f64>) -> Result<Self, RheologyError> {
        if times.len() != strains.len() || times.is_empty() {
            return Err(RheologyError::Invalid(format!(
                "StrainHistory: {} times and {} strains given; expected equal, nonzero lengths",
                times.len(),
                strains.len()
            )));
        }
        for (k, (&t, &e)) in times.iter().zip(&strains).enumerate() {
            check_finite(&format!("StrainHistory.times[{k}] (s)"), t)?;
            check_finite(&format!("StrainHistory.strains[{k}]"), e)?;
        }
        if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(RheologyError::Invalid(format!(
                "StrainHistory.times[{}] = {:e} s is not greater than times[{k}] = {:e} s; expected strictly increasing times",
                k + 1,
                times[k + 1],
                times[k]
            )));
        }
        Ok(Self { times, strains })
    }

    /// Push at constant strain rate `p` (1/s, finite) for `t_p` (s, > 0) from
    /// ε = 0 at t = 0, then hold for `t_h` (s, ≥ 0; no hold knot if 0).
    pub fn push_hold(p: f64, t_p: f64, t_h: f64) -> Result<Self, RheologyError> {
        check_finite("p (strain rate, 1/s)", p)?;
        super::check_positive("StrainHistory::push_hold", "t_p (s)", t_p)?;
        check_nonnegative("t_h (hold duration, s)", t_h)?;
        let mut times = vec![0.0, t_p];
        let mut strains = vec![0.0, p * t_p];
        if t_h > 0.0 {
            times.push(t_p + t_h);
            strains.push(p * t_p);
        }
        Self::new(times, strains)
    }

    /// Knot times (s).
    pub fn times(&self) -> &[f64] {
        &self.times
    }
    /// Knot strains.
    pub fn strains(&self) -> &[f64] {
        &self.strains
    }
    /// Strain rate (1/s) on segment k (between knots k and k+1).
    fn rate(&self, k: usize) -> f64 {
        (self.strains[k + 1] - self.strains[k]) / (self.times[k + 1] - self.times[k])
    }
}

/// State of a parallel model: total strain and the stress of each Maxwell
/// branch (Pa). The parallel dashpot carries no state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParallelState {
    /// Total strain ε (dimensionless).
    pub strain: f64,
    /// Branch stresses σ_i (Pa), one per Maxwell branch.
    pub branch_stress: Vec<f64>,
}

impl ParallelState {
    /// Relaxed state (all branch stresses zero) at strain `strain`.
    pub fn relaxed(n_branches: usize, strain: f64) -> Self {
        Self {
            strain,
            branch_stress: vec![0.0; n_branches],
        }
    }
}

/// Branch moduli of a parallel model: (E_i, c_i) and the dashpot c_{n+1}
/// (0 for type 2).
#[derive(Debug, Clone)]
pub(crate) struct BranchSet {
    pub e: Vec<f64>,
    pub c: Vec<f64>,
    pub c_dashpot: f64,
}

impl BranchSet {
    pub(crate) fn of_type1(m: &ParallelType1) -> Self {
        Self {
            e: m.maxwell().iter().map(|b| b.e()).collect(),
            c: m.maxwell().iter().map(|b| b.c()).collect(),
            c_dashpot: m.dashpot().c(),
        }
    }
    pub(crate) fn of_type2(m: &ParallelType2) -> Self {
        Self {
            e: m.maxwell().iter().map(|b| b.e()).collect(),
            c: m.maxwell().iter().map(|b| b.c()).collect(),
            c_dashpot: 0.0,
        }
    }
    fn step(&self, sigma: &mut [f64], rate: f64, h: f64) {
        for ((s, &e), &c) in sigma.iter_mut().zip(&self.e).zip(&self.c) {
            *s = maxwell_step(e, c, *s, rate, h);
        }
    }
}

fn check_state(state: &ParallelState, n: usize) -> Result<(), RheologyError> {
    if state.branch_stress.len() != n {
        return Err(RheologyError::Invalid(format!(
            "ParallelState.branch_stress has {} entries; the model has {n} Maxwell branches",
            state.branch_stress.len()
        )));
    }
    Ok(())
}

fn check_step(strain_rate: f64, h: f64) -> Result<(), RheologyError> {
    check_finite("strain_rate (1/s)", strain_rate)?;
    check_nonnegative("h (step length, s)", h)?;
    Ok(())
}

/// Exact step of `state` at constant rate; returns σ at the end of the step
/// (with the dashpot term of this rate).
pub(crate) fn step_state(
    set: &BranchSet,
    state: &mut ParallelState,
    strain_rate: f64,
    h: f64,
) -> Result<f64, RheologyError> {
    check_state(state, set.e.len())?;
    check_step(strain_rate, h)?;
    set.step(&mut state.branch_stress, strain_rate, h);
    state.strain += strain_rate * h;
    Ok(state.branch_stress.iter().sum::<f64>() + set.c_dashpot * strain_rate)
}

/// Stress at every knot of `history` from a relaxed start, with the moduli of
/// `load` before `switch_time` and of `unload` from then on.
///
/// Entry 0 is σ(t_0⁺) (branches relaxed, dashpot at the first segment's
/// rate); entry k ≥ 1 is the left limit σ(t_k⁻) (dashpot at the rate of the
/// segment ending at t_k).
pub(crate) fn piecewise_response(
    history: &StrainHistory,
    load: &BranchSet,
    unload: &BranchSet,
    switch_time: Option<f64>,
) -> Vec<f64> {
    let released = |t: f64| switch_time.is_some_and(|ts| t >= ts);
    let set_at = |t: f64| if released(t) { unload } else { load };
    let times = history.times();
    let n_knots = times.len();
    let mut sigma = vec![0.0; load.e.len()];
    let mut out = Vec::with_capacity(n_knots);
    let rate0 = if n_knots > 1 { history.rate(0) } else { 0.0 };
    out.push(set_at(times[0]).c_dashpot * rate0);
    for k in 1..n_knots {
        let rate = history.rate(k - 1);
        let (ta, tb) = (times[k - 1], times[k]);
        let mut t = ta;
        let mut last_set = set_at(ta);
        if let Some(ts) = switch_time {
            if ta < ts && ts < tb {
                last_set.step(&mut sigma, rate, ts - ta);
                t = ts;
                last_set = unload;
            }
        }
        last_set.step(&mut sigma, rate, tb - t);
        out.push(sigma.iter().sum::<f64>() + last_set.c_dashpot * rate);
    }
    out
}

/// Exact stress-free recovery of a parallel type 1 model (see module docs).
pub(crate) fn recover_type1(
    set: &BranchSet,
    state: &ParallelState,
    t: f64,
) -> Result<ParallelState, RheologyError> {
    let n = set.e.len();
    check_state(state, n)?;
    check_nonnegative("t (recovery time, s)", t)?;
    if n == 0 {
        return Ok(state.clone());
    }
    let sq: DVector<f64> = DVector::from_iterator(n, set.e.iter().map(|e| e.sqrt()));
    let mut k = &sq * sq.transpose() / set.c_dashpot;
    for i in 0..n {
        k[(i, i)] += set.e[i] / set.c[i];
    }
    let eig = SymmetricEigen::new(k);
    let y0 = DVector::from_iterator(
        n,
        state
            .branch_stress
            .iter()
            .zip(sq.iter())
            .map(|(s, q)| s / q),
    );
    let z0 = eig.eigenvectors.transpose() * &y0;
    let decay = DVector::from_iterator(n, eig.eigenvalues.iter().map(|l| (-l * t).exp()));
    let integ = DVector::from_iterator(
        n,
        eig.eigenvalues
            .iter()
            .map(|&l| super::one_minus_exp_neg(l * t) / l),
    );
    let y = &eig.eigenvectors * z0.component_mul(&decay);
    let y_int = &eig.eigenvectors * z0.component_mul(&integ);
    let strain = state.strain - sq.dot(&y_int) / set.c_dashpot;
    let branch_stress = y.iter().zip(sq.iter()).map(|(y, q)| y * q).collect();
    Ok(ParallelState {
        strain,
        branch_stress,
    })
}

impl ParallelType1 {
    /// Exact step of `state` over `h` (s, ≥ 0) at constant `strain_rate`
    /// (1/s); returns the total stress σ = Σσ_i + c_{n+1} ε̇ (Pa) at the end
    /// of the step. Errors if the state has the wrong number of branches.
    pub fn step(
        &self,
        state: &mut ParallelState,
        strain_rate: f64,
        h: f64,
    ) -> Result<f64, RheologyError> {
        step_state(&BranchSet::of_type1(self), state, strain_rate, h)
    }

    /// Stress (Pa) at every knot of a piecewise-linear strain history, from a
    /// relaxed start. Entry 0 is σ(t_0⁺); entry k ≥ 1 is the left limit
    /// σ(t_k⁻) (the dashpot term uses the rate of the segment ending at t_k).
    pub fn stress_response(&self, history: &StrainHistory) -> Vec<f64> {
        let set = BranchSet::of_type1(self);
        piecewise_response(history, &set, &set, None)
    }

    /// State after stress-free recovery for `t` (s, ≥ 0) from `state`
    /// (exact; see module docs). As t → ∞ the strain tends to
    /// [`ParallelType1::residual_strain_after_release`].
    pub fn recover(&self, state: &ParallelState, t: f64) -> Result<ParallelState, RheologyError> {
        recover_type1(&BranchSet::of_type1(self), state, t)
    }
}

impl ParallelType2 {
    /// Exact step of `state` over `h` (s, ≥ 0) at constant `strain_rate`
    /// (1/s); returns the total stress σ = Σσ_i (Pa) at the end of the step.
    pub fn step(
        &self,
        state: &mut ParallelState,
        strain_rate: f64,
        h: f64,
    ) -> Result<f64, RheologyError> {
        step_state(&BranchSet::of_type2(self), state, strain_rate, h)
    }

    /// Stress (Pa) at every knot of a piecewise-linear strain history, from a
    /// relaxed start (σ(t_0) = 0, then σ(t_k)).
    pub fn stress_response(&self, history: &StrainHistory) -> Vec<f64> {
        let set = BranchSet::of_type2(self);
        piecewise_response(history, &set, &set, None)
    }
}
