//! Explicit classical Runge–Kutta (RK4) integration of the thesis's
//! differential-algebraic system (Eqs. 3.25, 3.27, 3.28; 3D form below 3.37),
//! the reference method of the thesis.
//!
//! State y = (u, v, σ_1, σ_2) per element. Derivatives:
//!   u̇ = v,   σ̇_i = E_i D̂ B v − σ_i/τ_i   (τ_i = (κα_i + c_i)/E_i, Eq. 3.58),
//!   M v̇ = −Σ_e V_e B_eᵀ (σ_1 + σ_2 + c3 D̂ B v) + f_ext + Aᵀℓ,
//! with ℓ from the constraint stabilization method (Baumgarte):
//!   A v̇ = b̈ − 2ω (A v − ḃ) − ω² (A u − b),
//! solved together as the KKT system [M Aᵀ; A 0][v̇; −ℓ] = [f; rhs].
//! With a nonlinear strain measure ([`super::strain`]) the rate is
//! Ė = sym(Gᵀ Ḟ) instead of B v and the force uses G σ (G = F for Green,
//! R for co-rotational).
//! The step must resolve the fastest modes (ω, c3/mass, stiffness/mass):
//! [`Rk4Solver::stable_step`] estimates a safe step.

#![allow(clippy::needless_range_loop)]

use super::constraints::ConstraintSet;
use super::model::FeModel;
use super::state::{State, StepReport};
use crate::linalg::{LinalgError, SparseLu, Triplets};
use crate::material::Kappa;
use std::sync::Arc;

/// RK4 with constraint stabilization; caches the KKT factorization per
/// constraint pattern.
pub struct Rk4Solver {
    /// Baumgarte angular frequency ω (1/s), > 0; thesis and default: 2000.
    pub omega: f64,
    cache: Option<(u64, Arc<SparseLu>)>,
}

const _: fn() = || {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Rk4Solver>();
};

impl Default for Rk4Solver {
    fn default() -> Self {
        Self::new(2000.0)
    }
}

struct Deriv {
    du: Vec<f64>,
    dv: Vec<f64>,
    dsig: Vec<f64>,
    lambda: Vec<f64>,
}

impl Rk4Solver {
    pub fn new(omega: f64) -> Self {
        Self { omega, cache: None }
    }

