//! Isotropic elasticity matrices in Voigt form, normalized to E = 1.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// How the 2D model treats the out-of-plane direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlaneMode {
    /// Plane strain, the thesis's choice (Eq. 3.3) (default).
    #[default]
    Strain,
    /// Plane stress (λ* = 2λμ/(λ + 2μ)).
    Stress,
}

/// Normalized Lamé constants (λ̂, μ̂) such that (λ, μ) = E (λ̂, μ̂):
/// λ̂ = γ/((1+γ)(1−2γ)), μ̂ = 1/(2(1+γ)) (Eq. 3.3, and M_γ of Eq. 5.2);
/// for 2D plane stress λ̂* = 2λ̂μ̂/(λ̂ + 2μ̂) = γ/(1 − γ²).
pub fn normalized_lame(gamma: f64, dim: usize, plane: PlaneMode) -> (f64, f64) {
    let lam = gamma / ((1.0 + gamma) * (1.0 - 2.0 * gamma));
    let mu = 1.0 / (2.0 * (1.0 + gamma));
    if dim == 2 && plane == PlaneMode::Stress {
        (2.0 * lam * mu / (lam + 2.0 * mu), mu)
    } else {
        (lam, mu)
    }
}

/// The Voigt matrix D̂ = λ̂ I_λ + μ̂ I_μ (Eq. 3.2, 3.4 in 2D; the D of Eq. 3.29
/// in 3D) for engineering shear strains: 3×3 in 2D (xx, yy, xy), 6×6 in 3D
/// (xx, yy, zz, yz, zx, xy).
pub fn normalized_elasticity(gamma: f64, dim: usize, plane: PlaneMode) -> DMatrix<f64> {
    let (lam, mu) = normalized_lame(gamma, dim, plane);
    let nv = if dim == 2 { 3 } else { 6 };
    let mut d = DMatrix::zeros(nv, nv);
    for i in 0..dim {
        for j in 0..dim {
            d[(i, j)] = lam;
        }
        d[(i, i)] += 2.0 * mu;
    }
    for k in dim..nv {
        d[(k, k)] = mu;
    }
    d
}
