//! Robot hands from URDF: the kinematic tree ([`model`]), its loader
//! ([`load`], with [`resolve`] for `package://` and [`mesh`] for STL/OBJ
//! hulls), forward kinematics, the JSON of `rheograsp hand` ([`json`],
//! [`cli`]), grasp dynamics on a rapier multibody or ideal position
//! control ([`sim`]), and plane sections of finger shapes for 2D objects
//! ([`slice`]).
//!
//! Shipped hands: `urdf/parallel_gripper.urdf` (two prismatic fingers,
//! 0–40 mm each, right a mimic of left, 70 N grip) and
//! `urdf/three_finger_hand.urdf` (three fingers of two revolute phalanges
//! in one plane: two 80 mm side fingers 120 mm apart and a 55 mm middle
//! finger between them, so that the side fingertips reach the flanks of a
//! dome whose top the middle one presses, as in thesis Fig. 4.3).

pub mod cli;
pub mod error;
pub mod json;
pub mod load;
pub mod mesh;
pub mod model;
pub mod resolve;
pub mod sim;
pub mod slice;

pub use error::HandError;
pub use load::{load_urdf_file, load_urdf_str, LoadOptions};
pub use model::{Collision, CollisionShape, HandModel, Joint, JointKind, JointLimits, Link, Mimic};
pub use resolve::PackageResolver;
pub use sim::{HandInputs, HandSim, HandSimOptions, HandState, SimMode, Wrench};
pub use slice::{slice_shape, SliceOptions, SlicePlane};
