//! Implicit integrator: backward Euler for the momentum balance with the exact
//! exponential update of the Maxwell branches, constraints enforced exactly
//! at the end of each step by Lagrange multipliers (a KKT system).
//!
//! Over a step of length h with the strain varying linearly in time
//! (Δε = ε(u_{n+1}) − ε(u_n)), each branch law σ̇_i + σ_i/τ_i = E_i D̂ ε̇
//! (Eqs. 3.25, 3.58, τ_i = (κα_i + c_i)/E_i) integrates exactly to
//!
//!   σ_i^{n+1} = a_i σ_i^n + E_i b_i D̂ Δε,  a_i = e^{−h/τ_i},  b_i = (τ_i/h)(1 − a_i),
//!
//! and the dashpot gives σ_3 = c3 D̂ Δε / h. With Cauchy strain the internal
//! force is f = −Σ_e V_e B_eᵀ σ_e, so the step solves the linear KKT system
//!
//!   [M/h² + K_eff   Aᵀ] [Δu ]   [M v_n / h + f_hist + f_ext]
//!   [A              0 ] [−ℓ ] = [b(t_{n+1}) − A u_n         ],
//!
//! K_eff = Σ_e (Σ_i E_i b_i + c3/h) K̂_e, f_hist = −Σ_e V_e B_eᵀ Σ_i a_i σ_i^n.
//! The multipliers ℓ are the constraint forces (Eq. 3.28). The method is
//! L-stable (any step size), first order in the inertial terms, and exact for
//! the branch stresses when the displacement is piecewise linear in time.
//! Factorizations are cached per (h, κ, constraint pattern).

use super::constraints::ConstraintSet;
use super::model::FeModel;
use super::state::{State, StepReport};
use crate::linalg::{LinalgError, SparseLu, Triplets};
use crate::material::Kappa;
use std::collections::HashMap;
use std::rc::Rc;

/// Per-region step coefficients.
#[derive(Debug, Clone, Copy)]
struct RegionCoef {
    a: [f64; 2],
    eb: [f64; 2],
    e_eff: f64,
}

fn region_coefs(
    model_materials: &[crate::material::FiveElement],
    h: f64,
    kappa: Kappa,
) -> Vec<RegionCoef> {
    model_materials
        .iter()
        .map(|m| {
            let e = m.branch_moduli();
            let c = m.branch_viscosities(kappa);
            let mut a = [0.0; 2];
            let mut eb = [0.0; 2];
            for i in 0..2 {
                let tau = c[i] / e[i];
                let x = h / tau;
                a[i] = (-x).exp();
                // E b = E (τ/h)(1 − e^{−h/τ}) = c/h · (−expm1(−x))
                eb[i] = if x > 1e-12 {
                    e[i] * (-(-x).exp_m1()) / x
                } else {
                    e[i] * (1.0 - 0.5 * x)
                };
            }
            RegionCoef {
                a,
                eb,
                e_eff: eb[0] + eb[1] + m.c3 / h,
            }
        })
        .collect()
}

/// The implicit integrator with its factorization cache.
#[derive(Default)]
pub struct ImplicitSolver {
    cache: HashMap<(u64, Kappa, u64), Rc<SparseLu>>,
    /// Number of factorizations performed (for diagnostics and benchmarks).
    pub factorizations: usize,
}

impl ImplicitSolver {
    pub fn new() -> Self {
        Self::default()
    }

    fn factor<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        h: f64,
        kappa: Kappa,
        coefs: &[RegionCoef],
    ) -> Result<Rc<SparseLu>, LinalgError> {
        let key = (h.to_bits(), kappa, cons.pattern_id());
        if let Some(lu) = self.cache.get(&key) {
            return Ok(lu.clone());
        }
        if self.cache.len() > 256 {
            self.cache.clear();
        }
        let n = model.n_dofs();
        let m = cons.len();
        let mut t = Triplets::new(n + m, n + m);
        model.push_mass(&mut t, 1.0 / (h * h));
        model.push_stiffness(&mut t, |e| coefs[model.elements[e].region].e_eff);
        for (r, row) in cons.rows.iter().enumerate() {
            for &(d, c) in &row.terms {
                t.push(d, n + r, c);
                t.push(n + r, d, c);
            }
        }
        let lu = Rc::new(SparseLu::factor(&t)?);
        self.factorizations += 1;
        self.cache.insert(key, lu.clone());
        Ok(lu)
    }

    /// Advances `state` by `h` (s) under the constraints and the external
    /// load `f_ext` (N per dof, held constant over the step). κ is taken from
    /// the state.
    pub fn step<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        h: f64,
        f_ext: &[f64],
    ) -> Result<(State, StepReport), LinalgError> {
        let nv = FeModel::<D>::NV;
        let n = model.n_dofs();
        let m = cons.len();
        let coefs = region_coefs(&model.materials, h, state.kappa);
        let lu = self.factor(model, cons, h, state.kappa, &coefs)?;

        // right-hand side
        let mut rhs = vec![0.0; n + m];
        model.mass_mul_add(1.0 / h, &state.v, &mut rhs[..n]);
        for i in 0..n {
            rhs[i] += f_ext[i];
        }
        let mut hist = vec![0.0; nv];
        for (e, el) in model.elements.iter().enumerate() {
            let c = &coefs[el.region];
            let s1 = &state.branch[(e * 2) * nv..(e * 2 + 1) * nv];
            let s2 = &state.branch[(e * 2 + 1) * nv..(e * 2 + 2) * nv];
            for k in 0..nv {
                hist[k] = c.a[0] * s1[k] + c.a[1] * s2[k];
            }
            el.add_bt_sigma(&hist, -1.0, &mut rhs[..n]);
        }
        let t1 = state.t + h;
        for (r, row) in cons.rows.iter().enumerate() {
            let au: f64 = row.terms.iter().map(|&(d, c)| c * state.u[d]).sum();
            rhs[n + r] = row.target.eval(t1)[0] - au;
        }
        lu.solve_in_place(&mut rhs);

        let du = &rhs[..n];
        let mut next = state.clone();
        next.t = t1;
        for i in 0..n {
            next.u[i] = state.u[i] + du[i];
            next.v[i] = du[i] / h;
        }
        let mut deps = vec![0.0; nv];
        let mut dsig = vec![0.0; nv];
        for (e, el) in model.elements.iter().enumerate() {
            let c = &coefs[el.region];
            let dh = &model.dhat_flat[el.region];
            el.cauchy_strain(du, &mut deps);
            for k in 0..nv {
                dsig[k] = (0..nv).map(|l| dh[k * nv + l] * deps[l]).sum();
            }
            for i in 0..2 {
                let s = &mut next.branch[(e * 2 + i) * nv..(e * 2 + i + 1) * nv];
                for k in 0..nv {
                    s[k] = c.a[i] * s[k] + c.eb[i] * dsig[k];
                }
            }
        }
        let multipliers = rhs[n..].iter().map(|y| -y).collect();
        Ok((next, StepReport { multipliers }))
    }
}
