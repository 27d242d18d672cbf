//! Quasi-static unit fields of the push (thesis 5.2.2, 5.2.4).
//!
//! With inertia negligible and every element sharing γ, the pushed object
//! deforms as u(t) = d(t) û(γ), where û solves M_γ û = 0 on the free dofs
//! with the bottom dofs 0 and the pushed dofs (0, −1) (unit downward pusher
//! displacement; M_γ = γ_λ J_λ + γ_μ J_μ of Eq. 5.2). The element stresses are
//! σ1D(t) D̂ ε̂_e with σ1D the 1D response of the five-element model to the
//! "strain" history d(t), so the bottom force is F(t) = k(γ) σ1D(t)
//! (Eqs. 5.4, 5.5) with k(γ) = Σ_bottom (M_γ û)_y, and after release the
//! object recovers along the same field: u(t) = s(t) û with s(t) the 1D
//! stress-free recovery (Eq. 5.2 / 2.27 as t → ∞).

use super::experiment::Experiment;
use super::EstimateError;
use crate::fem::{FeModel, ModelOptions};
use crate::linalg::{Csr, SparseLu, Triplets};
use crate::material::elasticity::normalized_lame;
use crate::material::{FiveElement, PlaneMode};
use crate::mesh::structured::{rectangle, DiagonalPattern};
use crate::trial::protocol::PushMode;

/// Unit field û(γ) and its force factor k(γ).
#[derive(Debug, Clone)]
pub struct UnitField {
    pub gamma: f64,
    /// û per dof (node·2 + component), for unit downward pusher displacement.
    pub u: Vec<f64>,
    /// k(γ) = Σ_bottom (M_γ û)_y (m): bottom force per unit 1D stress (N per Pa·m).
    pub k: f64,
    /// dû/dγ, if requested.
    pub du: Option<Vec<f64>>,
    /// dk/dγ, if requested.
    pub dk: Option<f64>,
}

/// The FE model of an experiment's face and its push boundary conditions.
#[derive(Debug, Clone)]
pub struct QuasiStatic {
    pub model: FeModel<2>,
    jl: Csr,
    jm: Csr,
    pub bottom: Vec<usize>,
    pub pushed: Vec<usize>,
    /// Free-dof index of each dof (None for prescribed ones).
    free: Vec<Option<usize>>,
    n_free: usize,
    plane: PlaneMode,
}

/// The rectangle mesh and (placeholder-material) FE model of an experiment:
/// W × H face, `[model] mesh`, symmetric diagonals, density = mass/(W H T),
/// plane strain with thickness T.
pub fn experiment_model(
    exp: &Experiment,
    material: FiveElement,
) -> Result<FeModel<2>, EstimateError> {
    let o = &exp.object;
    let mesh = rectangle(
        o.width,
        o.height,
        exp.model.mesh[0],
        exp.model.mesh[1],
        DiagonalPattern::Symmetric,
    )
    .map_err(|e| EstimateError::Model(e.to_string()))?;
    let density = o.mass / (o.width * o.height * o.thickness);
    FeModel::new(
        mesh,
        vec![material],
        vec![density],
        ModelOptions {
            thickness: o.thickness,
            ..ModelOptions::default()
        },
    )
    .map_err(|e| EstimateError::Model(e.to_string()))
}

/// Pushed nodes as in `trial::protocol::run_protocol`.
pub fn pushed_nodes(model: &FeModel<2>, push: PushMode, push_width: Option<f64>) -> Vec<usize> {
    let top = model.mesh.node_set("top");
    let (lo, hi) = model.mesh.bounding_box();
    let xc = 0.5 * (lo[0] + hi[0]);
    match push {
        PushMode::Top => top.to_vec(),
        PushMode::Center => {
            let w = push_width.unwrap_or(0.0);
            let tol = 1e-9 * (hi[0] - lo[0]);
            top.iter()
                .copied()
                .filter(|&n| (model.mesh.nodes[n][0] - xc).abs() <= 0.5 * w + tol)
                .collect()
        }
    }
}

impl QuasiStatic {
    pub fn new(exp: &Experiment) -> Result<Self, EstimateError> {
        let placeholder = FiveElement::single(0.3, 1e4, 1e4, 1e6, 1e5, exp.model.c3);
        let model = experiment_model(exp, placeholder)?;
        Self::from_model(model, exp.protocol.push, exp.protocol.push_width)
    }

    pub fn from_model(
        model: FeModel<2>,
        push: PushMode,
        push_width: Option<f64>,
    ) -> Result<Self, EstimateError> {
        let (jl, jm) = model.connection_matrices();
        let bottom = model.mesh.node_set("bottom").to_vec();
        let pushed = pushed_nodes(&model, push, push_width);
        if bottom.is_empty() || pushed.is_empty() {
            return Err(EstimateError::Model(
                "the mesh has no bottom or no pushed nodes".into(),
            ));
        }
        let n = model.n_dofs();
        let mut fixed = vec![false; n];
        for &b in bottom.iter().chain(&pushed) {
            fixed[2 * b] = true;
            fixed[2 * b + 1] = true;
        }
        let mut free = vec![None; n];
        let mut n_free = 0;
        for d in 0..n {
            if !fixed[d] {
                free[d] = Some(n_free);
                n_free += 1;
            }
        }
        let plane = model.options.plane;
        Ok(Self {
            model,
            jl,
            jm,
            bottom,
            pushed,
            free,
            n_free,
            plane,
        })
    }

