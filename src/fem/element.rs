//! Per-element data and kinematics of linear simplices (one code path for
//! triangles and tetrahedra).

#![allow(clippy::needless_range_loop)]

use super::strain::{Kinematics, StrainMeasure};
use super::voigt::{strain_to_voigt, stress_from_voigt, voigt_len};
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

    /// Deformation gradient F = I + H (constant in a linear simplex).
    #[inline]
    pub fn deformation_gradient(&self, u: &[f64]) -> SMatrix<f64, D, D> {
        self.displacement_gradient(u) + SMatrix::<f64, D, D>::identity()
    }

    /// Strain, frame and deformation gradient for `measure` at displacement
    /// `u` (see [`super::strain`]).
    #[inline]
    pub fn kinematics(&self, measure: StrainMeasure, u: &[f64]) -> Kinematics<D> {
        Kinematics::of(measure, self.deformation_gradient(u))
    }

    /// Adds `scale · V_e G σ ∇N_a` to node a of `f` for every node: the
    /// gradient `V_e Bᵀσ` of the element energy for the frame `G` of a
    /// strain measure (`G = I` gives [`Self::add_bt_sigma`]).
    #[inline]
    pub fn add_g_sigma(&self, g: &SMatrix<f64, D, D>, sigma: &[f64], scale: f64, f: &mut [f64]) {
        let s = g * stress_from_voigt::<D>(sigma);
        let w = scale * self.weight;
        for a in 0..=D {
            let n = self.nodes[a];
            let v = s * self.grads[a];
            for i in 0..D {
                f[n * D + i] += w * v[i];
            }
        }
    }

    /// Voigt strain rate Ė = sym(Gᵀ Ḟ) of the nodal velocities `v` for the
    /// frame `G` (exact for Cauchy and Green; `R` held fixed for the
    /// co-rotational measure).
    #[inline]
    pub fn strain_rate(&self, g: &SMatrix<f64, D, D>, v: &[f64], out: &mut [f64]) {
        let fdot = self.displacement_gradient(v);
        strain_to_voigt(&(g.transpose() * fdot), out);
    }

    /// Adds the element tangent stiffness
    /// `V_e [k B_aᵀ D̂ B_b + (∇N_a·S∇N_b) I]` for all node pairs, with
    /// `B_a` built from the frame `G` (strain module docs), `D̂` isotropic with
    /// normalized Lamé constants (λ̂, μ̂), effective modulus `k` (Pa) and, if
    /// given, the Voigt stress `S` of the geometric term (Green only).
    /// With `G = I` and no geometric term this is
    /// [`Self::add_stiffness`]`(λ̂, μ̂, k, …)`.
    ///
    /// Entry (a,m; b,n) of the material part, with `q_a = G ∇N_a`:
    /// `λ̂ q_a[m] q_b[n] + μ̂ [(GGᵀ)_mn ∇N_a·∇N_b + q_b[m] q_a[n]]`.
    #[allow(clippy::too_many_arguments)]
    pub fn add_tangent(
        &self,
        g: &SMatrix<f64, D, D>,
        lam: f64,
        mu: f64,
        k: f64,
        geometric: Option<&[f64]>,
        mut push: impl FnMut(usize, usize, f64),
    ) {
        let w = self.weight;
        let ggt = g * g.transpose();
        let s = geometric.map(stress_from_voigt::<D>);
        let mut q = [SVector::<f64, D>::zeros(); 4];
        for a in 0..=D {
            q[a] = g * self.grads[a];
        }
        for a in 0..=D {
            for b in 0..=D {
                let ga = &self.grads[a];
                let gb = &self.grads[b];
                let dot = ga.dot(gb);
                let geo = s.as_ref().map(|s| ga.dot(&(s * gb))).unwrap_or(0.0);
                for i in 0..D {
                    for j in 0..D {
                        let mut v = k
                            * (lam * q[a][i] * q[b][j]
                                + mu * (ggt[(i, j)] * dot + q[b][i] * q[a][j]));
                        if i == j {
                            v += geo;
                        }
                        push(self.nodes[a] * D + i, self.nodes[b] * D + j, w * v);
                    }
                }
            }
        }
    }

    /// Elastic energy `U_e = V_e E_mod (½λ̂ (tr E)² + μ̂ E:E)` (Eqs. 3.40–3.42
    /// for any strain measure) at displacement `u` (J).
    pub fn elastic_energy(
        &self,
        measure: StrainMeasure,
        u: &[f64],
        modulus: f64,
        lam: f64,
        mu: f64,
    ) -> f64 {
        let kin = self.kinematics(measure, u);
        let nv = voigt_len(D);
        let e = &kin.strain[..nv];
        let tr: f64 = e[..D].iter().sum();
        // E:E with engineering shears γ = 2E_ij: Σ E_ii² + ½ Σ γ²
        let ee: f64 = e[..D].iter().map(|x| x * x).sum::<f64>()
            + 0.5 * e[D..].iter().map(|x| x * x).sum::<f64>();
        self.weight * modulus * (0.5 * lam * tr * tr + mu * ee)
    }

    /// Elastic stress `σ = E_mod D̂ E(u)` (Voigt) of the element for a
    /// strain measure, and its frame `G`.
    pub fn elastic_stress(
        &self,
        measure: StrainMeasure,
        u: &[f64],
        modulus: f64,
        lam: f64,
        mu: f64,
    ) -> ([f64; 6], SMatrix<f64, D, D>) {
        let kin = self.kinematics(measure, u);
        let nv = voigt_len(D);
        let e = &kin.strain;
        let tr: f64 = e[..D].iter().sum();
        let mut s = [0.0; 6];
        for k in 0..D {
            s[k] = modulus * (lam * tr + 2.0 * mu * e[k]);
        }
        for k in D..nv {
            s[k] = modulus * mu * e[k];
        }
        (s, kin.g)
    }
}
