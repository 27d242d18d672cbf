//! Contact rows (sticking: prescribed dofs; slipping: one normal row with
//! general terms, plus the friction force as a load) by superposition on the base system (fixed bottom, layer
//! interfaces, kinematic groups), so that contact changes need no new
//! factorization — the optimisation the linear (Cauchy, implicit) step
//! allows, used behind [`super::World::step`].
//!
//! The implicit step is linear in its inputs: with the base rows
//! homogeneous, the step with extra prescribed dofs d_j is
//! x = x⁰ + Σ_j λ_j z_j, where x⁰ is the base step from the current state
//! and z_j the base step from the zero state under a unit force on dof d_j
//! (u, v, branch stresses and base multipliers all superpose). λ solves the
//! small dense system Σ_j z_j[d_i] λ_j = b_i(t_{n+1}) − u⁰[d_i] (the Schur
//! complement A K⁻¹ Aᵀ of the contact rows) and λ_j is the contact force on
//! dof d_j (N). Only the displacements (and base multipliers) of x⁰ and z_j
//! are combined: v = Δu/h and the branch update are linear in Δu, so the
//! next state is rebuilt from the total Δu in one element pass. This is exactly the KKT solution with the contact rows
//! added. Unit responses are cached per (h, κ, base pattern).

use crate::fem::{linear_state_after, ConstraintSet, FeModel, ImplicitSolver, State};
use crate::linalg::LinalgError;
use crate::material::Kappa;
use std::collections::HashMap;

/// Cache of unit responses.
#[derive(Default)]
pub(crate) struct Superposition {
    key: Option<(u64, Kappa, u64)>,
    /// The factorized Schur complement of the last contact rows (their
    /// terms and force terms), reused while they stay the same (a hold).
    schur: Option<(RowTerms, ForceTerms, SchurFactor)>,
    /// Per dof: the displacement response z_d.u and base multipliers.
    resp: HashMap<usize, (Vec<f64>, Vec<f64>)>,
}

type RowTerms = Vec<Vec<(usize, f64)>>;
type ForceTerms = Vec<Option<Vec<(usize, f64)>>>;

/// Factorized Schur complement S of the contact rows: Cholesky when S is
/// symmetric (no slipping row), else LU.
enum SchurFactor {
    Cholesky(nalgebra::Cholesky<f64, nalgebra::Dyn>),
    Lu(nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>),
}

impl SchurFactor {
    fn solve(&self, rhs: &nalgebra::DVector<f64>) -> Option<nalgebra::DVector<f64>> {
        match self {
            SchurFactor::Cholesky(c) => Some(c.solve(rhs)),
            SchurFactor::Lu(lu) => lu.solve(rhs),
        }
    }
}

/// (next state, base multipliers, contact multipliers λ).
pub(crate) type Superposed = (State, Vec<f64>, Vec<f64>);

impl Superposition {
    pub fn reset(&mut self) {
        self.key = None;
        self.resp.clear();
        self.schur = None;
    }