    fn lame(&self, gamma: f64) -> (f64, f64) {
        normalized_lame(gamma, 2, self.plane)
    }

    /// (M_a x) for M_a = a.0 J_λ + a.1 J_μ.
    fn mul(&self, a: (f64, f64), x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        self.jl.mul_vec_add(a.0, x, &mut y);
        self.jm.mul_vec_add(a.1, x, &mut y);
        y
    }

    /// û(γ), k(γ) (and their γ-derivatives if `derivative`), by one sparse
    /// LU solve of the free–free block of M_γ.
    pub fn field(&self, gamma: f64, derivative: bool) -> Result<UnitField, EstimateError> {
        if !(gamma > -1.0 && gamma < 0.5) {
            return Err(EstimateError::Numerical(format!(
                "Poisson's ratio {gamma} outside (-1, 0.5)"
            )));
        }
        let (lam, mu) = self.lame(gamma);
        let n = self.model.n_dofs();
        let mut u = vec![0.0; n];
        for &p in &self.pushed {
            u[2 * p + 1] = -1.0;
        }
        // free–free block
        let mut t = Triplets::new(self.n_free, self.n_free);
        for (mat, s) in [(&self.jl, lam), (&self.jm, mu)] {
            for r in 0..mat.n_rows {
                let Some(fr) = self.free[r] else { continue };
                for k in mat.row_ptr[r]..mat.row_ptr[r + 1] {
                    if let Some(fc) = self.free[mat.cols[k]] {
                        t.push(fr, fc, s * mat.vals[k]);
                    }
                }
            }
        }
        let lu = SparseLu::factor(&t).map_err(|e| EstimateError::Numerical(e.to_string()))?;
        let rhs_full = self.mul((lam, mu), &u);
        let mut b: Vec<f64> = (0..n)
            .filter(|&d| self.free[d].is_some())
            .map(|d| -rhs_full[d])
            .collect();
        lu.solve_in_place(&mut b);
        for (ud, fr) in u.iter_mut().zip(&self.free) {
            if let Some(f) = fr {
                *ud = b[*f];
            }
        }
        let mu_vec = self.mul((lam, mu), &u);
        let k: f64 = self.bottom.iter().map(|&b| mu_vec[2 * b + 1]).sum();
        let (mut du, mut dk) = (None, None);
        if derivative {
            let h = 1e-6;
            let (lp, mp) = self.lame(gamma + h);
            let (lm, mm) = self.lame(gamma - h);
            let dl = ((lp - lm) / (2.0 * h), (mp - mm) / (2.0 * h));
            let r = self.mul(dl, &u);
            let mut b: Vec<f64> = (0..n)
                .filter(|&d| self.free[d].is_some())
                .map(|d| -r[d])
                .collect();
            lu.solve_in_place(&mut b);
            let mut dv = vec![0.0; n];
            for (vd, fr) in dv.iter_mut().zip(&self.free) {
                if let Some(f) = fr {
                    *vd = b[*f];
                }
            }
            let a = self.mul((lam, mu), &dv);
            dk = Some(
                self.bottom
                    .iter()
                    .map(|&b| r[2 * b + 1] + a[2 * b + 1])
                    .sum(),
            );
            du = Some(dv);
        }
        Ok(UnitField {
            gamma,
            u,
            k,
            du,
            dk,
        })
    }
}

/// Linear interpolation of nodal fields at fixed points (markers): the
/// containing triangle of each point in the initial mesh and its barycentric
/// weights.
#[derive(Debug, Clone)]
pub struct Interpolator {
    /// Per point: (three node ids, three weights).
    pub cells: Vec<([usize; 3], [f64; 3])>,
}

impl Interpolator {
    /// Locates every point; a point outside every triangle (beyond a small
    /// tolerance) is an error naming its index.
    pub fn new(model: &FeModel<2>, points: &[[f64; 2]]) -> Result<Self, EstimateError> {
        let mut cells = Vec::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            let mut best: Option<([usize; 3], [f64; 3], f64)> = None;
            for e in 0..model.mesh.n_elements() {
                let ids = model.mesh.element(e);
                let a = model.mesh.nodes[ids[0]];
                let b = model.mesh.nodes[ids[1]];
                let c = model.mesh.nodes[ids[2]];
                let det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
                if det == 0.0 {
                    continue;
                }
                let l1 = ((p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])) / det;
                let l2 = ((b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1])) / det;
                let w = [1.0 - l1 - l2, l1, l2];
                let m = w[0].min(w[1]).min(w[2]);
                if best.as_ref().is_none_or(|bb| m > bb.2) {
                    best = Some(([ids[0], ids[1], ids[2]], w, m));
                }
            }
            match best {
                Some((ids, w, m)) if m > -1e-6 => cells.push((ids, w)),
                _ => {
                    return Err(EstimateError::Model(format!(
                        "marker {} at ({}, {}) m lies in no element of the mesh",
                        i + 1,
                        p[0],
                        p[1]
                    )))
                }
            }
        }
        Ok(Self { cells })
    }

    /// Field values (2 components) at every point: Σ_a w_a u_a.
    pub fn eval(&self, u: &[f64]) -> Vec<[f64; 2]> {
        self.cells
            .iter()
            .map(|(ids, w)| {
                let mut v = [0.0; 2];
                for a in 0..3 {
                    v[0] += w[a] * u[2 * ids[a]];
                    v[1] += w[a] * u[2 * ids[a] + 1];
                }
                v
            })
            .collect()
    }
}
