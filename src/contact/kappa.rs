//! κ switching by contact (thesis Eq. 4.5): the dual-moduli viscous
//! elements use c + α while the object is being loaded (κ = +1) and c − α
//! after it is released (κ = −1).

use serde::{Deserialize, Serialize};

/// When κ switches to −1 (Eq. 4.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KappaRule {
    /// Eq. 4.5: κ = −1 once every contact with a κ-driving instrument is
    /// lost (default).
    #[default]
    AllLost,
    /// κ = −1 as soon as every κ-driving contact is being unloaded — its
    /// instrument point moves away from the object (v·n < 0) — or lost. This
    /// is what the thesis's one-step-lagged detection does in effect: there
    /// the contact flags drop as soon as the instrument starts to retract.
    Unloading,
}

/// Who switches κ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KappaControl {
    /// The contacts, by the rule (scenes).
    Contact(KappaRule),
    /// The driver, with [`crate::world::World::set_kappa`] (protocol
    /// trials: at release; or `switching = false`).
    Manual,
}

/// κ switch state of a world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KappaState {
    /// Whether a κ-driving contact has existed.
    pub had_driving_contact: bool,
    /// Time of the last switch to −1.
    pub switch_time: Option<f64>,
    /// Number of switches.
    pub switches: usize,
}
