//! Contacts between object nodes and instruments, and their events.

use nalgebra::SVector;

/// One node in contact.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact<const D: usize> {
    pub node: usize,
    pub instrument: usize,
    /// Touched point and outward normal in the instrument frame I.
    pub q: SVector<f64, D>,
    pub n: SVector<f64, D>,
    /// Time the contact started (s).
    pub onset: f64,
}

/// Onset or loss.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactEventKind {
    Onset,
    Loss,
}

/// A contact event of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    pub t: f64,
    pub node: usize,
    pub instrument: usize,
    pub kind: ContactEventKind,
}

/// One remeshing event (2D narrow-area contact, 4.2.2).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RemeshEvent {
    pub t: f64,
    pub instrument: String,
    pub inserted: usize,
    pub nodes_before: usize,
    pub nodes_after: usize,
    /// Wall time of the remesh + transfer + model rebuild (s).
    pub wall_time: f64,
}
