//! Contact rows by superposition on the base system (fixed bottom, layer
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
//! dof d_j (N). This is exactly the KKT solution with the contact rows
//! added. Unit responses are cached per (h, κ, base pattern).

use crate::fem::{ConstraintSet, FeModel, ImplicitSolver, State};
use crate::linalg::LinalgError;
use crate::material::Kappa;
use std::collections::HashMap;

/// Cache of unit responses.
#[derive(Default)]
pub(crate) struct Superposition {
    key: Option<(u64, Kappa, u64)>,
    resp: HashMap<usize, (State, Vec<f64>)>,
}

/// (next state, base multipliers, contact multipliers λ).
pub(crate) type Superposed = (State, Vec<f64>, Vec<f64>);

impl Superposition {
    pub fn reset(&mut self) {
        self.key = None;
        self.resp.clear();
    }

    /// The step with the contact targets `(dof, b(t_{n+1}))` added to the
    /// base step `(x0, m0)`.
    #[allow(clippy::too_many_arguments)]
    pub fn contact_step<const D: usize>(
        &mut self,
        solver: &mut ImplicitSolver,
        model: &FeModel<D>,
        base: &ConstraintSet,
        state: &State,
        x0: &State,
        m0: &[f64],
        targets: &[(usize, f64)],
        h: f64,
    ) -> Result<Superposed, LinalgError> {
        let key = (h.to_bits(), state.kappa, base.pattern_id());
        if self.key != Some(key) {
            self.resp.clear();
            self.key = Some(key);
        }
        let n = model.n_dofs();
        for &(d, _) in targets {
            if let std::collections::hash_map::Entry::Vacant(slot) = self.resp.entry(d) {
                let mut zero = State::rest(n, model.n_elements(), FeModel::<D>::NV);
                zero.t = state.t;
                zero.kappa = state.kappa;
                let mut f = vec![0.0; n];
                f[d] = 1.0;
                let (z, rep) = solver.step(model, base, &zero, h, &f)?;
                slot.insert((z, rep.multipliers));
            }
        }
        let m = targets.len();
        let mut next = x0.clone();
        let mut mult = m0.to_vec();
        if m == 0 {
            return Ok((next, mult, Vec::new()));
        }
        let mut sm = nalgebra::DMatrix::<f64>::zeros(m, m);
        let mut rhs = nalgebra::DVector::<f64>::zeros(m);
        for (j, &(dj, _)) in targets.iter().enumerate() {
            let z = &self.resp[&dj].0;
            for (i, &(di, _)) in targets.iter().enumerate() {
                sm[(i, j)] = z.u[di];
            }
        }
        for (i, &(di, b)) in targets.iter().enumerate() {
            rhs[i] = b - x0.u[di];
        }
        let lam = match sm.clone().cholesky() {
            Some(c) => c.solve(&rhs),
            None => sm.lu().solve(&rhs).ok_or(LinalgError::Factorization(
                "singular contact Schur complement (a node constrained twice?)".into(),
            ))?,
        };
        for (j, &(dj, _)) in targets.iter().enumerate() {
            let (z, zm) = &self.resp[&dj];
            let l = lam[j];
            for k in 0..n {
                next.u[k] += l * z.u[k];
                next.v[k] += l * z.v[k];
            }
            for (a, b) in next.branch.iter_mut().zip(&z.branch) {
                *a += l * b;
            }
            for (a, b) in mult.iter_mut().zip(zm) {
                *a += l * b;
            }
        }
        Ok((next, mult, lam.iter().copied().collect()))
    }
}
