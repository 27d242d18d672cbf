//! The assembled finite-element model: geometry, materials, mass.

#![allow(clippy::needless_range_loop)]

use super::element::ElementData;
use super::voigt::voigt_len;
use crate::linalg::{Csr, Triplets};
use crate::material::elasticity::normalized_lame;
use crate::material::{FiveElement, MaterialError, PlaneMode};
use crate::mesh::{simplex_gradients, Mesh, MeshError};
use nalgebra::{DMatrix, SVector};
use serde::{Deserialize, Serialize};

pub use super::strain::StrainMeasure;

/// Mass matrix discretization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MassLumping {
    /// Diagonal: each element's mass split equally over its nodes (default).
    #[default]
    Lumped,
    /// Consistent: M_ab = ρV/((D+1)(D+2)) (1 + δ_ab) per element.
    Consistent,
}

/// Options of the FE model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelOptions {
    /// Object thickness h (m) of a 2D model, > 0; ignored in 3D. Default 0.01.
    pub thickness: f64,
    /// Plane strain (default, Eq. 3.3) or plane stress for 2D.
    pub plane: PlaneMode,
    /// Strain measure: "cauchy" (default), "green" or "corotational"
    /// (see [`super::strain`]).
    pub strain: StrainMeasure,
    /// Mass matrix (default lumped).
    pub mass: MassLumping,
    /// Gravitational acceleration (m/s²) along −y (2D) or −z (3D), ≥ 0;
    /// 0 = gravity off (default, as in the protocol trials).
    pub gravity: f64,
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self {
            thickness: 0.01,
            plane: PlaneMode::Strain,
            strain: StrainMeasure::Cauchy,
            mass: MassLumping::Lumped,
            gravity: 0.0,
        }
    }
}

impl ModelOptions {
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(self.thickness > 0.0 && self.thickness.is_finite()) {
            return Err(ModelError::Option {
                field: "thickness",
                message: format!("must be > 0 m, got {}", self.thickness),
            });
        }
        if !(self.gravity >= 0.0 && self.gravity.is_finite()) {
            return Err(ModelError::Option {
                field: "gravity",
                message: format!("must be >= 0 m/s^2, got {}", self.gravity),
            });
        }
        Ok(())
    }
}

/// Errors building a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("mesh: {0}")]
    Mesh(#[from] MeshError),
    #[error("material of region {region}: {source}")]
    Material {
        region: usize,
        #[source]
        source: MaterialError,
    },
    #[error("region {region} is used by the mesh but no material was given ({n} given)")]
    MissingMaterial { region: usize, n: usize },
    #[error("density of region {region} must be > 0 kg/m^3, got {value}")]
    Density { region: usize, value: f64 },
    #[error("model option '{field}' {message}")]
    Option {
        field: &'static str,
        message: String,
    },
}

/// A rheological FE object: mesh, per-region five-element materials and
/// densities, element data and mass.
#[derive(Debug, Clone)]
pub struct FeModel<const D: usize> {
    pub mesh: Mesh<D>,
    pub options: ModelOptions,
    /// Material per region.
    pub materials: Vec<FiveElement>,
    /// Density per region (kg/m³).
    pub densities: Vec<f64>,
    pub elements: Vec<ElementData<D>>,
    /// Lumped (diagonal) nodal masses per dof (kg); the row sums of the
    /// consistent matrix when that is chosen.
    pub mass_diag: Vec<f64>,
    /// Consistent mass matrix, if chosen.
    pub mass_consistent: Option<Csr>,
    /// Normalized Lamé constants (λ̂, μ̂) per region.
    pub lame: Vec<(f64, f64)>,
    /// Normalized Voigt elasticity D̂ per region, row-major NV × NV.
    pub dhat_flat: Vec<Vec<f64>>,
}

impl<const D: usize> FeModel<D> {
    /// Number of Voigt components per element stress.
    pub const NV: usize = voigt_len(D);

