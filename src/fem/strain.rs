//! Strain measures of the element kinematics (thesis 3.1, 3.2) and the
//! co-rotational option, one code path for triangles (D = 2) and tetrahedra
//! (D = 3).
//!
//! # Formulation
//!
//! In each linear simplex the deformation gradient is constant,
//! `F = I + H`, `H = ∂u/∂X = Σ_a u_a ⊗ ∇N_a` (∇N_a in the reference
//! configuration, Eq. 3.8/3.45). Every measure writes its strain as
//! `E(F)` and its first variation as `δE = sym(Gᵀ δF)` with a "frame"
//! matrix `G`:
//!
//! | measure | strain `E(F)` | `G` | stress conjugate to `E` |
//! |---|---|---|---|
//! | Cauchy (3.1, Eq. 3.9) | `sym(F − I)` | `I` | Cauchy σ |
//! | Green (3.2, Eq. 3.39) | `½(FᵀF − I)` | `F` | 2nd Piola–Kirchhoff S |
//! | co-rotational | `sym(RᵀF) − I` | `R` | rotated (element-frame) σ |
//!
//! where `R` is the rotation of the polar decomposition `F = R U`
//! (for `det F > 0` this makes the co-rotational strain the Biot strain
//! `U − I`). Eq. 3.39 is exactly `½(FᵀF − I)` written out in 2D
//! (`F = I + ∇u`); the thesis's Eqs. 3.46–3.55 (damaged in the converted
//! text) expand its gradient in the nodal displacements, which here is done
//! by the chain rule instead.
//!
//! **Elastic energy (Eqs. 3.40–3.42).** With the Voigt stiffness
//! `D = E_mod D̂` (λ, μ), the element energy is
//! `U_e = V_e · ½ Eᵀ D E = V_e (½λ (tr E)² + μ E:E)`; Eq. 3.42 is this with
//! the Green strain in 2D (`2E_xx² + 2E_yy² + (2E_xy)²` = `2 E:E`).
//!
//! **Nodal forces.** With a Voigt stress `σ` conjugate to `E`, the force the
//! element exerts on node `a` is
//!
//! `f_a = −V_e G σ ∇N_a`,
//!
//! i.e. `−V_e σ ∇N_a` (Cauchy, Eq. 3.25's `−Bᵀσ`), `−V_e F S ∇N_a`
//! (Green: the first Piola–Kirchhoff stress `P = F S`) and
//! `−V_e R σ ∇N_a` (co-rotational, `R` held constant). For the Cauchy and
//! Green measures and an elastic stress `σ = D E(F)` this is exactly
//! `−∂U_e/∂u_a`. For the co-rotational measure it is also exact for an
//! isotropic `D` (then `σ` is a polynomial in `U`, `Uσ` is symmetric and
//! the terms from `δR` cancel), which the tests check by finite differences.
//!
//! **Rheology (Eqs. 3.56, 3.58, 3.59).** The five-element model acts on the
//! chosen strain: each Maxwell branch obeys `σ̇_i + σ_i/τ_i = E_i D̂ Ė`
//! (τ_i = (κα_i + c_i)/E_i), the dashpot gives `σ_3 = c3 D̂ Ė`, and
//! `σ = σ_1 + σ_2 + σ_3` enters the force above. For Green this is the
//! thesis's replacement of Eq. 3.25 by Green-strain quantities (Eq. 3.56)
//! with `S` as the branch stresses; for the co-rotational measure the
//! branch stresses live in each element's rotated frame.
//!
//! **Rigid motions.** For `F = Q` (a rotation) the Green and co-rotational
//! strains are exactly zero, so a stress-free object feels no force under any
//! rigid motion, however large the rotation; the Cauchy strain
//! `sym(Q − I) = (cos θ − 1) I` (2D) is not, which is the expansion artefact
//! of thesis Fig. 3.6.
//!
//! **Small strain.** `E_Green = ε + ½HᵀH` and
//! `E_corot = ε + O(|H|²)`, so both reduce to the Cauchy model to first
//! order.
//!
//! **Tangent.** `∂f_a/∂u_b` (with the opposite sign, as a stiffness) is
//! `V_e [k B_aᵀ D̂ B_b + (∇N_a · S ∇N_b) I]`, where `k` is the effective
//! modulus multiplying `D̂ δE` in the stress update and the second
//! (geometric) term is present for Green only. For the co-rotational
//! measure, `R` is held fixed, giving the rotated constant stiffness
//! `R K̂_e Rᵀ` (blockwise). `B_a` maps `δu_a` to the Voigt `δE`:
//! row `(K, K)` is `G_{mK} ∂_K N_a`, row `(K, L)` (engineering shear) is
//! `G_{mK} ∂_L N_a + G_{mL} ∂_K N_a`.

#![allow(clippy::needless_range_loop)]

use super::voigt::strain_to_voigt;
use crate::mesh::inverse;
use nalgebra::{Matrix3, SMatrix};
use serde::{Deserialize, Serialize};