    /// The step with the contact rows `(terms, b(t_{n+1}))`, each
    /// Σ_k c_k u[d_k] = b, and the extra nodal loads `(dof, f)` (N; the
    /// friction of slipping contacts) added to the base step `(du0, m0)`
    /// (its displacement increment and base multipliers).
    /// Returns λ per row (the row's force on the object is λ Σ_k c_k e_{d_k}).
    ///
    /// Loads superpose directly, x⁰' = x⁰ + Σ f z_d; a row with multiplier
    /// λ adds λ Σ_k c_k z_{d_k}; the Schur complement is
    /// S_ij = Σ_{a ∈ row i} Σ_{b ∈ row j} c_a c_b z_{d_b}[d_a] (symmetric:
    /// the step matrix is), S λ = b − A x⁰'. For rows of one unit term
    /// (sticking contacts) this is the prescribed-dof system exactly.
    ///
    /// A row may apply a force along other terms than its constraint's
    /// (`row_forces[j]`, w_j instead of c_j): S_ij = Σ_a Σ_b c_a w_b
    /// z_{d_b}[d_a], no longer symmetric (LU). A slipping contact uses this
    /// for its friction, w = n + μ t̂, so μ f_n is implicit in the step.
    #[allow(clippy::too_many_arguments)]
    pub fn contact_step<const D: usize>(
        &mut self,
        solver: &mut ImplicitSolver,
        model: &FeModel<D>,
        base: &ConstraintSet,
        state: &State,
        du0: &[f64],
        m0: &[f64],
        rows: &[(Vec<(usize, f64)>, f64)],
        row_forces: &[Option<Vec<(usize, f64)>>],
        loads: &[(usize, f64)],
        h: f64,
    ) -> Result<Superposed, LinalgError> {
        let key = (h.to_bits(), state.kappa, base.pattern_id());
        if self.key != Some(key) {
            self.resp.clear();
            self.schur = None;
            self.key = Some(key);
        }
        let n = model.n_dofs();
        let dofs = rows
            .iter()
            .flat_map(|(t, _)| t.iter().map(|&(d, _)| d))
            .chain(
                row_forces
                    .iter()
                    .flatten()
                    .flat_map(|t| t.iter().map(|&(d, _)| d)),
            )
            .chain(loads.iter().map(|&(d, _)| d));
        // the force a row's multiplier applies: its own terms (a Lagrange
        // multiplier) or, for a slipping contact, n + μ t̂ (normal force
        // plus its Coulomb friction, implicit in f_n)
        let force_terms = |j: usize| -> &[(usize, f64)] {
            match row_forces.get(j) {
                Some(Some(w)) => w,
                _ => &rows[j].0,
            }
        };
        let symmetric = row_forces.iter().all(|w| w.is_none());
        for d in dofs {
            if let std::collections::hash_map::Entry::Vacant(slot) = self.resp.entry(d) {
                let mut zero = State::rest(n, model.n_elements(), FeModel::<D>::NV);
                zero.t = state.t;
                zero.kappa = state.kappa;
                let mut f = vec![0.0; n];
                f[d] = 1.0;
                // from rest: the displacement is the increment
                slot.insert(solver.linear_increment(model, base, &zero, h, &f)?);
            }
        }
        // next = x0 + Σ_d coef[d]·z_d over the distinct dofs d of the loads
        // and of the rows' force terms: one pass over each response however
        // many rows share its dof (a 2D stick contact has two rows of two
        // terms each on the same two dofs)
        let mut coef: std::collections::BTreeMap<usize, f64> = Default::default();
        for &(d, f) in loads {
            *coef.entry(d).or_insert(0.0) += f;
        }
        let m = rows.len();
        let mut lam_out = Vec::new();
        if m > 0 {
            let same_rows = self.schur.as_ref().is_some_and(|(terms, forces, _)| {
                terms.len() == m
                    && terms.iter().zip(rows).all(|(a, (b, _))| a == b)
                    && forces.len() == row_forces.len()
                    && forces.iter().zip(row_forces).all(|(a, b)| a == b)
            });
            if !same_rows {
                let mut sm = nalgebra::DMatrix::<f64>::zeros(m, m);
                for j in 0..m {
                    // the responses of row j's force terms, looked up once
                    let tj: Vec<(&[f64], f64)> = force_terms(j)
                        .iter()
                        .map(|&(dj, cj)| (self.resp[&dj].0.as_slice(), cj))
                        .collect();
                    for (i, (ti, _)) in rows.iter().enumerate() {
                        let mut s = 0.0;
                        for &(zu, cj) in &tj {
                            for &(di, ci) in ti {
                                s += ci * cj * zu[di];
                            }
                        }
                        sm[(i, j)] = s;
                    }
                }
                let chol = if symmetric {
                    sm.clone().cholesky()
                } else {
                    None
                };
                let factor = match chol {
                    Some(c) => SchurFactor::Cholesky(c),
                    None => SchurFactor::Lu(sm.lu()),
                };
                self.schur = Some((
                    rows.iter().map(|(t, _)| t.clone()).collect(),
                    row_forces.to_vec(),
                    factor,
                ));
            }
            let mut rhs = nalgebra::DVector::<f64>::zeros(m);
            // the rows' values after the loads alone
            for (i, (ti, b)) in rows.iter().enumerate() {
                let mut a = 0.0;
                for &(di, ci) in ti {
                    let mut u = state.u[di] + du0[di];
                    for (&d, &f) in &coef {
                        u += f * self.resp[&d].0[di];
                    }
                    a += ci * u;
                }
                rhs[i] = b - a;
            }
            let lam = self
                .schur
                .as_ref()
                .expect("factorized above")
                .2
                .solve(&rhs)
                .ok_or(LinalgError::Factorization(
                    "singular contact Schur complement (a node constrained twice?)".into(),
                ))?;
            for j in 0..m {
                for &(dj, cj) in force_terms(j) {
                    *coef.entry(dj).or_insert(0.0) += lam[j] * cj;
                }
            }
            lam_out = lam.iter().copied().collect();
        }
        // displacements superpose; velocities and branch stresses are
        // linear in Δu, so they are rebuilt once from the total Δu
        // (fem::implicit::linear_state_after) rather than superposed per
        // response
        let mut du = du0.to_vec();
        let mut mult = m0.to_vec();
        for (d, &l) in &coef {
            let (zu, zm) = &self.resp[d];
            for (a, b) in du.iter_mut().zip(zu) {
                *a += l * b;
            }
            for (a, b) in mult.iter_mut().zip(zm) {
                *a += l * b;
            }
        }
        let next = linear_state_after(model, state, &du, h);
        Ok((next, mult, lam_out))
    }
}