    /// Builds the model; `materials[r]` and `densities[r]` belong to region `r`.
    pub fn new(
        mesh: Mesh<D>,
        materials: Vec<FiveElement>,
        densities: Vec<f64>,
        options: ModelOptions,
    ) -> Result<Self, ModelError> {
        options.validate()?;
        mesh.validate()?;
        for (region, m) in materials.iter().enumerate() {
            m.validate()
                .map_err(|source| ModelError::Material { region, source })?;
        }
        for (region, &rho) in densities.iter().enumerate() {
            if !(rho > 0.0 && rho.is_finite()) {
                return Err(ModelError::Density { region, value: rho });
            }
        }
        let thickness = if D == 2 { options.thickness } else { 1.0 };
        let mut elements = Vec::with_capacity(mesh.n_elements());
        for e in 0..mesh.n_elements() {
            let region = mesh.regions[e];
            if region >= materials.len() || region >= densities.len() {
                return Err(ModelError::MissingMaterial {
                    region,
                    n: materials.len().min(densities.len()),
                });
            }
            let x = mesh.element_positions(e);
            let g = simplex_gradients(&x).ok_or(MeshError::Degenerate {
                element: e,
                measure_name: if D == 2 { "area" } else { "volume" },
                measure: 0.0,
                tolerance: 0.0,
            })?;
            let mut nodes = [0usize; 4];
            nodes[..=D].copy_from_slice(mesh.element(e));
            elements.push(ElementData {
                nodes,
                grads: g.grads,
                weight: thickness * g.measure,
                region,
            });
        }
        let n = mesh.n_nodes() * D;
        let mut mass_diag = vec![0.0; n];
        let mut consistent = Triplets::new(n, n);
        for el in &elements {
            let m = densities[el.region] * el.weight;
            for a in 0..=D {
                for i in 0..D {
                    mass_diag[el.nodes[a] * D + i] += m / (D + 1) as f64;
                }
            }
            if options.mass == MassLumping::Consistent {
                let base = m / ((D + 1) * (D + 2)) as f64;
                for a in 0..=D {
                    for b in 0..=D {
                        let v = if a == b { 2.0 * base } else { base };
                        for i in 0..D {
                            consistent.push(el.nodes[a] * D + i, el.nodes[b] * D + i, v);
                        }
                    }
                }
            }
        }
        let lame = materials
            .iter()
            .map(|m| normalized_lame(m.gamma, D, options.plane))
            .collect();
        let dhat_flat = materials
            .iter()
            .map(|m| {
                let d = crate::material::normalized_elasticity(m.gamma, D, options.plane);
                let nv = d.nrows();
                (0..nv * nv).map(|k| d[(k / nv, k % nv)]).collect()
            })
            .collect();
        Ok(Self {
            dhat_flat,
            mesh,
            options,
            materials,
            densities,
            elements,
            mass_diag,
            mass_consistent: (options.mass == MassLumping::Consistent).then(|| consistent.to_csr()),
            lame,
        })
    }

