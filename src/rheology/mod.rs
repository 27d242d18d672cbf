//! 1D physically-based models (thesis chapter 2).
//!
//! * [`elements`]: the four basic elements of Eq. 2.1 (elastic, viscous,
//!   Maxwell, Kelvin) with validated parameters.
//! * [`law`]: the common linear constitutive law of Table 2.1,
//!   `Σ_j a_j dʲσ/dtʲ = Σ_i b_i dⁱε/dtⁱ`, its transfer function σ(s)/ε(s)
//!   and a scale-free comparison.
//! * [`generalized`]: generalized serial models of type 1 and 2 (Fig. 2.3)
//!   and parallel models of type 1 and 2 (Fig. 2.4) with the coefficients
//!   A_i (Eqs. 2.5–2.6), B_{i,k} (2.8–2.9), B^{s1} (2.11), B^{s2} (2.14),
//!   B^{p1} (2.17) and B^{p2} (2.19).
//! * [`equivalence`]: the serial ↔ parallel correspondence of section 2.2,
//!   computed from the partial-fraction expansion of the compliance.
//! * [`response`]: exact time stepping of parallel models under
//!   piecewise-linear strain histories, and stress-free recovery.
//! * [`closed_form`]: push–hold–release closed forms (Eqs. 2.20, 2.21, 2.27,
//!   2.28), the stress integral, and the residual strain when the viscous
//!   moduli change at release.
//! * [`dual`]: the dual-moduli viscous element (Eqs. 2.30, 2.31) and the 1D
//!   parallel five-element model with two dual-moduli dashpots (Fig. 2.9b).
//!
//! Units: strain is dimensionless, stress and Young's moduli E in Pa,
//! viscous moduli c in Pa·s, relaxation rates r = E/c in 1/s, time in s.

pub mod closed_form;
pub mod dual;
pub mod elements;
pub mod equivalence;
pub mod generalized;
pub mod law;
pub mod response;

pub use dual::{DualModuliViscous, FiveElement1d, FiveElementParams, Kappa};
pub use elements::{Elastic, Kelvin, Maxwell, Viscous};
pub use generalized::{
    a_coefficients, b_coefficient_table, ParallelType1, ParallelType2, SerialType1, SerialType2,
};
pub use law::ConstitutiveLaw;
pub use response::{ParallelState, StrainHistory};

/// Errors of the 1D rheology module.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RheologyError {
    /// A modulus that must be strictly positive and finite is not.
    #[error("{element}: parameter {name} = {value:e} is invalid; expected a finite value > 0")]
    NonPositive {
        /// Which element or model (e.g. "Kelvin", "FiveElementParams").
        element: &'static str,
        /// Parameter name (e.g. "E", "c", "c3").
        name: String,
        /// The rejected value.
        value: f64,
    },
    /// A dual-moduli viscous element whose loading or unloading modulus is
    /// not positive (Eq. 2.30 needs c − α > 0 and c + α > 0).
    #[error("dual-moduli viscous element {name}: c = {c:e} Pa·s, alpha = {alpha:e} Pa·s is invalid; expected finite values with c - alpha > 0 and c + alpha > 0")]
    DualModuli {
        /// Parameter name of the element (e.g. "c1/alpha1").
        name: String,
        /// Mean viscous modulus c (Pa·s).
        c: f64,
        /// Switching amplitude α (Pa·s).
        alpha: f64,
    },
    /// A scalar input outside its valid range.
    #[error("{what} = {value:e} is invalid; expected {expected}")]
    InvalidInput {
        /// Name of the input (e.g. "t_p (push duration, s)").
        what: String,
        /// The rejected value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// Structurally invalid input (wrong lengths, empty models, ...).
    #[error("{0}")]
    Invalid(String),
    /// The serial ↔ parallel conversion could not produce valid moduli.
    #[error("serial/parallel conversion failed: {0}")]
    Conversion(String),
}

/// Check that `value` is finite and > 0.
pub(crate) fn check_positive(
    element: &'static str,
    name: &str,
    value: f64,
) -> Result<f64, RheologyError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(RheologyError::NonPositive {
            element,
            name: name.to_string(),
            value,
        })
    }
}

/// Check that `value` is finite and ≥ 0.
pub(crate) fn check_nonnegative(what: &str, value: f64) -> Result<f64, RheologyError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(RheologyError::InvalidInput {
            what: what.to_string(),
            value,
            expected: "a finite value >= 0",
        })
    }
}

/// Check that `value` is finite.
pub(crate) fn check_finite(what: &str, value: f64) -> Result<f64, RheologyError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(RheologyError::InvalidInput {
            what: what.to_string(),
            value,
            expected: "a finite value",
        })
    }
}

/// `1 − e^{−x}` computed without cancellation for small x.
#[inline]
pub(crate) fn one_minus_exp_neg(x: f64) -> f64 {
    -(-x).exp_m1()
}
