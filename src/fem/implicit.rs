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
//!
//! **Nonlinear strain measures** (Green, co-rotational; see
//! [`super::strain`]). The same time discretization is applied to the strain
//! E(F) instead of ε: σ_i^{n+1} = a_i σ_i^n + E_i b_i D̂ ΔE, σ_3 = c3 D̂ ΔE/h,
//! ΔE = E(F_{n+1}) − E(F_n), and the internal force is
//! f_int(u) = −Σ_e V_e G_e σ_e ∇N_a (G = F for Green, R for co-rotational).
//! The step is then nonlinear in Δu and solved by Newton iterations on
//!
//!   r(Δu) = M(Δu − h v_n)/h² − f_int(u_n + Δu) − f_ext − Aᵀℓ = 0,
//!   A(u_n + Δu) = b(t_{n+1}),
//!
//! each iteration solving [K  Aᵀ; A  0][δ; −ℓ] = [−r̃; b − A(u_n+Δu)]
//! (r̃ = r without the Aᵀℓ term, ℓ is the new multiplier). K is first the
//! cached linear matrix M/h² + K_eff (a chord iteration: cheap, converges
//! fast while rotations and strains are moderate), then, if the chord
//! iteration contracts slowly, the consistent tangent
//! M/h² + Σ_e V_e [k_e B_eᵀ D̂ B_e + geometric] (Green: material + geometric
//! stiffness; co-rotational: R K̂_e Rᵀ with R frozen). The predictor is
//! Δu = h v_n. See [`NewtonOptions`]. The linear Cauchy step is unchanged
//! (one solve with the cached factorization).

#![allow(clippy::needless_range_loop)]

use super::constraints::ConstraintSet;
use super::model::FeModel;
use super::state::{State, StepReport};
use crate::linalg::{Csr, LinalgError, SparseLu, Triplets};
use crate::material::Kappa;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMat, Triplet};
use faer::Side;
use std::collections::HashMap;
use std::sync::Arc;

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

/// (constraint pattern id, column pointers, row indices, symbolic Cholesky).
type SymbolicCache = (u64, Vec<usize>, Vec<usize>, SymbolicLlt<usize>);

/// A factorized step matrix with its constraints.
enum Factor {
    /// Full KKT matrix [K Aᵀ; A 0] by sparse LU.
    Kkt(SparseLu),
    /// Prescribed dofs condensed out, K_ff by sparse Cholesky.
    Condensed {
        k: Csr,
        llt: Llt<usize, f64>,
        free: Vec<usize>,
        row_of: Vec<usize>,
        coef: Vec<f64>,
        nf: usize,
    },
}

impl Factor {
    /// Solves the KKT system in place: on input `b = [f; c]` (n + m), on
    /// output `[Δu; y]` with K Δu + Aᵀ y = f, A Δu = c.
    fn solve_in_place(&self, b: &mut [f64]) {
        match self {
            Factor::Kkt(lu) => lu.solve_in_place(b),
            Factor::Condensed {
                k,
                llt,
                free,
                row_of,
                coef,
                nf,
            } => {
                use faer::linalg::solvers::Solve;
                let n = free.len();
                let mut x = vec![0.0; n];
                for d in 0..n {
                    if row_of[d] != usize::MAX {
                        x[d] = b[n + row_of[d]] / coef[row_of[d]];
                    }
                }
                // r_f = f_f − K_fc x_c
                let mut rf = vec![0.0; *nf];
                for d in 0..n {
                    let fd = free[d];
                    if fd == usize::MAX {
                        continue;
                    }
                    let mut sum = b[d];
                    for p in k.row_ptr[d]..k.row_ptr[d + 1] {
                        let c = k.cols[p];
                        if free[c] == usize::MAX {
                            sum -= k.vals[p] * x[c];
                        }
                    }
                    rf[fd] = sum;
                }
                llt.solve_in_place(faer::ColMut::from_slice_mut(&mut rf).as_mat_mut());
                for d in 0..n {
                    if free[d] != usize::MAX {
                        x[d] = rf[free[d]];
                    }
                }
                // multipliers of the prescribed rows: y = (f_d − (K x)_d) / c
                for d in 0..n {
                    let r = row_of[d];
                    if r == usize::MAX {
                        continue;
                    }
                    let mut kx = 0.0;
                    for p in k.row_ptr[d]..k.row_ptr[d + 1] {
                        kx += k.vals[p] * x[k.cols[p]];
                    }
                    b[n + r] = (b[d] - kx) / coef[r];
                }
                b[..n].copy_from_slice(&x);
            }
        }
    }
}

