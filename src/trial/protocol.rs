//! The push–hold–release protocol (thesis 5.1, 6.1): the pusher moves the
//! pushed top nodes down at constant velocity for t_push, holds them for
//! t_hold, then releases them (and κ switches to −1, Eq. 2.31) and the object
//! recovers for t_recover. Bottom nodes are fixed. Both components of the
//! pushed nodes follow the pusher (Eq. 3.27).
//!
//! This module holds the `[protocol]` and `[integrator]` tables; the run is
//! the scenario [`crate::scenario::protocol`] driving a
//! [`crate::world::World`].

use serde::{Deserialize, Serialize};

pub use crate::scenario::protocol::{run_protocol, ProtocolError, ProtocolResult};

/// Which top nodes the pusher drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PushMode {
    /// The whole top edge (face in 3D).
    Top,
    /// A centred segment of `push_width` (a centred strip across the
    /// thickness in 3D).
    Center,
}

/// `[protocol]` of a trial.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ProtocolSpec {
    /// "top" or "center". Required.
    pub push: PushMode,
    /// Width of the pushed segment (m), > 0, only for "center".
    #[serde(default)]
    pub push_width: Option<f64>,
    /// Pusher speed (m/s), > 0. Required.
    pub velocity: f64,
    /// Nominal displacement (m), optional; if given it must agree with
    /// velocity · t_push within 5 % (the thesis's tables agree within 4 %).
    /// The displacement applied is always velocity · t_push.
    #[serde(default)]
    pub displacement: Option<f64>,
    /// Pushing time t_p (s), > 0. Required.
    pub t_push: f64,
    /// Holding time t_h (s), ≥ 0. Required.
    pub t_hold: f64,
    /// Recovery time after release (s), ≥ 0. Required.
    pub t_recover: f64,
}

impl ProtocolSpec {
    /// Displacement actually applied, velocity · t_push (m).
    pub fn applied_displacement(&self) -> f64 {
        self.velocity * self.t_push
    }

    pub fn t_release(&self) -> f64 {
        self.t_push + self.t_hold
    }

    pub fn total_time(&self) -> f64 {
        self.t_push + self.t_hold + self.t_recover
    }

    /// Checks ranges; the error is (field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let pos = |f: &str, v: f64, unit: &str| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err((f.to_string(), format!("must be > 0 {unit}, got {v}")))
            }
        };
        let nonneg = |f: &str, v: f64| {
            if v >= 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err((f.to_string(), format!("must be >= 0 s, got {v}")))
            }
        };
        pos("velocity", self.velocity, "m/s")?;
        pos("t_push", self.t_push, "s")?;
        nonneg("t_hold", self.t_hold)?;
        nonneg("t_recover", self.t_recover)?;
        match (self.push, self.push_width) {
            (PushMode::Center, None) => {
                return Err((
                    "push_width".into(),
                    "required for push = \"center\" (m)".into(),
                ))
            }
            (PushMode::Center, Some(w)) => pos("push_width", w, "m")?,
            (PushMode::Top, _) => {}
        }
        if let Some(d) = self.displacement {
            pos("displacement", d, "m")?;
            let applied = self.applied_displacement();
            if ((applied - d) / d).abs() > 0.05 {
                return Err((
                    "displacement".into(),
                    format!(
                        "{d} m disagrees with velocity * t_push = {applied} m by more than 5 %"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Time integrator choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IntegratorKind {
    /// Backward Euler + exact exponential branch update, exact constraints
    /// (default; large steps).
    #[default]
    Implicit,
    /// Classical Runge–Kutta with constraint stabilization (the thesis's).
    Rk4,
}

/// `[integrator]` of a trial.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSettings {
    /// "implicit" (default) or "rk4".
    #[serde(default)]
    pub name: IntegratorKind,
    /// Largest step (s), > 0. Default: implicit min(0.2, τ_min/10) per phase
    /// (τ = c/E of the active branches); rk4: a stable step estimated from the
    /// model.
    #[serde(default)]
    pub dt: Option<f64>,
    /// Implicit: first step after every phase change (s), > 0, doubled every
    /// two steps up to dt. Default 1e-4.
    #[serde(default = "default_dt_min")]
    pub dt_min: f64,
    /// RK4: Baumgarte angular frequency ω (1/s), > 0. Default 2000 (thesis).
    #[serde(default = "default_omega")]
    pub omega: f64,
}

fn default_dt_min() -> f64 {
    1e-4
}

fn default_omega() -> f64 {
    2000.0
}

impl Default for IntegratorSettings {
    fn default() -> Self {
        Self {
            name: IntegratorKind::Implicit,
            dt: None,
            dt_min: default_dt_min(),
            omega: default_omega(),
        }
    }
}

impl IntegratorSettings {
    pub fn validate(&self) -> Result<(), (String, String)> {
        if let Some(dt) = self.dt {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(("dt".into(), format!("must be > 0 s, got {dt}")));
            }
        }
        if !(self.dt_min > 0.0 && self.dt_min.is_finite()) {
            return Err((
                "dt_min".into(),
                format!("must be > 0 s, got {}", self.dt_min),
            ));
        }
        if !(self.omega > 0.0 && self.omega.is_finite()) {
            return Err((
                "omega".into(),
                format!("must be > 0 1/s, got {}", self.omega),
            ));
        }
        Ok(())
    }
}
