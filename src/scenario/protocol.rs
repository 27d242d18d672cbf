//! The push–hold–release protocol (thesis 5.1, 6.1) as a scenario: a
//! [`World`] with the bottom fixed and the pushed top nodes in the kinematic
//! group "pusher" (both components follow the pusher, Eq. 3.27), driven by
//! the [`Clock`] with the events end of push, release (the pusher group is
//! removed and κ = −1, Eq. 2.31) and end, plus extra snapshot instants.

use super::observe::{ScenarioObserver, StepView};
use crate::contact::kappa::KappaControl;
use crate::fem::{FeModel, State, Trajectory};
use crate::material::Kappa;
use crate::trial::protocol::{IntegratorKind, IntegratorSettings, ProtocolSpec, PushMode};
use crate::world::clock::{lerp, tau_cap, Clock, Sampler};
use crate::world::{ContactSettings, Dim, DimOps, StepInputs, World, WorldError};
use nalgebra::SVector;

/// Failure while running a protocol.
#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("the object has no '{0}' nodes")]
    NoNodes(&'static str),
    #[error("no top node lies within the centred push segment of width {0} m")]
    EmptySegment(f64),
    #[error(transparent)]
    World(#[from] WorldError),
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
    /// Numeric factorizations of step matrices (a new step size, κ or
    /// constraint pattern each; Newton tangents included).
    pub factorizations: usize,
    /// Newton iterations over all steps (0 for the linear strain).
    pub newton_iterations: usize,
    /// Final state.
    pub final_state: State,
}

/// The protocol's world: bottom fixed, pushed nodes in group "pusher",
/// κ switched by the driver. Returns (world, bottom, pushed, top centre).
#[allow(clippy::type_complexity)]
pub fn protocol_world<const D: usize>(
    model: &FeModel<D>,
    protocol: &ProtocolSpec,
    integrator: &IntegratorSettings,
) -> Result<(World<D>, Vec<usize>, Vec<usize>, usize), ProtocolError>
where
    Dim<D>: DimOps<D>,
{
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
            da.total_cmp(&db)
        })
        .expect("top is not empty");
    let settings = ContactSettings {
        kappa: KappaControl::Manual,
        ..ContactSettings::default()
    };
    let mut world = World::new(model.clone(), true, Vec::new(), Vec::new(), settings);
    if integrator.name == IntegratorKind::Rk4 {
        world = world.with_rk4(integrator.omega);
    }
    for &n in &pushed {
        for k in 0..D {
            let traj = if k == vert {
                Trajectory::ramp_hold(0.0, -protocol.velocity, 0.0, protocol.t_push)
            } else {
                Trajectory::constant(0.0)
            };
            world.prescribe(n * D + k, traj, "pusher");
        }
    }
    Ok((world, bottom, pushed, top_center_node))
}

/// Runs the protocol on `model`. `progress(fraction)` is called now and then.
pub fn run_protocol<const D: usize>(
    model: &FeModel<D>,
    protocol: &ProtocolSpec,
    integrator: &IntegratorSettings,
    sample_interval: f64,
    extra_instants: &[f64],
    progress: impl FnMut(f64),
) -> Result<ProtocolResult<D>, ProtocolError>
where
    Dim<D>: DimOps<D>,
{
    run_protocol_observed(
        model,
        protocol,
        integrator,
        sample_interval,
        extra_instants,
        progress,
        &mut (),
    )
}

