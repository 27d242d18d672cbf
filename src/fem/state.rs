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
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport {
    /// Lagrange multipliers ℓ of the constraint rows (N): the force each
    /// constraint applies to the object along its row.
    pub multipliers: Vec<f64>,
    /// Newton iterations of an implicit step with a nonlinear strain measure
    /// (0 for the linear Cauchy step and for RK4).
    pub newton_iterations: usize,
    /// False if the Newton iteration stopped at its iteration limit without
    /// meeting its tolerance (the state is then the last iterate).
    pub newton_converged: bool,
}

impl Default for StepReport {
    fn default() -> Self {
        Self {
            multipliers: Vec::new(),
            newton_iterations: 0,
            newton_converged: true,
        }
    }
}
