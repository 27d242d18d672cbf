//! Contact laws for a node touching a rigid instrument: the thesis's
//! sticking contact (4.2.1.2, Eq. 4.4 in the limit ω → ∞) and Coulomb
//! friction with a coefficient per instrument–object pair (the law type is
//! [`ContactLaw`], one per instrument).
//!
//! A contact carries the force `f` the instrument exerts on the object node
//! (the Lagrange multipliers of its rows) and the outward unit normal `n` of
//! the instrument at the touched point (it points into the object). Split
//!
//! ```text
//! f_n = f · n            (≥ 0 while the instrument presses)
//! f_t = f − f_n n        (tangential part)
//! ```
//!
//! * **stick** (`μ = ∞`, the thesis): all `D` rows hold the node on the
//!   instrument point; any `f_t` is admissible.
//! * **Coulomb** (`μ` finite): the node sticks while `|f_t| ≤ μ f_n` (inside
//!   the friction cone). Outside it the node slips: only the normal row is
//!   kept, and the tangential force is returned to the cone along the trial
//!   direction (the return mapping of rate-independent plasticity),
//!   `f_t = μ f_n · f_t,trial / |f_t,trial|`, which opposes the slip the
//!   trial force would cause. In a slipping step the driver applies that
//!   force as a load and moves the anchor point with the node.
//! * **release**: `f_n < −release_force` (adhesive) ends the contact
//!   (4.2.1.3), whatever the law.
//!
//! [`classify`] is the decision for one contact; [`slip_direction`] is the
//! unit vector a slipping node moves along. Both are pure functions of the
//! force and the normal, so the same code serves 2D and 3D contact.

use nalgebra::SVector;

pub use super::law::{ContactLaw, ContactLawError};

/// What one contact does in the next solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactMode<const D: usize> {
    /// All `D` rows: the node follows its anchor point.
    Stick,
    /// Normal row only, plus the tangential force `force` (on the object
    /// node, N) applied as a load: the node slides along the surface.
    Slip {
        /// Tangential force on the node, on the cone: |force| = μ f_n.
        force: SVector<f64, D>,
    },
    /// The contact ends (adhesive force).
    Release,
}

/// Normal and tangential parts of a contact force: `(f_n, f_t)` with
/// `f_n = f·n` and `f_t = f − f_n n`; `n` must be a unit vector.
pub fn split<const D: usize>(f: &SVector<f64, D>, n: &SVector<f64, D>) -> (f64, SVector<f64, D>) {
    let f_n = f.dot(n);
    (f_n, f - n * f_n)
}

/// Decide stick, slip or release for a contact whose rows carried the force
/// `f` (instrument on object) with outward instrument normal `n` (unit).
///
/// `release_force` (N, ≥ 0) is the adhesion the contact tolerates before it
/// is released (4.2.1.3). Inside the cone (|f_t| ≤ μ f_n, with a relative
/// tolerance of 1e-12 so that a contact exactly on the cone sticks) the
/// contact sticks; outside it slips with the returned force of the module
/// docs.
pub fn classify<const D: usize>(
    law: ContactLaw,
    f: &SVector<f64, D>,
    n: &SVector<f64, D>,
    release_force: f64,
) -> ContactMode<D> {
    let (f_n, f_t) = split(f, n);
    if f_n < -release_force {
        return ContactMode::Release;
    }
    match law {
        ContactLaw::Stick => ContactMode::Stick,
        ContactLaw::Coulomb { mu } => {
            let limit = mu * f_n.max(0.0);
            let ft = f_t.norm();
            if ft <= limit * (1.0 + 1e-12) {
                ContactMode::Stick
            } else {
                ContactMode::Slip {
                    force: f_t * (limit / ft),
                }
            }
        }
    }
}

/// The unit direction a slipping node moves along the surface: opposite to
/// the friction force on it (friction opposes the slip). `None` for a zero
/// tangential force.
pub fn slip_direction<const D: usize>(friction_force: &SVector<f64, D>) -> Option<SVector<f64, D>> {
    let norm = friction_force.norm();
    (norm > 0.0).then(|| -friction_force / norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector2, Vector3};

    #[test]
    fn stick_law_never_slips() {
        let n = Vector2::new(0.0, 1.0);
        let f = Vector2::new(1e6, 1.0);
        assert_eq!(classify(ContactLaw::Stick, &f, &n, 0.0), ContactMode::Stick);
    }

    #[test]
    fn cone_boundary_in_3d() {
        let n = Vector3::new(0.0, 0.0, 1.0);
        let law = ContactLaw::Coulomb { mu: 0.5 };
        // |f_t| = 0.5 = μ f_n: on the cone, sticks.
        let on = Vector3::new(0.3, 0.4, 1.0);
        assert_eq!(classify(law, &on, &n, 0.0), ContactMode::Stick);
        // slightly outside: slips with |f_t| = μ f_n along the trial direction
        let out = Vector3::new(0.6, 0.8, 1.0);
        match classify(law, &out, &n, 0.0) {
            ContactMode::Slip { force } => {
                assert!((force.norm() - 0.5).abs() < 1e-15);
                assert!((force.normalize() - Vector3::new(0.6, 0.8, 0.0)).norm() < 1e-15);
                assert!(force.dot(&n).abs() < 1e-15);
            }
            m => panic!("expected slip, got {m:?}"),
        }
    }

    #[test]
    fn adhesion_releases_whatever_the_law() {
        let n = Vector2::new(1.0, 0.0);
        let f = Vector2::new(-0.2, 0.0);
        for law in [ContactLaw::Stick, ContactLaw::Coulomb { mu: 0.3 }] {
            assert_eq!(classify(law, &f, &n, 0.1), ContactMode::Release);
            assert_ne!(classify(law, &f, &n, 0.3), ContactMode::Release);
        }
    }

    #[test]
    fn slip_opposes_friction() {
        let d = slip_direction(&Vector2::new(-2.0, 0.0)).unwrap();
        assert_eq!(d, Vector2::new(1.0, 0.0));
        assert!(slip_direction(&Vector2::<f64>::zeros()).is_none());
    }
}