/// [`run_protocol`] with an observer that sees the initial state and every
/// step (before the release of that step is applied).
pub fn run_protocol_observed<const D: usize>(
    model: &FeModel<D>,
    protocol: &ProtocolSpec,
    integrator: &IntegratorSettings,
    sample_interval: f64,
    extra_instants: &[f64],
    mut progress: impl FnMut(f64),
    observer: &mut impl ScenarioObserver<D>,
) -> Result<ProtocolResult<D>, ProtocolError>
where
    Dim<D>: DimOps<D>,
{
    let vert = D - 1;
    let (mut world, bottom, pushed, top_center_node) = protocol_world(model, protocol, integrator)?;
    let g_bottom = world.group("bottom").expect("bottom group");
    let g_pusher = world.group("pusher").expect("pusher group");
    let t_rel = protocol.t_release();
    let t_end = protocol.total_time();
    let rk4 = crate::fem::Rk4Solver::new(integrator.omega);
    let max_step = |kappa: Kappa| -> f64 {
        match integrator.name {
            IntegratorKind::Implicit => integrator.dt.unwrap_or_else(|| tau_cap(model, kappa)),
            IntegratorKind::Rk4 => integrator
                .dt
                .unwrap_or_else(|| rk4.stable_step(model, kappa)),
        }
    };
    let events = [protocol.t_push, t_rel]
        .into_iter()
        .chain(extra_instants.iter().copied());
    let mut clock = Clock::new(
        t_end,
        events,
        integrator.dt_min,
        max_step(Kappa::Loading),
        integrator.name == IntegratorKind::Implicit,
    );
    let mut sampler = Sampler::new(sample_interval, t_end);
    let mut t_samples = vec![0.0];
    let mut fb = vec![0.0];
    let mut fp = vec![0.0];
    let mut shapes = vec![("initial".to_string(), 0.0, world.positions())];
    let mut prev = [0.0f64, 0.0f64]; // (bottom, pusher) at the last step end
    let mut peak: f64 = 0.0;
    let mut end_of_hold = 0.0;
    let mut last_progress = 0.0;
    observer.observe(&StepView {
        world: &world,
        out: None,
        pushed_nodes: &pushed,
        sampled: true,
    });
    let mut released = false;
    let mut newton_iterations = 0usize;
    while !clock.done(world.time()) {
        let plan = clock.plan(world.time());
        let out = world.step(
            plan.h,
            &StepInputs {
                t_end: plan.lands_on,
                ..StepInputs::default()
            },
        )?;
        let b = out
            .group_forces
            .get(g_bottom)
            .map(|v| v[vert])
            .unwrap_or(0.0);
        let p = out
            .group_forces
            .get(g_pusher)
            .map(|v| -v[vert])
            .unwrap_or(0.0);
        peak = peak.max(b);
        let now = [b, p];
        newton_iterations += out.newton_iterations;
        let due = sampler.due(out.t);
        observer.observe(&StepView {
            world: &world,
            out: Some(&out),
            pushed_nodes: if released { &[] } else { &pushed },
            sampled: !due.is_empty() || clock.done(out.t),
        });
        for (ts, w) in due {
            let v = lerp(&prev, &now, w);
            t_samples.push(ts);
            fb.push(v[0]);
            fp.push(v[1]);
        }
        prev = now;
        if let Some(te) = clock.advance(&plan) {
            if (te - protocol.t_push).abs() < 1e-12 && (te - t_rel).abs() > 1e-12 {
                // end of push: velocity discontinuity, restart the ladder
                clock.restart_ladder();
            }
            if (te - t_rel).abs() < 1e-12 {
                end_of_hold = b;
                shapes.push(("held".to_string(), te, world.positions()));
                // release: remove the pusher, switch κ (Eq. 2.31)
                world.remove_group("pusher");
                released = true;
                world.set_kappa(Kappa::Unloading);
                clock.restart_ladder();
                clock.set_h_max(max_step(Kappa::Unloading));
                prev[1] = 0.0;
            }
            if extra_instants.iter().any(|&x| (x - te).abs() < 1e-12) {
                shapes.push((format!("t={te}"), te, world.positions()));
            }
        }
        let frac = world.time() / t_end;
        if frac - last_progress > 0.01 {
            progress(frac);
            last_progress = frac;
        }
    }
    if sampler.needs_final(t_samples.last().copied()) {
        t_samples.push(t_end);
        fb.push(prev[0]);
        fp.push(prev[1]);
    }
    shapes.push(("final".to_string(), t_end, world.positions()));
    progress(1.0);
    let state = world.state().clone();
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
        steps: world.steps(),
        factorizations: world.factorizations(),
        newton_iterations,
        final_state: state,
    })
}