    fn kkt<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
    ) -> Result<Arc<SparseLu>, LinalgError> {
        if let Some((id, lu)) = &self.cache {
            if *id == cons.pattern_id() {
                return Ok(lu.clone());
            }
        }
        let n = model.n_dofs();
        let m = cons.len();
        let mut t = Triplets::new(n + m, n + m);
        model.push_mass(&mut t, 1.0);
        for (r, row) in cons.rows.iter().enumerate() {
            for &(d, c) in &row.terms {
                t.push(d, n + r, c);
                t.push(n + r, d, c);
            }
        }
        let lu = Arc::new(SparseLu::factor(&t)?);
        self.cache = Some((cons.pattern_id(), lu.clone()));
        Ok(lu)
    }

    #[allow(clippy::too_many_arguments)]
    fn deriv<const D: usize>(
        &self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        lu: &SparseLu,
        t: f64,
        u: &[f64],
        v: &[f64],
        sig: &[f64],
        kappa: Kappa,
        f_ext: &[f64],
    ) -> Deriv {
        let nv = FeModel::<D>::NV;
        let n = model.n_dofs();
        let m = cons.len();
        let mut rhs = vec![0.0; n + m];
        rhs[..n].copy_from_slice(f_ext);
        let mut dsig = vec![0.0; sig.len()];
        let mut rate = vec![0.0; nv];
        let mut drate = vec![0.0; nv];
        let mut total = vec![0.0; nv];
        let measure = model.options.strain;
        for (e, el) in model.elements.iter().enumerate() {
            let mat = &model.materials[el.region];
            let ee = mat.branch_moduli();
            let cc = mat.branch_viscosities(kappa);
            let frame = if measure.is_linear() {
                el.cauchy_strain(v, &mut rate);
                None
            } else {
                let kin = el.kinematics(measure, u);
                el.strain_rate(&kin.g, v, &mut rate);
                Some(kin.g)
            };
            model.dhat_mul(el.region, &rate, &mut drate);
            for k in 0..nv {
                total[k] = mat.c3 * drate[k];
            }
            for i in 0..2 {
                let base = (e * 2 + i) * nv;
                let inv_tau = ee[i] / cc[i];
                for k in 0..nv {
                    let s = sig[base + k];
                    dsig[base + k] = ee[i] * drate[k] - inv_tau * s;
                    total[k] += s;
                }
            }
            match frame {
                None => el.add_bt_sigma(&total, -1.0, &mut rhs[..n]),
                Some(g) => el.add_g_sigma(&g, &total, -1.0, &mut rhs[..n]),
            }
        }
        let w = self.omega;
        for (r, row) in cons.rows.iter().enumerate() {
            let [b, db, ddb] = row.target.eval(t);
            let au: f64 = row.terms.iter().map(|&(d, c)| c * u[d]).sum();
            let av: f64 = row.terms.iter().map(|&(d, c)| c * v[d]).sum();
            rhs[n + r] = ddb - 2.0 * w * (av - db) - w * w * (au - b);
        }
        lu.solve_in_place(&mut rhs);
        let lambda = rhs[n..].iter().map(|y| -y).collect();
        rhs.truncate(n);
        Deriv {
            du: v.to_vec(),
            dv: rhs,
            dsig,
            lambda,
        }
    }

    /// The constraint forces ℓ (N) at the given state, without stepping.
    pub fn multipliers<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        f_ext: &[f64],
    ) -> Result<Vec<f64>, LinalgError> {
        let lu = self.kkt(model, cons)?;
        Ok(self
            .deriv(
                model,
                cons,
                &lu,
                state.t,
                &state.u,
                &state.v,
                &state.branch,
                state.kappa,
                f_ext,
            )
            .lambda)
    }

    /// One RK4 step of length `h` (s). The report's multipliers are those at
    /// the end of the step.
    pub fn step<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        h: f64,
        f_ext: &[f64],
    ) -> Result<(State, StepReport), LinalgError> {
        let lu = self.kkt(model, cons)?;
        let k = state.kappa;
        let t = state.t;
        let axpy = |x: &[f64], a: f64, y: &[f64]| -> Vec<f64> {
            x.iter().zip(y).map(|(x, y)| x + a * y).collect()
        };
        let d1 = self.deriv(
            model,
            cons,
            &lu,
            t,
            &state.u,
            &state.v,
            &state.branch,
            k,
            f_ext,
        );
        let (u2, v2, s2) = (
            axpy(&state.u, 0.5 * h, &d1.du),
            axpy(&state.v, 0.5 * h, &d1.dv),
            axpy(&state.branch, 0.5 * h, &d1.dsig),
        );
        let d2 = self.deriv(model, cons, &lu, t + 0.5 * h, &u2, &v2, &s2, k, f_ext);
        let (u3, v3, s3) = (
            axpy(&state.u, 0.5 * h, &d2.du),
            axpy(&state.v, 0.5 * h, &d2.dv),
            axpy(&state.branch, 0.5 * h, &d2.dsig),
        );
        let d3 = self.deriv(model, cons, &lu, t + 0.5 * h, &u3, &v3, &s3, k, f_ext);
        let (u4, v4, s4) = (
            axpy(&state.u, h, &d3.du),
            axpy(&state.v, h, &d3.dv),
            axpy(&state.branch, h, &d3.dsig),
        );
        let d4 = self.deriv(model, cons, &lu, t + h, &u4, &v4, &s4, k, f_ext);
        let comb = |x: &[f64], a: &[f64], b: &[f64], c: &[f64], d: &[f64]| -> Vec<f64> {
            (0..x.len())
                .map(|i| x[i] + h / 6.0 * (a[i] + 2.0 * b[i] + 2.0 * c[i] + d[i]))
                .collect()
        };
        let next = State {
            t: t + h,
            u: comb(&state.u, &d1.du, &d2.du, &d3.du, &d4.du),
            v: comb(&state.v, &d1.dv, &d2.dv, &d3.dv, &d4.dv),
            branch: comb(&state.branch, &d1.dsig, &d2.dsig, &d3.dsig, &d4.dsig),
            kappa: k,
        };
        let end = self.deriv(
            model,
            cons,
            &lu,
            next.t,
            &next.u,
            &next.v,
            &next.branch,
            k,
            f_ext,
        );
        Ok((
            next,
            StepReport {
                multipliers: end.lambda,
                ..StepReport::default()
            },
        ))
    }

    /// A step size (s) inside RK4's stability region for this model:
    /// `2 / ρ`, with ρ bounding the spectral radius of the linearized system
    /// by ω (constraint poles at −ω), the dashpot rate c3 λ_max, the fastest
    /// branch relaxation 1/τ and the elastic frequency √(ΣE λ_max)
    /// (λ_max of M⁻¹K̂ from power iteration, an upper bound of the
    /// constrained one).
    pub fn stable_step<const D: usize>(&self, model: &FeModel<D>, kappa: Kappa) -> f64 {
        let n = model.n_dofs();
        let mut t = Triplets::new(n, n);
        model.push_stiffness(&mut t, |_| 1.0);
        let k = t.to_csr();
        let mut x: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64 * 0.1).collect();
        let mut y = vec![0.0; n];
        let mut lam = 0.0;
        for _ in 0..60 {
            k.mul_vec(&x, &mut y);
            for i in 0..n {
                y[i] /= model.mass_diag[i];
            }
            let norm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm == 0.0 {
                break;
            }
            lam = norm / x.iter().map(|v| v * v).sum::<f64>().sqrt();
            for i in 0..n {
                x[i] = y[i] / norm;
            }
        }
        let lam = 1.2 * lam; // power iteration approaches from below
        let mut rho = self.omega;
        for m in &model.materials {
            let e = m.branch_moduli();
            let c = m.branch_viscosities(kappa);
            let elastic = ((e[0] + e[1]) * lam).sqrt();
            let relax = (e[0] / c[0]).max(e[1] / c[1]);
            rho = rho.max(m.c3 * lam + elastic + relax);
        }
        // consistent mass makes the system stiffer than the lumped estimate
        let factor = if model.mass_consistent.is_some() {
            0.5
        } else {
            1.0
        };
        factor * 2.0 / rho
    }
}
