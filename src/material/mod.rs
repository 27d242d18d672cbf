//! Constitutive parameters of the parallel five-element model with
//! dual-moduli viscous elements (thesis Fig. 2.9b, Eqs. 3.24–3.26, 3.58–3.59),
//! kept apart from any state.

pub mod elasticity;
pub mod presets;

pub use elasticity::{normalized_elasticity, PlaneMode};
pub use presets::{MaterialPresets, PresetError};

use serde::{Deserialize, Serialize};

/// Dual-moduli switch κ (Eq. 2.31): `Loading` (+1) while the criterion holds
/// (in contact / operating), `Unloading` (−1) after.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Kappa {
    Loading,
    Unloading,
}

impl Kappa {
    /// +1 or −1.
    pub fn sign(self) -> f64 {
        match self {
            Kappa::Loading => 1.0,
            Kappa::Unloading => -1.0,
        }
    }
}

/// Invalid material parameter.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
#[error("material field '{field}' = {value}: {expected}")]
pub struct MaterialError {
    pub field: &'static str,
    pub value: f64,
    pub expected: &'static str,
}

/// Parameters of the parallel five-element model: two Maxwell branches
/// (E1, c1 ± α1) and (E2, c2 ± α2) and a dashpot c3, all in parallel, with
/// Poisson's ratio γ shared by every element (Eq. 3.26).
///
/// In 1D: σ̇_i + E_i/(κα_i + c_i) σ_i = E_i ε̇ (i = 1, 2, Eq. 3.58),
/// σ_3 = c3 ε̇, σ = σ_1 + σ_2 + σ_3. In 2D/3D every modulus X becomes the
/// Lamé pair (λ, μ) = X (γ/((1+γ)(1−2γ)), 1/(2(1+γ))) (Eqs. 3.3, 3.26).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct FiveElement {
    /// Poisson's ratio γ (-), range (−1, 0.5) exclusive; no default.
    pub gamma: f64,
    /// Young's modulus of Maxwell branch 1, E1 (Pa), > 0.
    pub E1: f64,
    /// Young's modulus of Maxwell branch 2, E2 (Pa), > 0.
    pub E2: f64,
    /// Viscous modulus c of branch 1 (Pa·s), > 0; c_load = c1 + α1.
    pub c1: f64,
    /// Viscous modulus c of branch 2 (Pa·s), > 0; c_load = c2 + α2.
    pub c2: f64,
    /// Viscous modulus of the parallel dashpot, c3 (Pa·s), ≥ 0 (thesis: 100).
    pub c3: f64,
    /// Dual-moduli offset α1 (Pa·s), |α1| < c1; 0 = single modulus.
    #[serde(default)]
    pub alpha1: f64,
    /// Dual-moduli offset α2 (Pa·s), |α2| < c2; 0 = single modulus.
    #[serde(default)]
    pub alpha2: f64,
}

impl FiveElement {
    /// A single-moduli parameter set (α1 = α2 = 0).
    #[allow(non_snake_case)]
    pub fn single(gamma: f64, E1: f64, E2: f64, c1: f64, c2: f64, c3: f64) -> Self {
        Self {
            gamma,
            E1,
            E2,
            c1,
            c2,
            c3,
            alpha1: 0.0,
            alpha2: 0.0,
        }
    }

    /// Checks every parameter's range; the error names the field.
    pub fn validate(&self) -> Result<(), MaterialError> {
        let check = |field: &'static str, value: f64, ok: bool, expected: &'static str| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(MaterialError {
                    field,
                    value,
                    expected,
                })
            }
        };
        check(
            "gamma",
            self.gamma,
            self.gamma > -1.0 && self.gamma < 0.5,
            "Poisson's ratio must lie in (-1, 0.5)",
        )?;
        check(
            "E1",
            self.E1,
            self.E1 > 0.0,
            "Young's modulus must be > 0 Pa",
        )?;
        check(
            "E2",
            self.E2,
            self.E2 > 0.0,
            "Young's modulus must be > 0 Pa",
        )?;
        check(
            "c1",
            self.c1,
            self.c1 > 0.0,
            "viscous modulus must be > 0 Pa s",
        )?;
        check(
            "c2",
            self.c2,
            self.c2 > 0.0,
            "viscous modulus must be > 0 Pa s",
        )?;
        check(
            "c3",
            self.c3,
            self.c3 >= 0.0,
            "viscous modulus must be >= 0 Pa s",
        )?;
        check(
            "alpha1",
            self.alpha1,
            self.alpha1.abs() < self.c1,
            "dual-moduli offset must satisfy |alpha1| < c1 (c1 - alpha1 > 0 and c1 + alpha1 > 0)",
        )?;
        check(
            "alpha2",
            self.alpha2,
            self.alpha2.abs() < self.c2,
            "dual-moduli offset must satisfy |alpha2| < c2 (c2 - alpha2 > 0 and c2 + alpha2 > 0)",
        )?;
        Ok(())
    }

    /// Young's moduli of the two Maxwell branches.
    pub fn branch_moduli(&self) -> [f64; 2] {
        [self.E1, self.E2]
    }

    /// Effective branch viscosities κα_i + c_i (Eq. 2.30) for the given κ.
    pub fn branch_viscosities(&self, kappa: Kappa) -> [f64; 2] {
        let k = kappa.sign();
        [self.c1 + k * self.alpha1, self.c2 + k * self.alpha2]
    }

    /// Σc = c1 + c2 + c3 for the given κ (Eq. 2.27, 5.2).
    pub fn sum_c(&self, kappa: Kappa) -> f64 {
        let [a, b] = self.branch_viscosities(kappa);
        a + b + self.c3
    }

    /// True if α1 or α2 is non-zero.
    pub fn is_dual(&self) -> bool {
        self.alpha1 != 0.0 || self.alpha2 != 0.0
    }

    /// The single-moduli model that behaves as this one while loading
    /// (c_i ← c_i + α_i, α = 0).
    pub fn loading_equivalent(&self) -> Self {
        let [c1, c2] = self.branch_viscosities(Kappa::Loading);
        Self::single(self.gamma, self.E1, self.E2, c1, c2, self.c3)
    }
}