/// Newton settings of the implicit step for the nonlinear strain measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Relative tolerance on the correction (-), > 0: converged when the
    /// estimated remaining error (‖δ‖∞, or ρ/(1−ρ)‖δ‖∞ with the observed
    /// contraction ρ = ‖δ_k‖/‖δ_{k−1}‖ < ½) is ≤ rtol · ‖Δu‖∞ + atol.
    /// Default 1e-7.
    pub rtol: f64,
    /// Absolute tolerance as a fraction of the object's size L (bounding-box
    /// diagonal) (-), > 0: atol = atol_rel · L. Default 1e-11.
    pub atol_rel: f64,
    /// Iteration limit per step, ≥ 1. Default 40.
    pub max_iter: usize,
    /// Chord iterations (cached linear matrix) allowed before switching to
    /// the tangent, ≥ 0; the switch also happens as soon as a correction is
    /// more than half the previous one. 0 = always the tangent. Default 6.
    pub chord_iter: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-7,
            atol_rel: 1e-11,
            max_iter: 40,
            chord_iter: 6,
        }
    }
}

impl NewtonOptions {
    /// Checks the ranges; the error is (field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (f, v) in [("rtol", self.rtol), ("atol_rel", self.atol_rel)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((f.into(), format!("must be > 0, got {v}")));
            }
        }
        if self.max_iter == 0 {
            return Err(("max_iter".into(), "must be >= 1, got 0".into()));
        }
        Ok(())
    }
}

