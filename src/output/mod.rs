//! Output writers: plots, VTK.

pub mod atomic;
pub mod plot;
pub mod vtk;
