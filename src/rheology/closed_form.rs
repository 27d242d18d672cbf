//! Closed forms for parallel models under the push–hold–release protocol
//! (thesis section 2.3).
//!
//! Protocol: from rest, strain rate ε̇ = p for 0 ≤ t ≤ t_p (push), ε̇ = 0 for
//! t_p < t ≤ t_p + t_h (hold), then release (σ = 0) and recovery.
//!
//! * Push (Eq. 2.20, type 1): σ(t) = Σ_i c_i p (1 − e^{−r_i t}) + c_{n+1} p;
//!   type 2 (Eq. 2.28) without the last term.
//! * Hold (Eq. 2.21, both types): σ(t) = Σ_i c_i p (1 − e^{−r_i t_p}) e^{−r_i (t − t_p)}.
//!   For type 1 the stress drops by c_{n+1} p at t_p.
//! * Stress integral over push and hold (closed form):
//!   ∫₀^{t_p+t_h} σ dt = Σ_i c_i p [t_p − (1 − e^{−r_i t_p})/r_i]
//!   + Σ_i c_i p (1 − e^{−r_i t_p})(1 − e^{−r_i t_h})/r_i + c_{n+1} p t_p.
//! * Residual strain (Eq. 2.27): ε(∞) = ∫₀^{t_p+t_h} σ dt / Σ_{i=1}^{n+1} c_i
//!   (Σ_{i=1}^{n} c_i for type 2).
//! * Residual strain when the viscous moduli change at release to c'_i (dual
//!   moduli). Integrating Σ_i c'_i ε̇ᵢ^{vis} + c'_{n+1} ε̇ = 0 (Eq. 2.22 with the
//!   new moduli) from the release time t_r to ∞, with εᵢ^{vis}(∞) = ε(∞) and
//!   εᵢ^{vis}(t_r) = ε_r − σ_i(t_r)/E_i, gives
//!   ε(∞) = ε_r − Σ_i (c'_i/E_i) σ_i(t_r) / Σ_j c'_j
//!   (Σ_j over all dashpots incl. c'_{n+1}). For c' = c this is Eq. 2.27,
//!   since ∫₀^{t_r} σ_i dt = c_i εᵢ^{vis}(t_r). The same holds for type 2
//!   (the instantaneous elastic jump at release does not move the dashpots).
//!
//! The `*_stress` functions take raw f64 for use in fitting loops: they
//! return 0 for t < 0 and NaN if t_p < 0 or an input is NaN.

use super::generalized::{ParallelType1, ParallelType2};
use super::response::{BranchSet, ParallelState};
use super::{check_finite, check_nonnegative, one_minus_exp_neg, RheologyError};

impl BranchSet {
    /// Branch stresses σ_i(t) under push (t ≤ t_p) / hold (t > t_p).
    pub(crate) fn push_hold_branches(&self, p: f64, t_p: f64, t: f64) -> Vec<f64> {
        self.e
            .iter()
            .zip(&self.c)
            .map(|(&e, &c)| {
                let r = e / c;
                if t.is_nan() || t_p.is_nan() || t_p < 0.0 {
                    f64::NAN
                } else if t < 0.0 {
                    0.0
                } else if t <= t_p {
                    c * p * one_minus_exp_neg(r * t)
                } else {
                    c * p * one_minus_exp_neg(r * t_p) * (-r * (t - t_p)).exp()
                }
            })
            .collect()
    }

    /// Total stress under push/hold (Eqs. 2.20/2.28 and 2.21).
    pub(crate) fn push_hold_stress(&self, p: f64, t_p: f64, t: f64) -> f64 {
        let branches: f64 = self.push_hold_branches(p, t_p, t).iter().sum();
        if branches.is_nan() {
            return f64::NAN;
        }
        let dashpot = if (0.0..=t_p).contains(&t) {
            self.c_dashpot * p
        } else {
            0.0
        };
        branches + dashpot
    }

    /// State (strain, branch stresses) at time t of the push/hold protocol.
    pub(crate) fn push_hold_state(&self, p: f64, t_p: f64, t: f64) -> ParallelState {
        ParallelState {
            strain: p * t.clamp(0.0, t_p.max(0.0)),
            branch_stress: self.push_hold_branches(p, t_p, t),
        }
    }

    /// ∫₀^{t_p+t_h} σ dt in closed form.
    pub(crate) fn stress_integral(&self, p: f64, t_p: f64, t_h: f64) -> f64 {
        let branches: f64 = self
            .e
            .iter()
            .zip(&self.c)
            .map(|(&e, &c)| {
                let r = e / c;
                let push = c * p * (t_p - one_minus_exp_neg(r * t_p) / r);
                let hold = c * p * one_minus_exp_neg(r * t_p) * one_minus_exp_neg(r * t_h) / r;
                push + hold
            })
            .sum();
        branches + self.c_dashpot * p * t_p
    }

