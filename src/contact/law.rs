//! Contact laws: what a touching node does relative to the instrument, per
//! instrument (the instrument–object pair).
//!
//! One type, [`ContactLaw`], for the thesis's sticking contact and Coulomb
//! friction; the decision for one contact (stick / slip / release) is
//! [`crate::contact::friction::classify`], the engine that applies it is
//! [`crate::world::World::step`] (see the `world` module docs for the
//! stick–slip scheme).
//!
//! In a scene file the law is the optional field `friction` of an
//! instrument: a number μ ≥ 0 (finite) or the string `"stick"` (default).

use serde::{Deserialize, Serialize};

/// The contact law of an instrument–object pair.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ContactLaw {
    /// Sticking contact (thesis 4.2.1.2, the ω → ∞ limit of Eq. 4.4): the
    /// touched node follows its touched point q of the instrument in every
    /// component, u_P(t) = p(t) + R(t) q − X_P, until the contact force
    /// becomes adhesive (F·n < −release_force), when it is released
    /// (4.2.1.3). Default; μ = ∞.
    #[default]
    Stick,
    /// Coulomb friction with coefficient `mu` (–), 0 ≤ μ < ∞: the node
    /// sticks while the contact force lies in the cone |f_t| ≤ μ f_n and
    /// slides along the instrument surface with |f_t| = μ f_n, opposing the
    /// slip, outside it. μ = 0 is a frictionless (sliding) contact.
    Coulomb {
        /// Friction coefficient μ (–), finite, ≥ 0.
        mu: f64,
    },
}

/// A contact law that could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContactLawError {
    /// μ negative or NaN.
    #[error("friction coefficient mu must be >= 0 (or \"stick\"), got {0}")]
    BadCoefficient(f64),
}

impl ContactLaw {
    /// The law for a coefficient: `f64::INFINITY` means sticking contact;
    /// negative or NaN is an error.
    pub fn from_mu(mu: f64) -> Result<Self, ContactLawError> {
        if mu.is_nan() || mu < 0.0 {
            return Err(ContactLawError::BadCoefficient(mu));
        }
        Ok(if mu.is_infinite() {
            ContactLaw::Stick
        } else {
            ContactLaw::Coulomb { mu }
        })
    }

    /// μ (∞ for sticking contact).
    pub fn mu(&self) -> f64 {
        match *self {
            ContactLaw::Stick => f64::INFINITY,
            ContactLaw::Coulomb { mu } => mu,
        }
    }

    /// True for [`ContactLaw::Stick`].
    pub fn is_stick(&self) -> bool {
        matches!(self, ContactLaw::Stick)
    }

    /// Checks μ (finite, ≥ 0 for Coulomb).
    pub fn validate(&self) -> Result<(), ContactLawError> {
        match *self {
            ContactLaw::Stick => Ok(()),
            ContactLaw::Coulomb { mu } if mu.is_finite() && mu >= 0.0 => Ok(()),
            ContactLaw::Coulomb { mu } => Err(ContactLawError::BadCoefficient(mu)),
        }
    }

    /// Whether a contact under this law with force `f_dot_n` (N, the
    /// contact force on the object along the outward instrument normal) is
    /// kept for the next pass (4.2.1.3; the same for every law).
    pub fn keeps(self, f_dot_n: f64, release_force: f64) -> bool {
        f_dot_n >= -release_force
    }
}

/// Serialized as in scene files: a number (μ) or `"stick"`.
impl Serialize for ContactLaw {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match *self {
            ContactLaw::Stick => s.serialize_str("stick"),
            ContactLaw::Coulomb { mu } => s.serialize_f64(mu),
        }
    }
}

impl<'de> Deserialize<'de> for ContactLaw {
    fn deserialize<De: serde::Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = ContactLaw;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a friction coefficient mu >= 0 (finite) or \"stick\"")
            }
            fn visit_f64<E: serde::de::Error>(self, mu: f64) -> Result<ContactLaw, E> {
                if mu.is_finite() && mu >= 0.0 {
                    Ok(ContactLaw::Coulomb { mu })
                } else {
                    Err(E::custom(format!(
                        "friction coefficient mu must be finite and >= 0 (or \"stick\"), got {mu}"
                    )))
                }
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<ContactLaw, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<ContactLaw, E> {
                self.visit_f64(v as f64)
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ContactLaw, E> {
                match v {
                    "stick" => Ok(ContactLaw::Stick),
                    other => Err(E::custom(format!(
                        "expected a friction coefficient mu >= 0 or \"stick\", got \"{other}\""
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize, Serialize)]
    struct T {
        friction: ContactLaw,
    }

    #[test]
    fn parses_numbers_and_stick() {
        let t: T = toml::from_str("friction = 0.4").unwrap();
        assert_eq!(t.friction, ContactLaw::Coulomb { mu: 0.4 });
        let t: T = toml::from_str("friction = 1").unwrap();
        assert_eq!(t.friction, ContactLaw::Coulomb { mu: 1.0 });
        let t: T = toml::from_str("friction = \"stick\"").unwrap();
        assert_eq!(t.friction, ContactLaw::Stick);
        for bad in [
            "friction = -0.1",
            "friction = \"slip\"",
            "friction = nan",
            "friction = inf",
        ] {
            let e = toml::from_str::<T>(bad).err().unwrap().to_string();
            assert!(e.contains("friction"), "{bad}: {e}");
        }
        let back = toml::to_string(&T {
            friction: ContactLaw::Coulomb { mu: 0.25 },
        })
        .unwrap();
        assert_eq!(back.trim(), "friction = 0.25");
    }

    #[test]
    fn mu_parsing() {
        assert_eq!(ContactLaw::from_mu(f64::INFINITY), Ok(ContactLaw::Stick));
        assert_eq!(
            ContactLaw::from_mu(0.4),
            Ok(ContactLaw::Coulomb { mu: 0.4 })
        );
        assert!(ContactLaw::from_mu(-0.1).is_err());
        assert!(ContactLaw::from_mu(f64::NAN).is_err());
        assert_eq!(ContactLaw::default().mu(), f64::INFINITY);
        assert!(ContactLaw::Coulomb { mu: f64::INFINITY }
            .validate()
            .is_err());
        assert!(ContactLaw::Coulomb { mu: 0.0 }.validate().is_ok());
    }
}
