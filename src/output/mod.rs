//! Output writers: plots, VTK.

pub mod plot;
pub mod vtk;
