#![allow(clippy::needless_range_loop)] // index loops mirror the math of the FE formulas
//! rheograsp: rheological objects (clay, dough, Japanese sweets, tofu) as
//! finite-element models with the parallel five-element rheology of
//! Z. Wang's thesis *Modeling and parameter estimation of rheological objects
//! for simultaneous reproduction of force and deformation* (2010).
//!
//! The physics modules (`rheology`, `material`, `mesh`, `fem`, `trial`) know
//! nothing of any middleware; a simulation step is an explicit function of
//! state, parameters and inputs.

#[cfg(feature = "rapier-compare")]
pub mod compare;
pub mod contact;
pub mod estimate;
pub mod fem;
pub mod file_error;
pub mod grasp;
pub mod hand;
pub mod linalg;
pub mod material;
pub mod mesh;
pub mod node;
pub mod output;
pub mod rheology;
pub mod ros;
pub mod scenario;
pub mod scene;
pub mod shm;
pub mod trial;
pub mod world;
