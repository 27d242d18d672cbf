//! Contacts between object nodes and instruments, and their events.

use nalgebra::SVector;

/// Whether a contact holds its node on the anchor point or lets it slide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StickSlip {
    /// D rows: the node follows its anchor point q (thesis 4.2.1.2).
    #[default]
    Stick,
    /// One normal row n·(x_node − x_anchor) = 0 plus the Coulomb force
    /// μ f_n against the slip (Coulomb law only).
    Slip,
}

/// One node in contact.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact<const D: usize> {
    pub node: usize,
    pub instrument: usize,
    /// Touched point (the anchor) and outward normal in the instrument
    /// frame I. A slipping contact's anchor moves to where its node is at
    /// the end of each step (projected onto the instrument surface).
    pub q: SVector<f64, D>,
    pub n: SVector<f64, D>,
    /// Time the contact started (s).
    pub onset: f64,
    /// Stick or slip (always stick under [`super::law::ContactLaw::Stick`]).
    pub mode: StickSlip,
    /// Friction force on the object node while slipping (N, world frame,
    /// tangential, |·| = μ f_n); zero while sticking.
    pub friction: SVector<f64, D>,
    /// Unit direction (world) of the node's last slip relative to the
    /// instrument surface; zero before the first slip.
    pub slip_dir: SVector<f64, D>,
    /// Slip → stick switches of the contact in the current step (bounds
    /// stick–slip chatter within a step).
    pub(crate) restuck: u8,
}

impl<const D: usize> Contact<D> {
    /// A new sticking contact at anchor q (normal n, instrument frame).
    pub fn stick(
        node: usize,
        instrument: usize,
        q: SVector<f64, D>,
        n: SVector<f64, D>,
        onset: f64,
    ) -> Self {
        Self {
            node,
            instrument,
            q,
            n,
            onset,
            mode: StickSlip::Stick,
            friction: SVector::zeros(),
            slip_dir: SVector::zeros(),
            restuck: 0,
        }
    }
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
    /// Wall time of the whole event (s): locating the instrument vertices
    /// in the deformed mesh, the remesh, the state transfer, the contacts
    /// carried over.
    pub wall_time: f64,
    /// Wall time of the remesh and state transfer alone (s), the span the
    /// pre-`World` scene driver timed.
    pub remesh_time: f64,
}
