//! Contact with rigid instruments, layered objects and narrow-area contact
//! with remeshing (thesis chapter 4), 2D.
//!
//! * [`instrument`]: rigid convex instruments (parry shapes) on scripted
//!   paths; the signed-area contact test (Eq. 4.3) and boundary projection.
//! * [`geometry`]: Eq. 4.3, boundary extraction, point location.
//! * [`layers`]: layered objects, separate meshes + interface constraint
//!   (Eqs. 4.1, 4.2) or one mesh with per-element materials.
//! * [`remesh`]: remeshing with contact points inserted and state transfer
//!   (4.2.2).
//!
//! * [`geometry3d`], [`instrument3d`]: the 3D counterparts (signed-volume
//!   inside test against the instrument's tetrahedra, exact projection on
//!   its hull, 3D paths).
//!
//! The time loops using them are [`crate::scene`] (2D) and
//! [`crate::scene::run3d`] (3D).

pub mod contacts;
pub mod friction;
pub mod geometry;
pub mod instrument;
pub mod kappa;
pub mod law;
pub mod layers;
pub mod motion;
pub mod remesh;
pub mod shape;

pub use instrument::{
    Instrument, InstrumentError, InstrumentPath, InstrumentShape, PathSpec, Pose, ShapeSpec,
    Waypoint,
};
pub use layers::{layered_rectangle, Layer, LayerError, LayerMode, LayeredObject};
pub use remesh::{remesh_with_points, RemeshError, RemeshMode, RemeshOptions, Remeshed};

pub mod geometry3d;
pub mod instrument3d;
