//! Contact laws: what a touching node does relative to the instrument.
//!
//! The seam for further laws (Coulomb friction): the engine asks the law
//! for the rows of a new contact and whether an existing contact is kept.

use serde::{Deserialize, Serialize};

/// The contact law of an instrument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactLaw {
    /// Sticking contact (thesis 4.2.1.2, the ω → ∞ limit of Eq. 4.4): the
    /// touched node follows its touched point q of the instrument in every
    /// component, u_P(t) = p(t) + R(t) q − X_P, until the contact force
    /// becomes adhesive (F·n < −release_force), when it is released
    /// (4.2.1.3). Default, and the only law implemented so far.
    #[default]
    Stick,
}

impl ContactLaw {
    /// Whether a contact under this law with force `f_dot_n` (N, the
    /// contact force on the object along the outward instrument normal) is
    /// kept for the next pass.
    pub fn keeps(self, f_dot_n: f64, release_force: f64) -> bool {
        match self {
            ContactLaw::Stick => f_dot_n >= -release_force,
        }
    }
}
