//! Per-element data and kinematics of linear simplices (one code path for
//! triangles and tetrahedra).

use super::voigt::{strain_to_voigt, stress_from_voigt};
use nalgebra::{SMatrix, SVector};

/// Precomputed reference data of one simplex.
#[derive(Debug, Clone, Copy)]
pub struct ElementData<const D: usize> {
    /// Node ids (first `D + 1` used).
    pub nodes: [usize; 4],
    /// Shape-function gradients ∇N_a in the reference configuration (1/m).
    pub grads: [SVector<f64, D>; 4],
    /// Integration weight V_e: h·A_e in 2D (thickness × area), volume in 3D (m³).
    pub weight: f64,
    /// Region (material) id.
    pub region: usize,
}

impl<const D: usize> ElementData<D> {
    /// Displacement gradient H = ∂u/∂X = Σ_a u_a ⊗ ∇N_a.
    #[inline]
    pub fn displacement_gradient(&self, u: &[f64]) -> SMatrix<f64, D, D> {
        let mut h = SMatrix::<f64, D, D>::zeros();
        for a in 0..=D {
            let n = self.nodes[a];
            let g = &self.grads[a];
            for i in 0..D {
                let ui = u[n * D + i];
                for j in 0..D {
                    h[(i, j)] += ui * g[j];
                }
            }
        }
        h
    }

    /// Linear (Cauchy) strain in Voigt form, ε = sym(H) (Eq. 3.9).
    #[inline]
    pub fn cauchy_strain(&self, u: &[f64], out: &mut [f64]) {
        let h = self.displacement_gradient(u);
        strain_to_voigt(&h, out);
    }

    /// Adds `scale · V_e Bᵀ σ` to the global vector `f`, where `σ` is a Voigt
    /// stress: node a receives `scale · V_e σ ∇N_a` (the gradient of the
    /// element energy with respect to the nodal displacements).
    #[inline]
    pub fn add_bt_sigma(&self, sigma: &[f64], scale: f64, f: &mut [f64]) {
        let s = stress_from_voigt::<D>(sigma);
        let w = scale * self.weight;
        for a in 0..=D {
            let n = self.nodes[a];
            let v = s * self.grads[a];
            for i in 0..D {
                f[n * D + i] += w * v[i];
            }
        }
    }

    /// Adds `scale · V_e · [λ̂ ∂_iN_a ∂_jN_b + μ̂ (∂_jN_a ∂_iN_b + δ_ij ∇N_a·∇N_b)]`
    /// for all node pairs: the element matrix `scale · V_e Bᵀ D̂ B` of an
    /// isotropic material with normalized Lamé constants (λ̂, μ̂), i.e.
    /// `scale · (λ̂ J_λ^e + μ̂ J_μ^e)` (Eqs. 3.11–3.14, 3.30).
    pub fn add_stiffness(
        &self,
        lam: f64,
        mu: f64,
        scale: f64,
        mut push: impl FnMut(usize, usize, f64),
    ) {
        let w = scale * self.weight;
        for a in 0..=D {
            for b in 0..=D {
                let ga = &self.grads[a];
                let gb = &self.grads[b];
                let dot = ga.dot(gb);
                for i in 0..D {
                    for j in 0..D {
                        let mut k = lam * ga[i] * gb[j] + mu * ga[j] * gb[i];
                        if i == j {
                            k += mu * dot;
                        }
                        if k != 0.0 {
                            push(self.nodes[a] * D + i, self.nodes[b] * D + j, w * k);
                        }
                    }
                }
            }
        }
    }
}
