//! Simulation-based model force (thesis 5.2.3): the FE protocol trial
//! (`trial::protocol::run_protocol`, implicit integrator, fixed step) of the
//! candidate parameters over push and hold, sampled at the experiment's
//! force times by linear interpolation.

use super::experiment::Experiment;
use super::fields::experiment_model;
use super::EstimateError;
use crate::fem::FeModel;
use crate::material::FiveElement;
use crate::trial::protocol::{run_protocol, IntegratorKind, IntegratorSettings, ProtocolSpec};

/// FE force model of an experiment at fixed γ and c3.
#[derive(Debug, Clone)]
pub struct SimForce {
    base: FeModel<2>,
    spec: ProtocolSpec,
    integ: IntegratorSettings,
    sample: f64,
    gamma: f64,
    c3: f64,
    /// Times (s) at which the force is wanted.
    pub times: Vec<f64>,
}

impl SimForce {
    /// `dt` = the implicit integrator's (largest) step (s).
    pub fn new(
        exp: &Experiment,
        gamma: f64,
        dt: f64,
        times: Vec<f64>,
    ) -> Result<Self, EstimateError> {
        let c3 = exp.model.c3;
        let base = experiment_model(exp, FiveElement::single(gamma, 1e4, 1e4, 1e6, 1e5, c3))?;
        let mut spec = exp.protocol.clone();
        spec.t_recover = 0.0;
        spec.displacement = None;
        Ok(Self {
            base,
            spec,
            integ: IntegratorSettings {
                name: IntegratorKind::Implicit,
                dt: Some(dt),
                ..IntegratorSettings::default()
            },
            sample: dt / 2.0,
            gamma,
            c3,
            times,
        })
    }

    /// Bottom force (N) at `self.times` for branches [E1, E2, c1, c2].
    pub fn force(&self, p: &[f64; 4]) -> Result<Vec<f64>, EstimateError> {
        let mut model = self.base.clone();
        let m = FiveElement::single(self.gamma, p[0], p[1], p[2], p[3], self.c3);
        m.validate()
            .map_err(|e| EstimateError::Numerical(e.to_string()))?;
        model.materials[0] = m;
        let r = run_protocol(&model, &self.spec, &self.integ, self.sample, &[], |_| {})
            .map_err(|e| EstimateError::Simulation(e.to_string()))?;
        Ok(self
            .times
            .iter()
            .map(|&t| interp(&r.t, &r.bottom_force, t))
            .collect())
    }
}

/// Linear interpolation of (x, y) at `t` (clamped at the ends).
pub fn interp(x: &[f64], y: &[f64], t: f64) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    if t <= x[0] {
        return y[0];
    }
    let i = x.partition_point(|&v| v < t);
    if i >= x.len() {
        return *y.last().unwrap_or(&f64::NAN);
    }
    let (x0, x1) = (x[i - 1], x[i]);
    let w = if x1 > x0 { (t - x0) / (x1 - x0) } else { 1.0 };
    y[i - 1] + w * (y[i] - y[i - 1])
}