    pub fn n_dofs(&self) -> usize {
        self.mesh.n_nodes() * D
    }

    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }

    /// Total mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.mass_diag.iter().sum::<f64>() / D as f64
    }

    /// Adds `scale · M` to a triplet list (diagonal or consistent).
    pub fn push_mass(&self, t: &mut Triplets, scale: f64) {
        match &self.mass_consistent {
            Some(m) => m.push_into(t, 0, 0, scale),
            None => {
                for (i, &m) in self.mass_diag.iter().enumerate() {
                    t.push(i, i, scale * m);
                }
            }
        }
    }

    /// `out = D̂ x` for the Voigt vector `x` (engineering shears) of region
    /// `r`, with D̂ = λ̂ I_λ + μ̂ I_μ (Eqs. 3.2, 3.4; the D of Eq. 3.29 in
    /// 3D): λ̂ tr(x) + 2μ̂ x_k on the normal components, μ̂ x_k on the shear
    /// ones. Equal to the product with [`Self::dhat_flat`] up to rounding, in
    /// a third of the work in 3D.
    #[inline]
    pub fn dhat_mul(&self, r: usize, x: &[f64], out: &mut [f64]) {
        let (lam, mu) = self.lame[r];
        let tr: f64 = x[..D].iter().sum();
        for k in 0..D {
            out[k] = lam * tr + 2.0 * mu * x[k];
        }
        for k in D..Self::NV {
            out[k] = mu * x[k];
        }
    }

    /// `y += scale · M x`.
    pub fn mass_mul_add(&self, scale: f64, x: &[f64], y: &mut [f64]) {
        match &self.mass_consistent {
            Some(m) => m.mul_vec_add(scale, x, y),
            None => {
                for i in 0..x.len() {
                    y[i] += scale * self.mass_diag[i] * x[i];
                }
            }
        }
    }

    /// Adds Σ_e w(e) K̂_e, the γ-normalized stiffness of every element scaled
    /// by `w(e)` (a modulus in Pa or Pa·s/s), to a triplet list.
    pub fn push_stiffness(&self, t: &mut Triplets, mut w: impl FnMut(usize) -> f64) {
        for (e, el) in self.elements.iter().enumerate() {
            let s = w(e);
            if s == 0.0 {
                continue;
            }
            let (lam, mu) = self.lame[el.region];
            el.add_stiffness(lam, mu, s, |r, c, v| t.push(r, c, v));
        }
    }

    /// Connection matrices (J_λ, J_μ) of Eqs. 3.12–3.14 (2D) and 3.31, 3.36
    /// (3D), rebuilt from K_e = V_e Bᵀ(λ I_λ + μ I_μ)B: J_λ is the part of the
    /// stiffness multiplying λ, J_μ the part multiplying μ.
    pub fn connection_matrices(&self) -> (Csr, Csr) {
        let n = self.n_dofs();
        let mut jl = Triplets::new(n, n);
        let mut jm = Triplets::new(n, n);
        for el in &self.elements {
            el.add_stiffness(1.0, 0.0, 1.0, |r, c, v| jl.push(r, c, v));
            el.add_stiffness(0.0, 1.0, 1.0, |r, c, v| jm.push(r, c, v));
        }
        (jl.to_csr(), jm.to_csr())
    }

    /// M_γ = γ_λ J_λ + γ_μ J_μ (Eq. 5.2) for a uniform object of Poisson's
    /// ratio `gamma` (plane mode of the model).
    pub fn m_gamma(&self, gamma: f64) -> Csr {
        let (lam, mu) = normalized_lame(gamma, D, self.options.plane);
        let n = self.n_dofs();
        let mut t = Triplets::new(n, n);
        for el in &self.elements {
            el.add_stiffness(lam, mu, 1.0, |r, c, v| t.push(r, c, v));
        }
        t.to_csr()
    }

    /// Normalized Voigt elasticity D̂ of region `r`.
    pub fn dhat(&self, r: usize) -> DMatrix<f64> {
        crate::material::normalized_elasticity(self.materials[r].gamma, D, self.options.plane)
    }

    /// Gravity load vector f_ext = M g (N), g along −y (2D) / −z (3D).
    pub fn gravity_load(&self) -> Vec<f64> {
        let n = self.n_dofs();
        let mut f = vec![0.0; n];
        if self.options.gravity > 0.0 {
            let mut g = vec![0.0; n];
            for node in 0..self.mesh.n_nodes() {
                g[node * D + D - 1] = -self.options.gravity;
            }
            self.mass_mul_add(1.0, &g, &mut f);
        }
        f
    }

    /// Current node positions x = X + u.
    pub fn positions(&self, u: &[f64]) -> Vec<SVector<f64, D>> {
        self.mesh
            .nodes
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut q = *p;
                for k in 0..D {
                    q[k] += u[i * D + k];
                }
                q
            })
            .collect()
    }

    /// Elastic energy Σ_e U_e (J) of the object at displacement `u` for the
    /// model's strain measure, with every region's Young's modulus set to
    /// `modulus` (Pa) and its own Poisson's ratio (Eqs. 3.40–3.42).
    pub fn elastic_energy(&self, u: &[f64], modulus: f64) -> f64 {
        self.elements
            .iter()
            .map(|el| {
                let (lam, mu) = self.lame[el.region];
                el.elastic_energy(self.options.strain, u, modulus, lam, mu)
            })
            .sum()
    }

    /// Elastic internal (resisting) force p = Σ_e V_e G_e σ_e ∇N_a = ∂U/∂u
    /// (N per dof) at displacement `u`, for the model's strain measure and an
    /// elastic stress σ_e = modulus · D̂ E(u); the force the elements exert on
    /// the nodes is −p.
    pub fn elastic_forces(&self, u: &[f64], modulus: f64) -> Vec<f64> {
        let mut p = vec![0.0; self.n_dofs()];
        for el in &self.elements {
            let (lam, mu) = self.lame[el.region];
            let (s, g) = el.elastic_stress(self.options.strain, u, modulus, lam, mu);
            el.add_g_sigma(&g, &s, 1.0, &mut p);
        }
        p
    }

    /// Area (2D) or volume (3D) of the deformed object at displacement `u`
    /// (m² or m³): Σ_e signed measure of the deformed simplex.
    pub fn deformed_measure(&self, u: &[f64]) -> f64 {
        let x = self.positions(u);
        self.elements
            .iter()
            .map(|el| {
                let pts: Vec<SVector<f64, D>> = el.nodes[..=D].iter().map(|&n| x[n]).collect();
                crate::mesh::signed_measure(&pts)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{MaterialPresets, PlaneMode};

    /// `dhat_mul` is the product with the assembled D̂ (`dhat_flat`, built
    /// entry by entry from the same Lamé constants) for 2D plane strain,
    /// 2D plane stress and 3D, for a strain with every component set.
    #[test]
    fn dhat_mul_is_the_product_with_the_voigt_matrix() {
        fn check<const D: usize>(mesh: crate::mesh::Mesh<D>, plane: PlaneMode) {
            let mat = MaterialPresets::shipped()
                .get("sweets-1-dual")
                .unwrap()
                .params;
            let options = ModelOptions {
                plane,
                ..ModelOptions::default()
            };
            let model = FeModel::new(mesh, vec![mat], vec![1250.0], options).unwrap();
            let nv = FeModel::<D>::NV;
            let x: Vec<f64> = (0..nv).map(|k| 0.01 * (k as f64 + 1.0) - 0.025).collect();
            let mut out = vec![0.0; nv];
            model.dhat_mul(0, &x, &mut out);
            let d = &model.dhat_flat[0];
            for k in 0..nv {
                let want: f64 = (0..nv).map(|l| d[k * nv + l] * x[l]).sum();
                assert!(
                    (out[k] - want).abs() <= 1e-15 * want.abs().max(1e-3),
                    "{k}: {} vs {want}",
                    out[k]
                );
            }
        }
        use crate::mesh::structured::{rectangle, DiagonalPattern};
        let rect = || rectangle(0.04, 0.03, 2, 2, DiagonalPattern::default()).unwrap();
        check(rect(), PlaneMode::Strain);
        check(rect(), PlaneMode::Stress);
        check(
            crate::mesh::box3d::box_tets(0.01, 0.01, 0.01, 1, 1, 1).unwrap(),
            PlaneMode::Strain,
        );
    }
}
