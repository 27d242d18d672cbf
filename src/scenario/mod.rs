//! Scenarios: what drives a [`crate::world::World`] — the push–hold–release
//! protocol of the trials ([`protocol`]), the contact scenes in 2D and 3D
//! ([`scene`]) and the strain-measure studies of thesis 3.2.3 ([`study`]).
//! Each builds a world, steps it with the one clock
//! ([`crate::world::clock`]) and records what its outputs need; an
//! [`observe::ScenarioObserver`] can watch every step (the ROS 2 bags).

pub mod observe;
pub mod protocol;
pub mod scene;
pub mod study;
