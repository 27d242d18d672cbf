//! The four basic elements of thesis Eq. 2.1 (Fig. 2.1).
//!
//! | element | law (Eq. 2.1) | transfer σ(s)/ε(s) |
//! |---|---|---|
//! | elastic | σ = E ε | E |
//! | viscous | σ = c ε̇ | c s |
//! | Maxwell | σ̇ + (E/c) σ = E ε̇ | E s / (s + E/c) |
//! | Kelvin | σ = E ε + c ε̇ | E + c s |
//!
//! Every constructor rejects moduli that are not finite and strictly positive.

use super::law::ConstitutiveLaw;
use super::{check_positive, one_minus_exp_neg, RheologyError};
use serde::Serialize;

/// Ideal elastic element (spring), σ = E ε (Eq. 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Elastic {
    e: f64,
}

impl Elastic {
    /// Spring with Young's modulus `e` (Pa, finite, > 0).
    pub fn new(e: f64) -> Result<Self, RheologyError> {
        Ok(Self {
            e: check_positive("Elastic", "E", e)?,
        })
    }
    /// Young's modulus E (Pa).
    pub fn e(&self) -> f64 {
        self.e
    }
    /// Constitutive law σ = E ε: stress `[1]`, strain `[E]`.
    pub fn law(&self) -> ConstitutiveLaw {
        ConstitutiveLaw {
            stress: vec![1.0],
            strain: vec![self.e],
        }
    }
}

/// Ideal viscous element (dashpot), σ = c ε̇ (Eq. 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Viscous {
    c: f64,
}

impl Viscous {
    /// Dashpot with viscous modulus `c` (Pa·s, finite, > 0).
    pub fn new(c: f64) -> Result<Self, RheologyError> {
        Ok(Self {
            c: check_positive("Viscous", "c", c)?,
        })
    }
    /// Viscous modulus c (Pa·s).
    pub fn c(&self) -> f64 {
        self.c
    }
    /// Constitutive law σ = c ε̇: stress `[1]`, strain `[0, c]`.
    pub fn law(&self) -> ConstitutiveLaw {
        ConstitutiveLaw {
            stress: vec![1.0],
            strain: vec![0.0, self.c],
        }
    }
}

/// Maxwell element: spring E and dashpot c in series,
/// σ̇ + (E/c) σ = E ε̇ (Eq. 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Maxwell {
    e: f64,
    c: f64,
}

impl Maxwell {
    /// Maxwell element with Young's modulus `e` (Pa) and viscous modulus `c`
    /// (Pa·s), both finite and > 0.
    pub fn new(e: f64, c: f64) -> Result<Self, RheologyError> {
        Ok(Self {
            e: check_positive("Maxwell", "E", e)?,
            c: check_positive("Maxwell", "c", c)?,
        })
    }
    /// Young's modulus E (Pa).
    pub fn e(&self) -> f64 {
        self.e
    }
    /// Viscous modulus c (Pa·s).
    pub fn c(&self) -> f64 {
        self.c
    }
    /// Relaxation rate r = E/c (1/s); the relaxation time is τ = 1/r.
    pub fn rate(&self) -> f64 {
        self.e / self.c
    }
    /// Constitutive law σ̇ + (E/c) σ = E ε̇: stress `[E/c, 1]`, strain `[0, E]`.
    pub fn law(&self) -> ConstitutiveLaw {
        ConstitutiveLaw {
            stress: vec![self.rate(), 1.0],
            strain: vec![0.0, self.e],
        }
    }
    /// Exact update of the element stress over a step of length `h` (s) at
    /// constant strain rate `strain_rate` (1/s):
    /// σ(t+h) = e^{−h/τ} σ(t) + E τ (1 − e^{−h/τ}) ε̇ with τ = c/E (E τ = c).
    pub fn step(&self, sigma: f64, strain_rate: f64, h: f64) -> f64 {
        maxwell_step(self.e, self.c, sigma, strain_rate, h)
    }
}

/// Exact Maxwell update for a branch (E, c), see [`Maxwell::step`].
#[inline]
pub(crate) fn maxwell_step(e: f64, c: f64, sigma: f64, strain_rate: f64, h: f64) -> f64 {
    let x = h * e / c;
    (-x).exp() * sigma + c * one_minus_exp_neg(x) * strain_rate
}

/// Kelvin (Kelvin–Voigt) element: spring E and dashpot c in parallel,
/// σ = E ε + c ε̇ (Eq. 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Kelvin {
    e: f64,
    c: f64,
}

impl Kelvin {
    /// Kelvin element with Young's modulus `e` (Pa) and viscous modulus `c`
    /// (Pa·s), both finite and > 0.
    pub fn new(e: f64, c: f64) -> Result<Self, RheologyError> {
        Ok(Self {
            e: check_positive("Kelvin", "E", e)?,
            c: check_positive("Kelvin", "c", c)?,
        })
    }
    /// Young's modulus E (Pa).
    pub fn e(&self) -> f64 {
        self.e
    }
    /// Viscous modulus c (Pa·s).
    pub fn c(&self) -> f64 {
        self.c
    }
    /// Retardation rate r = E/c (1/s) of Eq. 2.4.
    pub fn rate(&self) -> f64 {
        self.e / self.c
    }
    /// Constitutive law σ = E ε + c ε̇: stress `[1]`, strain `[E, c]`.
    pub fn law(&self) -> ConstitutiveLaw {
        ConstitutiveLaw {
            stress: vec![1.0],
            strain: vec![self.e, self.c],
        }
    }
}
