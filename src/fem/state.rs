//! Simulation state and per-step reports.

use crate::material::Kappa;

/// State of a rheological FE object at time `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Time (s).
    pub t: f64,
    /// Nodal displacements u (m), `node * D + component`.
    pub u: Vec<f64>,
    /// Nodal velocities v = u̇ (m/s).
    pub v: Vec<f64>,
    /// Maxwell-branch stresses σ_i per element (Pa), Voigt form,
    /// index `(e * 2 + i) * NV + k`.
    pub branch: Vec<f64>,
    /// Dual-moduli switch κ.
    pub kappa: Kappa,
}

impl State {
    /// The undeformed state at rest.
    pub fn rest(n_dofs: usize, n_elements: usize, nv: usize) -> Self {
        Self {
            t: 0.0,
            u: vec![0.0; n_dofs],
            v: vec![0.0; n_dofs],
            branch: vec![0.0; n_elements * 2 * nv],
            kappa: Kappa::Loading,
        }
    }
}

/// What a step reports besides the new state.
///
/// For the nonlinear implicit step the Newton fields describe the returned
/// iterate exactly. When the iteration stops at
/// [`super::NewtonOptions::max_iter`] without meeting its tolerance, the
/// solver still returns `Ok` with the last iterate and
/// `newton_converged = false`; a driver should then report e.g.
/// "Newton did not converge at t = {t} s (residual {newton_residual} N,
/// correction {newton_correction} m > tolerance {newton_tolerance} m)".
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport {
    /// Lagrange multipliers ℓ of the constraint rows (N): the force each
    /// constraint applies to the object along its row.
    pub multipliers: Vec<f64>,
    /// Newton iterations of an implicit step with a nonlinear strain measure
    /// (0 for the linear Cauchy step and for RK4).
    pub newton_iterations: usize,
    /// False if the Newton iteration stopped at its iteration limit (or on a
    /// non-finite correction) without meeting its tolerance; the state is
    /// then the last iterate.
    pub newton_converged: bool,
    /// ∞-norm of the momentum residual r = M(Δu − h v_n)/h² − f_int(u_{n+1})
    /// − f_ext − Aᵀℓ (N) at the returned state and multipliers, evaluated
    /// after the last correction (nonlinear implicit step; 0 for the linear
    /// Cauchy step, which is one direct solve, and for RK4).
    pub newton_residual: f64,
    /// ∞-norm of the last Newton correction δ (m); NaN if it was not finite,
    /// 0 when there was no iteration.
    pub newton_correction: f64,
    /// The tolerance rtol · ‖Δu‖∞ + atol (m) the error estimate of the last
    /// iteration was compared with (0 when there was no iteration).
    pub newton_tolerance: f64,
    /// Matrix factorizations performed during this step (0 when every
    /// matrix came from the caches).
    pub factorizations: usize,
}

impl Default for StepReport {
    fn default() -> Self {
        Self {
            multipliers: Vec::new(),
            newton_iterations: 0,
            newton_converged: true,
            newton_residual: 0.0,
            newton_correction: 0.0,
            newton_tolerance: 0.0,
            factorizations: 0,
        }
    }
}
