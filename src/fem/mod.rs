//! Finite-element model of a rheological object (thesis chapter 3), generic
//! over dimension: linear triangles in 2D, linear tetrahedra in 3D.
//!
//! Internal variables are kept per element (the branch stresses σ_i of the two
//! Maxwell branches, σ̇_i + E_i/c_i σ_i = E_i D̂ ε̇), which for a uniform object
//! gives exactly the thesis's nodal-force formulation (Eq. 3.25:
//! F_i = −Σ_e V_e B_eᵀ σ_i,e and J-matrix form) and also allows per-element
//! materials (layers) and other strain measures.

pub mod constraints;
pub mod element;
pub mod explicit;
pub mod implicit;
pub mod model;
pub mod state;
pub mod strain;
pub mod voigt;

pub use constraints::{ConstraintRow, ConstraintSet, Trajectory};
pub use element::ElementData;
pub use explicit::Rk4Solver;
pub(crate) use implicit::linear_state_after;
pub use implicit::{ImplicitSolver, NewtonOptions};
pub use model::{FeModel, MassLumping, ModelError, ModelOptions, StrainMeasure};
pub use state::{State, StepReport};
pub use strain::{polar_rotation, Kinematics};
