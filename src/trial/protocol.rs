//! The push–hold–release protocol (thesis 5.1, 6.1): the pusher moves the
//! pushed top nodes down at constant velocity for t_push, holds them for
//! t_hold, then releases them (and κ switches to −1, Eq. 2.31) and the object
//! recovers for t_recover. Bottom nodes are fixed. Both components of the
//! pushed nodes follow the pusher (Eq. 3.27).

use crate::fem::{ConstraintSet, FeModel, ImplicitSolver, Rk4Solver, State, Trajectory};
use crate::linalg::LinalgError;
use crate::material::Kappa;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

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

/// Failure while running a protocol.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("the object has no '{0}' nodes")]
    NoNodes(&'static str),
    #[error("no top node lies within the centred push segment of width {0} m")]
    EmptySegment(f64),
    #[error("linear solve failed at t = {t} s: {source}")]
    Solve {
        t: f64,
        #[source]
        source: LinalgError,
    },
    #[error("the simulation diverged at t = {0} s (non-finite state); use a smaller dt")]
    Diverged(f64),
}

/// Everything a protocol run produces.
#[derive(Debug, Clone)]
pub struct ProtocolResult<const D: usize> {
    /// Sample times (s), every `sample_interval`, plus the end.
    pub t: Vec<f64>,
    /// Force on the bottom surface (N, compressive positive: Σ of the upward
    /// bottom multipliers).
    pub bottom_force: Vec<f64>,
    /// Force of the pusher on the object (N, compressive positive: downward).
    pub pusher_force: Vec<f64>,
    /// Named snapshots ("initial", "held", "final", "t=<s>"): (t, positions).
    pub shapes: Vec<(String, f64, Vec<SVector<f64, D>>)>,
    /// Node ids of the bottom and of the pushed segment.
    pub bottom_nodes: Vec<usize>,
    pub pushed_nodes: Vec<usize>,
    /// The top node nearest the centre of the top edge.
    pub top_center_node: usize,
    /// Peak of the bottom force over the run (N).
    pub peak_bottom_force: f64,
    /// Bottom force at the end of the hold, just before release (N).
    pub bottom_force_end_of_hold: f64,
    /// Residual dent of the top centre node at the end (m, positive = down).
    pub residual_top_center: f64,
    /// Number of time steps.
    pub steps: usize,
    /// Final state.
    pub final_state: State,
}