    pub(crate) fn viscous_sum(&self) -> f64 {
        self.c.iter().sum::<f64>() + self.c_dashpot
    }

    /// ε(∞) = ε_r − Σ (c_i/E_i) σ_i / Σ c with this set's moduli.
    pub(crate) fn residual_after_release(
        &self,
        state: &ParallelState,
    ) -> Result<f64, RheologyError> {
        if state.branch_stress.len() != self.e.len() {
            return Err(RheologyError::Invalid(format!(
                "ParallelState.branch_stress has {} entries; the model has {} Maxwell branches",
                state.branch_stress.len(),
                self.e.len()
            )));
        }
        check_finite("ParallelState.strain", state.strain)?;
        for (k, &s) in state.branch_stress.iter().enumerate() {
            check_finite(&format!("ParallelState.branch_stress[{k}] (Pa)"), s)?;
        }
        let weighted: f64 = state
            .branch_stress
            .iter()
            .zip(self.e.iter().zip(&self.c))
            .map(|(s, (e, c))| c / e * s)
            .sum();
        Ok(state.strain - weighted / self.viscous_sum())
    }
}

pub(crate) fn check_protocol(p: f64, t_p: f64, t_h: f64) -> Result<(), RheologyError> {
    check_finite("p (strain rate, 1/s)", p)?;
    check_nonnegative("t_p (push duration, s)", t_p)?;
    check_nonnegative("t_h (hold duration, s)", t_h)?;
    Ok(())
}

macro_rules! push_hold_impl {
    ($ty:ty, $set:path, $push_eq:literal, $sum_limit:literal) => {
        impl $ty {
            #[doc = concat!("Stress (Pa) while pushing at strain rate `p` (1/s), Eq. ", $push_eq, ", at 0 ≤ t ≤ t_p (s).")]
            pub fn push_stress(&self, p: f64, t: f64) -> f64 {
                let set = $set(self);
                set.e
                    .iter()
                    .zip(&set.c)
                    .map(|(&e, &c)| c * p * one_minus_exp_neg(e / c * t))
                    .sum::<f64>()
                    + set.c_dashpot * p
            }

            /// Stress (Pa) while holding after a push of `t_p` (s) at rate `p`
            /// (1/s), Eq. 2.21, at t > t_p (s).
            pub fn hold_stress(&self, p: f64, t_p: f64, t: f64) -> f64 {
                let set = $set(self);
                set.e
                    .iter()
                    .zip(&set.c)
                    .map(|(&e, &c)| {
                        let r = e / c;
                        c * p * one_minus_exp_neg(r * t_p) * (-r * (t - t_p)).exp()
                    })
                    .sum()
            }

            #[doc = concat!("Stress (Pa) of the push–hold protocol at time `t` (s): Eq. ", $push_eq, " for 0 ≤ t ≤ t_p, Eq. 2.21 for t > t_p, 0 for t < 0 (NaN if t_p < 0).")]
            pub fn push_hold_stress(&self, p: f64, t_p: f64, t: f64) -> f64 {
                $set(self).push_hold_stress(p, t_p, t)
            }

            /// Closed-form state (strain p·min(t, t_p), branch stresses) at
            /// time `t` (s) of the push–hold protocol.
            pub fn push_hold_state(&self, p: f64, t_p: f64, t: f64) -> ParallelState {
                $set(self).push_hold_state(p, t_p, t)
            }

            /// ∫₀^{t_p+t_h} σ dt (Pa·s) in closed form (see module docs).
            pub fn stress_integral(&self, p: f64, t_p: f64, t_h: f64) -> Result<f64, RheologyError> {
                check_protocol(p, t_p, t_h)?;
                Ok($set(self).stress_integral(p, t_p, t_h))
            }

            #[doc = concat!("Residual strain ε(∞) after push (rate `p` 1/s, `t_p` s), hold (`t_h` s) and release, Eq. 2.27: ∫₀^{t_p+t_h} σ dt / Σ_{i=1}^{", $sum_limit, "} c_i.")]
            pub fn residual_strain(&self, p: f64, t_p: f64, t_h: f64) -> Result<f64, RheologyError> {
                check_protocol(p, t_p, t_h)?;
                let set = $set(self);
                Ok(set.stress_integral(p, t_p, t_h) / set.viscous_sum())
            }

            /// Residual strain ε(∞) after release from `state` when `self`'s
            /// viscous moduli c'_i apply during recovery:
            /// ε(∞) = ε_r − Σ_i (c'_i/E_i) σ_i(t_r) / Σ_j c'_j (see module docs).
            pub fn residual_strain_after_release(&self, state: &ParallelState) -> Result<f64, RheologyError> {
                $set(self).residual_after_release(state)
            }
        }
    };
}

push_hold_impl!(ParallelType1, BranchSet::of_type1, "2.20", "n+1");
push_hold_impl!(ParallelType2, BranchSet::of_type2, "2.28", "n");
