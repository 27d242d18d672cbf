//! The common linear constitutive law of Table 2.1.
//!
//! A [`ConstitutiveLaw`] stores the coefficient vectors of
//!
//! ```text
//!   Σ_j stress[j] dʲσ/dtʲ = Σ_i strain[i] dⁱε/dtⁱ
//! ```
//!
//! (index = order of the time derivative). With zero initial conditions its
//! Laplace transform gives the transfer function (complex modulus)
//!
//! ```text
//!   H(s) = σ(s)/ε(s) = (Σ_i strain[i] sⁱ) / (Σ_j stress[j] sʲ).
//! ```
//!
//! Serial models (Eqs. 2.12, 2.13) are written with `stress = B^{s}` and
//! `strain = [0, A_0, …, A_n]`; parallel models (Eqs. 2.16, 2.18) with
//! `stress = A` and `strain = [0, B^{p}_1, …]`. Two laws describe the same
//! behaviour iff their vectors agree up to one common nonzero factor, which
//! [`ConstitutiveLaw::normalized`] removes.

use super::RheologyError;
use nalgebra::Complex;
use serde::{Deserialize, Serialize};

/// Coefficients of `Σ_j stress[j] dʲσ/dtʲ = Σ_i strain[i] dⁱε/dtⁱ` (Table 2.1).
/// `stress[j]` has unit (stress unit)⁻¹·(strain unit)·s^j relative to the
/// strain side; only ratios are physical.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstitutiveLaw {
    /// Coefficients of σ, dσ/dt, d²σ/dt², … (index = derivative order).
    pub stress: Vec<f64>,
    /// Coefficients of ε, dε/dt, d²ε/dt², … (index = derivative order).
    pub strain: Vec<f64>,
}

/// Evaluate Σ_k p[k] s^k by Horner's scheme.
fn horner(p: &[f64], s: Complex<f64>) -> Complex<f64> {
    p.iter()
        .rev()
        .fold(Complex::new(0.0, 0.0), |acc, &a| acc * s + a)
}

/// Drop trailing exact zeros.
fn trimmed(p: &[f64]) -> &[f64] {
    let len = p.iter().rposition(|&x| x != 0.0).map_or(0, |k| k + 1);
    &p[..len]
}

impl ConstitutiveLaw {
    /// A law from its coefficient vectors. Errors if a coefficient is not
    /// finite or if the stress side is identically zero.
    pub fn new(stress: Vec<f64>, strain: Vec<f64>) -> Result<Self, RheologyError> {
        let law = Self { stress, strain };
        law.validate()?;
        Ok(law)
    }

    /// Check that all coefficients are finite and the stress side has a
    /// nonzero coefficient.
    pub fn validate(&self) -> Result<(), RheologyError> {
        for (side, v) in [("stress", &self.stress), ("strain", &self.strain)] {
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(RheologyError::InvalidInput {
                    what: format!("ConstitutiveLaw.{side}[{k}]"),
                    value: v[k],
                    expected: "a finite coefficient",
                });
            }
        }
        if trimmed(&self.stress).is_empty() {
            return Err(RheologyError::Invalid(
                "ConstitutiveLaw.stress: all coefficients are zero; expected at least one nonzero stress coefficient".into(),
            ));
        }
        Ok(())
    }

    /// Transfer function H(s) = σ(s)/ε(s) = Σ strain\[i\] sⁱ / Σ stress\[j\] sʲ
    /// at a complex Laplace variable `s` (1/s). For s = iω this is the
    /// complex modulus of the steady sinusoidal response (Pa).
    pub fn transfer(&self, s: Complex<f64>) -> Complex<f64> {
        horner(&self.strain, s) / horner(&self.stress, s)
    }

    /// Transfer function at a real `s` (1/s).
    pub fn transfer_real(&self, s: f64) -> f64 {
        self.transfer(Complex::new(s, 0.0)).re
    }

    /// Residual Σ_j stress\[j\] σ⁽ʲ⁾ − Σ_i strain\[i\] ε⁽ⁱ⁾ for given derivative
    /// values (`sigma_derivs[j]` = dʲσ/dtʲ, `eps_derivs[i]` = dⁱε/dtⁱ; missing
    /// derivatives count as zero). Zero when the law is satisfied.
    pub fn residual(&self, sigma_derivs: &[f64], eps_derivs: &[f64]) -> f64 {
        let lhs: f64 = self
            .stress
            .iter()
            .zip(sigma_derivs)
            .map(|(a, d)| a * d)
            .sum();
        let rhs: f64 = self.strain.iter().zip(eps_derivs).map(|(b, d)| b * d).sum();
        lhs - rhs
    }

    /// Highest derivative orders (stress side, strain side) after dropping
    /// trailing zero coefficients (`None` if a side is identically zero).
    pub fn orders(&self) -> (Option<usize>, Option<usize>) {
        let o = |p: &[f64]| trimmed(p).len().checked_sub(1);
        (o(&self.stress), o(&self.strain))
    }

    /// The same law scaled so that the highest-order nonzero stress
    /// coefficient is 1, with trailing zero coefficients removed. Two laws are
    /// equal up to a common scale iff their normalized forms are equal.
    pub fn normalized(&self) -> Result<Self, RheologyError> {
        self.validate()?;
        let stress = trimmed(&self.stress);
        let lead = stress[stress.len() - 1];
        Ok(Self {
            stress: stress.iter().map(|x| x / lead).collect(),
            strain: trimmed(&self.strain).iter().map(|x| x / lead).collect(),
        })
    }

    /// Whether two laws agree up to a common scale: after normalization both
    /// have the same orders and every coefficient pair satisfies
    /// |a − b| ≤ `rel_tol`·max(|a|, |b|) (exact zeros must match exactly).
    /// Returns false if either law is invalid.
    pub fn equivalent(&self, other: &Self, rel_tol: f64) -> bool {
        let (Ok(a), Ok(b)) = (self.normalized(), other.normalized()) else {
            return false;
        };
        let close = |x: &[f64], y: &[f64]| {
            x.len() == y.len()
                && x.iter()
                    .zip(y)
                    .all(|(p, q)| (p - q).abs() <= rel_tol * p.abs().max(q.abs()))
        };
        close(&a.stress, &b.stress) && close(&a.strain, &b.strain)
    }
}