/// Runs the protocol on `model`. `progress(fraction)` is called now and then.
pub fn run_protocol<const D: usize>(
    model: &FeModel<D>,
    protocol: &ProtocolSpec,
    integrator: &IntegratorSettings,
    sample_interval: f64,
    extra_instants: &[f64],
    mut progress: impl FnMut(f64),
) -> Result<ProtocolResult<D>, ProtocolError> {
    let vert = D - 1;
    let bottom = model.mesh.node_set("bottom").to_vec();
    let top = model.mesh.node_set("top").to_vec();
    if bottom.is_empty() {
        return Err(ProtocolError::NoNodes("bottom"));
    }
    if top.is_empty() {
        return Err(ProtocolError::NoNodes("top"));
    }
    let (lo, hi) = model.mesh.bounding_box();
    let xc = 0.5 * (lo[0] + hi[0]);
    let pushed: Vec<usize> = match protocol.push {
        PushMode::Top => top.clone(),
        PushMode::Center => {
            let w = protocol.push_width.unwrap_or(0.0);
            let tol = 1e-9 * (hi[0] - lo[0]);
            let seg: Vec<usize> = top
                .iter()
                .copied()
                .filter(|&n| (model.mesh.nodes[n][0] - xc).abs() <= 0.5 * w + tol)
                .collect();
            if seg.is_empty() {
                return Err(ProtocolError::EmptySegment(w));
            }
            seg
        }
    };
    let top_center_node = *top
        .iter()
        .min_by(|&&a, &&b| {
            let da = (model.mesh.nodes[a][0] - xc).abs();
            let db = (model.mesh.nodes[b][0] - xc).abs();
            da.partial_cmp(&db).unwrap()
        })
        .unwrap();

    let mut cons = ConstraintSet::new();
    let g_bottom = cons.group("bottom");
    let g_pusher = cons.group("pusher");
    for &n in &bottom {
        for k in 0..D {
            cons.prescribe(n * D + k, Trajectory::constant(0.0), g_bottom);
        }
    }
    for &n in &pushed {
        for k in 0..D {
            let traj = if k == vert {
                Trajectory::ramp_hold(0.0, -protocol.velocity, 0.0, protocol.t_push)
            } else {
                Trajectory::constant(0.0)
            };
            cons.prescribe(n * D + k, traj, g_pusher);
        }
    }

    let f_ext = model.gravity_load();
    let t_rel = protocol.t_release();
    let t_end = protocol.total_time();
    // events: phase boundaries and extra instants
    let mut events: Vec<f64> = vec![protocol.t_push, t_rel, t_end];
    events.extend(
        extra_instants
            .iter()
            .copied()
            .filter(|&t| t > 0.0 && t < t_end),
    );
    events.sort_by(|a, b| a.partial_cmp(b).unwrap());
    events.dedup_by(|a, b| (*a - *b).abs() < 1e-12);

    let mut state = State::rest(model.n_dofs(), model.n_elements(), FeModel::<D>::NV);
    let mut implicit = ImplicitSolver::new();
    let mut rk4 = Rk4Solver::new(integrator.omega);

    // per-phase max step
    let tau_min = |kappa: Kappa| -> f64 {
        model
            .materials
            .iter()
            .flat_map(|m| {
                let e = m.branch_moduli();
                let c = m.branch_viscosities(kappa);
                [c[0] / e[0], c[1] / e[1]]
            })
            .fold(f64::INFINITY, f64::min)
    };
    let max_step = |kappa: Kappa, rk: &Rk4Solver| -> f64 {
        match integrator.name {
            crate::trial::protocol::IntegratorKind::Implicit => integrator
                .dt
                .unwrap_or_else(|| (tau_min(kappa) / 10.0).min(0.2)),
            crate::trial::protocol::IntegratorKind::Rk4 => integrator
                .dt
                .unwrap_or_else(|| rk.stable_step(model, kappa)),
        }
    };

    let g_of = |cons: &ConstraintSet, mult: &[f64]| -> (f64, f64) {
        let f = cons.group_forces(D, mult);
        let b = f.get(g_bottom).map(|v| v[vert]).unwrap_or(0.0);
        let p = f.get(g_pusher).map(|v| -v[vert]).unwrap_or(0.0);
        (b, p)
    };

    let mut t_samples = Vec::new();
    let mut fb = Vec::new();
    let mut fp = Vec::new();
    let mut shapes = vec![("initial".to_string(), 0.0, model.positions(&state.u))];
    let mut next_sample = 0usize;
    let mut prev = (0.0f64, 0.0f64, 0.0f64); // (t, bottom, pusher)
    t_samples.push(0.0);
    fb.push(0.0);
    fp.push(0.0);
    next_sample += 1;
    let mut peak: f64 = 0.0;
    let mut end_of_hold = 0.0;
    let mut steps = 0usize;
    let mut h_cur = integrator.dt_min;
    let mut h_max = max_step(Kappa::Loading, &rk4);
    let mut since_growth = 0usize;
    let mut ev_idx = 0usize;
    let mut last_progress = 0.0;

    while state.t < t_end - 1e-12 {
        let next_event = events[ev_idx];
        let h_target = match integrator.name {
            IntegratorKind::Implicit => h_cur.min(h_max),
            IntegratorKind::Rk4 => h_max,
        };
        let mut h = h_target.min(next_event - state.t);
        // avoid a sliver step before an event
        if next_event - state.t - h < 1e-9 * h_target {
            h = next_event - state.t;
        }
        let (mut next, report) = match integrator.name {
            IntegratorKind::Implicit => implicit.step(model, &cons, &state, h, &f_ext),
            IntegratorKind::Rk4 => rk4.step(model, &cons, &state, h, &f_ext),
        }
        .map_err(|source| ProtocolError::Solve { t: state.t, source })?;
        steps += 1;
        if !next.u.iter().all(|x| x.is_finite()) {
            return Err(ProtocolError::Diverged(next.t));
        }
        let at_event = (next.t - next_event).abs() < 1e-9 * h.max(1e-12) || next.t >= next_event;
        if at_event {
            next.t = next_event;
        }
        let (b, p) = g_of(&cons, &report.multipliers);
        peak = peak.max(b);
        // samples by linear interpolation between step ends
        loop {
            let ts = next_sample as f64 * sample_interval;
            if ts > next.t + 1e-12 || ts > t_end + 1e-12 {
                break;
            }
            let w = if next.t > prev.0 {
                (ts - prev.0) / (next.t - prev.0)
            } else {
                1.0
            };
            t_samples.push(ts);
            fb.push(prev.1 + w * (b - prev.1));
            fp.push(prev.2 + w * (p - prev.2));
            next_sample += 1;
        }
        prev = (next.t, b, p);
        state = next;
        if integrator.name == IntegratorKind::Implicit {
            since_growth += 1;
            if since_growth >= 2 && h_cur < h_max {
                h_cur = (2.0 * h_cur).min(h_max);
                since_growth = 0;
            }
        }
        if at_event {
            let te = events[ev_idx];
            ev_idx = (ev_idx + 1).min(events.len() - 1);
            if (te - protocol.t_push).abs() < 1e-12 && (te - t_rel).abs() > 1e-12 {
                // end of push: velocity discontinuity, restart the step ladder
                h_cur = integrator.dt_min;
            }
            if (te - t_rel).abs() < 1e-12 {
                end_of_hold = b;
                shapes.push(("held".to_string(), te, model.positions(&state.u)));
                // release: remove the pusher, switch κ (Eq. 2.31)
                cons.remove_group(g_pusher);
                state.kappa = Kappa::Unloading;
                h_cur = integrator.dt_min;
                h_max = max_step(Kappa::Unloading, &rk4);
                // forces right after release
                prev.2 = 0.0;
            }
            if extra_instants.iter().any(|&x| (x - te).abs() < 1e-12) {
                shapes.push((format!("t={te}"), te, model.positions(&state.u)));
            }
        }
        let frac = state.t / t_end;
        if frac - last_progress > 0.01 {
            progress(frac);
            last_progress = frac;
        }
    }
    if t_samples.last().is_some_and(|&t| t < t_end - 1e-9) {
        t_samples.push(t_end);
        fb.push(prev.1);
        fp.push(prev.2);
    }
    shapes.push(("final".to_string(), t_end, model.positions(&state.u)));
    progress(1.0);
    let residual = -state.u[top_center_node * D + vert];
    Ok(ProtocolResult {
        t: t_samples,
        bottom_force: fb,
        pusher_force: fp,
        shapes,
        bottom_nodes: bottom,
        pushed_nodes: pushed,
        top_center_node,
        peak_bottom_force: peak,
        bottom_force_end_of_hold: end_of_hold,
        residual_top_center: residual,
        steps,
        final_state: state,
    })
}