/// Strain measure of the element kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StrainMeasure {
    /// Linear Cauchy strain ε = sym(∇u) (thesis 3.1, Eq. 3.9) (default).
    /// Linear: constant stiffness, one linear solve per implicit step.
    #[default]
    Cauchy,
    /// Nonlinear Green strain E = ½(FᵀF − I) (thesis 3.2, Eq. 3.39); the
    /// branch stresses are 2nd Piola–Kirchhoff stresses.
    Green,
    /// Co-rotational: E = sym(RᵀF) − I with R the polar rotation of F,
    /// stresses in each element's rotated frame, constant stiffness rotated
    /// by R (not in the thesis).
    Corotational,
}

impl StrainMeasure {
    /// True for the linear Cauchy measure.
    pub fn is_linear(self) -> bool {
        self == StrainMeasure::Cauchy
    }

    /// Name as written in trial files: "cauchy", "green", "corotational".
    pub fn name(self) -> &'static str {
        match self {
            StrainMeasure::Cauchy => "cauchy",
            StrainMeasure::Green => "green",
            StrainMeasure::Corotational => "corotational",
        }
    }
}

/// Rotation `R` of the polar decomposition `F = R U` of a 2×2 or 3×3 matrix.
///
/// 2D: `R(θ)` with `θ = atan2(F₁₀ − F₀₁, F₀₀ + F₁₁)`, the rotation that
/// maximizes `tr(RᵀF)` (the polar rotation whenever `det F > 0`, and still a
/// proper rotation otherwise). 3D: Higham's scaled Newton iteration
/// `X ← ½(γX + γ⁻¹X⁻ᵀ)` (quadratic convergence, a few iterations for
/// moderate strains) when `det F > 0`; otherwise, or if it fails to
/// converge, the closest proper rotation `U diag(1, 1, det(UVᵀ)) Vᵀ` from an
/// SVD. Always returns a proper rotation (for finite `F`).
pub fn polar_rotation<const D: usize>(f: &SMatrix<f64, D, D>) -> SMatrix<f64, D, D> {
    if D == 2 {
        let th = (f[(1, 0)] - f[(0, 1)]).atan2(f[(0, 0)] + f[(1, 1)]);
        let (s, c) = th.sin_cos();
        let mut r = SMatrix::<f64, D, D>::zeros();
        r[(0, 0)] = c;
        r[(0, 1)] = -s;
        r[(1, 0)] = s;
        r[(1, 1)] = c;
        return r;
    }
    if crate::mesh::det(f) > 0.0 {
        let mut x = *f;
        for _ in 0..30 {
            let Some(xi) = inverse(&x) else { break };
            let nx = x.norm();
            let ni = xi.norm();
            let g = if nx > 0.0 { (ni / nx).sqrt() } else { 1.0 };
            let next = (x * g + xi.transpose() / g) * 0.5;
            let diff = (next - x).norm();
            x = next;
            if diff <= 1e-14 * x.norm() {
                return x;
            }
        }
    }
    // SVD fallback (3D)
    let m = Matrix3::<f64>::from_fn(|i, j| f[(i, j)]);
    let svd = m.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return SMatrix::<f64, D, D>::identity();
    };
    let mut u = u;
    if (u * vt).determinant() < 0.0 {
        // flip the direction of the smallest singular value
        let k = (0..3)
            .min_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]))
            .unwrap_or(2);
        for i in 0..3 {
            u[(i, k)] = -u[(i, k)];
        }
    }
    let r = u * vt;
    SMatrix::<f64, D, D>::from_fn(|i, j| r[(i, j)])
}

/// Strain tensor (as a matrix whose symmetric part is the strain) and the
/// frame `G` of a deformation gradient `F`, for a strain measure (see the
/// module table). The Voigt strain is `strain_to_voigt` of the first.
pub fn strain_and_frame<const D: usize>(
    measure: StrainMeasure,
    f: &SMatrix<f64, D, D>,
) -> (SMatrix<f64, D, D>, SMatrix<f64, D, D>) {
    let id = SMatrix::<f64, D, D>::identity();
    match measure {
        StrainMeasure::Cauchy => (f - id, id),
        StrainMeasure::Green => ((f.transpose() * f - id) * 0.5, *f),
        StrainMeasure::Corotational => {
            let r = polar_rotation(f);
            (r.transpose() * f - id, r)
        }
    }
}

/// Kinematics of one element for one strain measure.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics<const D: usize> {
    /// Deformation gradient F = I + ∂u/∂X.
    pub f: SMatrix<f64, D, D>,
    /// Frame G (I, F or R): δE = sym(Gᵀ δF), force on node a = −V_e G σ ∇N_a.
    pub g: SMatrix<f64, D, D>,
    /// Voigt strain E (engineering shear), first `voigt_len(D)` entries used.
    pub strain: [f64; 6],
}

impl<const D: usize> Kinematics<D> {
    /// Kinematics of the deformation gradient `f`.
    pub fn of(measure: StrainMeasure, f: SMatrix<f64, D, D>) -> Self {
        let (e, g) = strain_and_frame(measure, &f);
        let mut strain = [0.0; 6];
        strain_to_voigt(&e, &mut strain);
        Self { f, g, strain }
    }
}