/// The implicit integrator with its factorization cache.
#[derive(Default)]
pub struct ImplicitSolver {
    cache: HashMap<(u64, Kappa, u64), Arc<Factor>>,
    /// Symbolic Cholesky of the condensed matrix per constraint pattern
    /// (the sparsity does not depend on h or κ).
    symbolic: Option<SymbolicCache>,
    /// Number of factorizations performed (for diagnostics and benchmarks).
    pub factorizations: usize,
    /// Newton settings (nonlinear strain measures only).
    pub newton: NewtonOptions,
    /// Total Newton iterations so far (diagnostics).
    pub newton_iterations: usize,
    /// Iterations that used a freshly factorized tangent (diagnostics).
    pub tangent_iterations: usize,
    /// Strains at the end of the last nonlinear step: (strain measure, u, E per element),
    /// reused as E(F_n) when the next step starts from that u.
    last_strain: Option<(super::StrainMeasure, Vec<f64>, Vec<f64>)>,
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
    ) -> Result<Arc<Factor>, LinalgError> {
        let key = (h.to_bits(), kappa, cons.pattern_id());
        if let Some(lu) = self.cache.get(&key) {
            return Ok(lu.clone());
        }
        if self.cache.len() >= 32 {
            self.cache.clear();
        }
        let n = model.n_dofs();
        let mut t = Triplets::new(n, n);
        model.push_mass(&mut t, 1.0 / (h * h));
        model.push_stiffness(&mut t, |e| coefs[model.elements[e].region].e_eff);
        let f = Arc::new(self.build_factor(cons, t, Some(cons.pattern_id()))?);
        self.factorizations += 1;
        self.cache.insert(key, f.clone());
        Ok(f)
    }

    /// Factorizes the step matrix `k` (n × n, symmetric) with the constraint
    /// rows: by condensation and sparse Cholesky when every row prescribes a
    /// distinct single dof and the condensed matrix is positive definite,
    /// else as the full KKT matrix by sparse LU. `sym_key` enables reuse of
    /// the symbolic Cholesky analysis.
    fn build_factor(
        &mut self,
        cons: &ConstraintSet,
        k: Triplets,
        sym_key: Option<u64>,
    ) -> Result<Factor, LinalgError> {
        let n = k.n_rows;
        let m = cons.len();
        // prescribed dofs
        let mut row_of = vec![usize::MAX; n];
        let mut simple = true;
        for (r, row) in cons.rows.iter().enumerate() {
            if row.terms.len() != 1 || row.terms[0].1 == 0.0 || row_of[row.terms[0].0] != usize::MAX
            {
                simple = false;
                break;
            }
            row_of[row.terms[0].0] = r;
        }
        if simple {
            let mut free = vec![usize::MAX; n];
            let mut nf = 0;
            for d in 0..n {
                if row_of[d] == usize::MAX {
                    free[d] = nf;
                    nf += 1;
                }
            }
            let trip: Vec<Triplet<usize, usize, f64>> = k
                .entries
                .iter()
                .filter_map(|&(r, c, v)| {
                    let (fr, fc) = (free[r], free[c]);
                    (fr != usize::MAX && fc != usize::MAX && fr >= fc)
                        .then(|| Triplet::new(fr, fc, v))
                })
                .collect();
            if nf > 0 {
                let mat = SparseColMat::<usize, f64>::try_new_from_triplets(nf, nf, &trip)
                    .map_err(|e| LinalgError::Assembly(format!("{e:?}")))?;
                let sym = match (&self.symbolic, sym_key) {
                    (Some((key, cp, ri, s)), Some(k2))
                        if *key == k2
                            && cp.as_slice() == mat.symbolic().col_ptr()
                            && ri.as_slice() == mat.symbolic().row_idx() =>
                    {
                        Some(s.clone())
                    }
                    _ => None,
                };
                let sym = match sym {
                    Some(s) => s,
                    None => {
                        let s = SymbolicLlt::try_new(mat.symbolic(), Side::Lower)
                            .map_err(|e| LinalgError::Factorization(format!("{e:?}")))?;
                        if let Some(k2) = sym_key {
                            self.symbolic = Some((
                                k2,
                                mat.symbolic().col_ptr().to_vec(),
                                mat.symbolic().row_idx().to_vec(),
                                s.clone(),
                            ));
                        }
                        s
                    }
                };
                if let Ok(llt) = Llt::try_new_with_symbolic(sym, mat.as_ref(), Side::Lower) {
                    return Ok(Factor::Condensed {
                        k: k.to_csr(),
                        llt,
                        free,
                        row_of,
                        coef: cons.rows.iter().map(|r| r.terms[0].1).collect(),
                        nf,
                    });
                }
            }
        }
        let mut t = k;
        t.n_rows = n + m;
        t.n_cols = n + m;
        for (r, row) in cons.rows.iter().enumerate() {
            for &(d, c) in &row.terms {
                t.push(d, n + r, c);
                t.push(n + r, d, c);
            }
        }
        Ok(Factor::Kkt(SparseLu::factor(&t)?))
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
        if !model.options.strain.is_linear() {
            return self.step_nonlinear(model, cons, state, h, f_ext);
        }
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
        Ok((
            next,
            StepReport {
                multipliers,
                ..StepReport::default()
            },
        ))
    }

    /// The Newton step of the nonlinear strain measures (module docs).
    fn step_nonlinear<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        h: f64,
        f_ext: &[f64],
    ) -> Result<(State, StepReport), LinalgError> {
        let measure = model.options.strain;
        let nv = FeModel::<D>::NV;
        let n = model.n_dofs();
        let m = cons.len();
        let ne = model.n_elements();
        let coefs = region_coefs(&model.materials, h, state.kappa);
        let opts = self.newton;
        let t1 = state.t + h;

        // strain at the start of the step and the decayed branch history
        let cached = match self.last_strain.take() {
            Some((ms, u, e)) if ms == measure && u == state.u && e.len() == ne * nv => Some(e),
            _ => None,
        };
        let have_e0 = cached.is_some();
        let mut e0 = cached.unwrap_or_else(|| vec![0.0; ne * nv]);
        let mut hist = vec![0.0; ne * nv];
        for (e, el) in model.elements.iter().enumerate() {
            let c = &coefs[el.region];
            if !have_e0 {
                let k = el.kinematics(measure, &state.u);
                e0[e * nv..(e + 1) * nv].copy_from_slice(&k.strain[..nv]);
            }
            let s1 = &state.branch[(e * 2) * nv..(e * 2 + 1) * nv];
            let s2 = &state.branch[(e * 2 + 1) * nv..(e * 2 + 2) * nv];
            for k in 0..nv {
                hist[e * nv + k] = c.a[0] * s1[k] + c.a[1] * s2[k];
            }
        }
        let (lo, hi) = model.mesh.bounding_box();
        let atol = opts.atol_rel * (hi - lo).norm();
        let targets: Vec<f64> = cons.rows.iter().map(|r| r.target.eval(t1)[0]).collect();

        // stress σ_tot = hist + k D̂ (E − E_n) of element e at displacement u
        let stress = |e: usize, el: &super::ElementData<D>, u: &[f64]| {
            let kin = el.kinematics(measure, u);
            let c = &coefs[el.region];
            let dh = &model.dhat_flat[el.region];
            let mut de = [0.0; 6];
            for k in 0..nv {
                de[k] = kin.strain[k] - e0[e * nv + k];
            }
            let mut s = [0.0; 6];
            for k in 0..nv {
                let ds: f64 = (0..nv).map(|l| dh[k * nv + l] * de[l]).sum();
                s[k] = hist[e * nv + k] + c.e_eff * ds;
            }
            (kin, s, de)
        };

        let mut du: Vec<f64> = state.v.iter().map(|v| h * v).collect();
        let mut u = vec![0.0; n];
        let mut rhs = vec![0.0; n + m];
        let mut multipliers = vec![0.0; m];
        let mut use_tangent = opts.chord_iter == 0;
        let mut prev_norm = f64::INFINITY;
        let mut converged = false;
        let mut iters = 0;
        let mut gs: Vec<(nalgebra::SMatrix<f64, D, D>, [f64; 6])> = Vec::with_capacity(ne);
        while iters < opts.max_iter {
            iters += 1;
            for i in 0..n {
                u[i] = state.u[i] + du[i];
            }
            rhs.iter_mut().for_each(|x| *x = 0.0);
            model.mass_mul_add(1.0 / h, &state.v, &mut rhs[..n]);
            model.mass_mul_add(-1.0 / (h * h), &du, &mut rhs[..n]);
            for i in 0..n {
                rhs[i] += f_ext[i];
            }
            gs.clear();
            for (e, el) in model.elements.iter().enumerate() {
                let (kin, s, _) = stress(e, el, &u);
                el.add_g_sigma(&kin.g, &s, -1.0, &mut rhs[..n]);
                gs.push((kin.g, s));
            }
            for (r, row) in cons.rows.iter().enumerate() {
                let au: f64 = row.terms.iter().map(|&(d, c)| c * u[d]).sum();
                rhs[n + r] = targets[r] - au;
            }
            if use_tangent {
                let mut t = Triplets::new(n, n);
                model.push_mass(&mut t, 1.0 / (h * h));
                for (e, el) in model.elements.iter().enumerate() {
                    let (lam, mu) = model.lame[el.region];
                    let (g, s) = &gs[e];
                    let geo = (measure == super::StrainMeasure::Green).then_some(&s[..nv]);
                    el.add_tangent(g, lam, mu, coefs[el.region].e_eff, geo, |r, c, v| {
                        t.push(r, c, v)
                    });
                }
                let lu = self.build_factor(cons, t, Some(cons.pattern_id()))?;
                self.factorizations += 1;
                self.tangent_iterations += 1;
                lu.solve_in_place(&mut rhs);
            } else {
                let lu = self.factor(model, cons, h, state.kappa, &coefs)?;
                lu.solve_in_place(&mut rhs);
            }
            let mut dn = 0.0f64;
            let mut un = 0.0f64;
            for i in 0..n {
                du[i] += rhs[i];
                dn = dn.max(rhs[i].abs());
                un = un.max(du[i].abs());
            }
            for r in 0..m {
                multipliers[r] = -rhs[n + r];
            }
            if !dn.is_finite() || rhs[..n].iter().any(|x| !x.is_finite()) {
                break;
            }
            // error left after this correction: ‖δ‖ itself, or ρ/(1−ρ)‖δ‖
            // with the observed contraction ρ < 1/2
            let rho = dn / prev_norm;
            let err = if prev_norm.is_finite() && rho < 0.5 {
                dn * rho / (1.0 - rho)
            } else {
                dn
            };
            if err <= opts.rtol * un + atol {
                converged = true;
                break;
            }
            if !use_tangent && (iters >= opts.chord_iter || dn > 0.5 * prev_norm) {
                use_tangent = true;
            }
            prev_norm = dn;
        }
        self.newton_iterations += iters;

        let mut next = state.clone();
        next.t = t1;
        for i in 0..n {
            next.u[i] = state.u[i] + du[i];
            next.v[i] = du[i] / h;
        }
        let mut e1 = vec![0.0; ne * nv];
        for (e, el) in model.elements.iter().enumerate() {
            let c = &coefs[el.region];
            let dh = &model.dhat_flat[el.region];
            let (_, _, de) = stress(e, el, &next.u);
            for k in 0..nv {
                e1[e * nv + k] = e0[e * nv + k] + de[k];
            }
            for i in 0..2 {
                let s = &mut next.branch[(e * 2 + i) * nv..(e * 2 + i + 1) * nv];
                for k in 0..nv {
                    let ds: f64 = (0..nv).map(|l| dh[k * nv + l] * de[l]).sum();
                    s[k] = c.a[i] * s[k] + c.eb[i] * ds;
                }
            }
        }
        self.last_strain = Some((measure, next.u.clone(), e1));
        Ok((
            next,
            StepReport {
                multipliers,
                newton_iterations: iters,
                newton_converged: converged,
            },
        ))
    }
}
