//! Contact scenes (thesis chapter 4) in 2D and 3D as one scenario: a
//! [`World`] with instruments on scripted paths, driven by the [`Clock`]
//! (events at every waypoint time and snapshot instant; the step cap follows
//! κ), sampled every `sample_interval`.

use super::observe::{ScenarioObserver, StepView};
use crate::contact::contacts::{ContactEventKind, RemeshEvent};
use crate::contact::kappa::{KappaControl, KappaRule};
use crate::contact::remesh::RemeshOptions;
use crate::contact::shape::ContactShape;
use crate::fem::{FeModel, State};
use crate::material::Kappa;
use crate::world::clock::{tau_cap, Clock, Sampler};
use crate::world::{ContactSettings, Dim, DimOps, InstrumentOf, StepInputs, World, WorldError};
use nalgebra::SVector;
use std::time::Instant;

/// The settings of a scene run (from `[scene]` and `[output]`).
#[derive(Debug, Clone, PartialEq)]
pub struct SceneParams {
    /// Simulated time (s), > 0.
    pub duration: f64,
    /// Largest step (s); default min(0.2, τ_min/10) per κ phase.
    pub dt: Option<f64>,
    /// First step (s), doubled every two steps up to the cap.
    pub dt_min: f64,
    /// Fix the "bottom" node set.
    pub fix_bottom: bool,
    /// κ switching by contact (Eq. 4.5).
    pub switching: bool,
    pub kappa_rule: KappaRule,
    /// Release when F·n < −release_force (N).
    pub release_force: f64,
    /// Solve / release / onset passes per step.
    pub max_iterations: usize,
    /// Sampling interval of the series (s).
    pub sample_interval: f64,
    /// Times (s) whose shapes are kept as snapshots "t=<value>".
    pub extra_instants: Vec<f64>,
    /// Narrow-area remeshing options (2D).
    pub remesh: RemeshOptions,
}

/// A snapshot: label, time, element node ids (flat, D + 1 per element),
/// node positions.
#[derive(Debug, Clone)]
pub struct SceneSnapshot<const D: usize> {
    pub label: String,
    pub t: f64,
    pub elements: Vec<usize>,
    pub positions: Vec<SVector<f64, D>>,
}

impl SceneSnapshot<2> {
    /// The mesh triangles (node ids).
    pub fn triangles(&self) -> Vec<[usize; 3]> {
        self.elements
            .chunks(3)
            .map(|e| [e[0], e[1], e[2]])
            .collect()
    }

    /// The node positions as [x, y] (m).
    pub fn points(&self) -> Vec<[f64; 2]> {
        self.positions.iter().map(|p| [p.x, p.y]).collect()
    }
}

/// Everything a scene run produces (both dimensions; the 2D and 3D scene
/// results `crate::scene::run::SceneResult` and
/// `crate::scene::run3d::Scene3dResult` are this type).
#[derive(Debug, Clone)]
pub struct ContactRun<const D: usize> {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Bottom (fixed nodes) force, compressive positive (N); 0 without a
    /// fixed bottom.
    pub bottom_force: Vec<f64>,
    /// Per sample, per instrument: the force of the instrument on the object
    /// (N) and its moment about the instrument's reference point (N·m):
    /// 2D [Fx, Fy, Mz] (Mz counter-clockwise positive), 3D
    /// [Fx, Fy, Fz, Mx, My, Mz].
    pub instrument_forces: Vec<Vec<Vec<f64>>>,
    /// Per sample, per instrument: number of nodes in contact.
    pub contact_counts: Vec<Vec<usize>>,
    /// Per sample, per instrument: pose, 2D [x, y, θ] (m, rad), 3D
    /// [x, y, z, rx, ry, rz] (m, rotation vector in rad).
    pub poses: Vec<Vec<Vec<f64>>>,
    /// "initial", "t=<s>" and "final" shapes.
    pub snapshots: Vec<SceneSnapshot<D>>,
    /// Per instrument: first onset and last loss (s); loss None if still in
    /// contact at the end (or never touched).
    pub onset: Vec<Option<f64>>,
    pub loss: Vec<Option<f64>>,
    /// Every (t, node, instrument, true = onset / false = loss) event.
    pub events: Vec<(f64, usize, usize, bool)>,
    /// Time at which κ switched to −1, if it did; number of switches.
    pub kappa_switch: Option<f64>,
    pub kappa_switches: usize,
    /// Largest depth of any node inside any instrument at any step end (m).
    pub max_penetration: f64,
    /// Largest |u_a − u_b| over the layer interface pairs at any step end
    /// (m; 2D layered objects, else 0).
    pub max_interface_gap: f64,
    pub steps: usize,
    pub solves: usize,
    /// Remeshing events (2D).
    pub remeshes: Vec<RemeshEvent>,
    pub final_state: State,
    pub final_model: FeModel<D>,
    /// Seconds of wall time of the loop.
    pub wall_time: f64,
    /// Step-matrix factorizations performed.
    pub factorizations: usize,
}

/// The scene's world.
pub fn scene_world<const D: usize>(
    model: &FeModel<D>,
    instruments: &[InstrumentOf<D>],
    interface_pairs: &[(usize, usize)],
    p: &SceneParams,
) -> World<D>
where
    Dim<D>: DimOps<D>,
{
    let settings = ContactSettings {
        release_force: p.release_force,
        max_iterations: p.max_iterations,
        kappa: if p.switching {
            KappaControl::Contact(p.kappa_rule)
        } else {
            KappaControl::Manual
        },
        remesh: p.remesh.clone(),
        ..ContactSettings::default()
    };
    World::new(
        model.clone(),
        p.fix_bottom,
        interface_pairs.to_vec(),
        instruments.to_vec(),
        settings,
    )
}

/// The clock of a scene: events at the waypoint times and snapshot instants.
pub fn scene_clock<const D: usize>(
    model: &FeModel<D>,
    instruments: &[InstrumentOf<D>],
    p: &SceneParams,
) -> Clock
where
    Dim<D>: DimOps<D>,
{
    let events = instruments
        .iter()
        .flat_map(|i| i.kinks())
        .chain(p.extra_instants.iter().copied());
    let h_max = p.dt.unwrap_or_else(|| tau_cap(model, Kappa::Loading));
    Clock::new(p.duration, events, p.dt_min, h_max, true)
}

fn wrench_row<const D: usize>(w: &crate::world::Wrench<D>) -> Vec<f64> {
    let mut r: Vec<f64> = w.force.iter().copied().collect();
    if D == 2 {
        r.push(w.moment.z);
    } else {
        r.extend(w.moment.iter());
    }
    r
}

fn snapshot<const D: usize>(label: &str, world: &World<D>) -> SceneSnapshot<D>
where
    Dim<D>: DimOps<D>,
{
    SceneSnapshot {
        label: label.to_string(),
        t: world.time(),
        elements: world.model().mesh.elements.clone(),
        positions: world.positions(),
    }
}

/// Runs a scene. `progress(fraction)` is called now and then.
pub fn run_contact_scene<const D: usize>(
    model: &FeModel<D>,
    instruments: &[InstrumentOf<D>],
    interface_pairs: &[(usize, usize)],
    p: &SceneParams,
    progress: impl FnMut(f64),
) -> Result<ContactRun<D>, WorldError>
where
    Dim<D>: DimOps<D>,
{
    run_contact_scene_observed(model, instruments, interface_pairs, p, progress, &mut ())
}

/// [`run_contact_scene`] with an observer that sees the initial state and
/// every step.
pub fn run_contact_scene_observed<const D: usize>(
    model: &FeModel<D>,
    instruments: &[InstrumentOf<D>],
    interface_pairs: &[(usize, usize)],
    p: &SceneParams,
    mut progress: impl FnMut(f64),
    observer: &mut impl ScenarioObserver<D>,
) -> Result<ContactRun<D>, WorldError>
where
    Dim<D>: DimOps<D>,
{
    let start = Instant::now();
    let ni = instruments.len();
    let t_end = p.duration;
    let mut world = scene_world(model, instruments, interface_pairs, p);
    let mut clock = scene_clock(model, instruments, p);
    let mut sampler = Sampler::new(p.sample_interval, t_end);
    let pose_row = |world: &World<D>, t: f64| -> Vec<Vec<f64>> {
        (0..ni).map(|i| world.pose(i, t).row()).collect()
    };
    let nrow = if D == 2 { 3 } else { 6 };
    let mut res_t = vec![0.0];
    let mut res_fb = vec![0.0];
    let mut res_fi = vec![vec![vec![0.0; nrow]; ni]];
    let mut res_cc = vec![vec![0usize; ni]];
    let mut res_pose = vec![pose_row(&world, 0.0)];
    let mut snapshots = vec![snapshot("initial", &world)];
    let mut prev_fb = 0.0;
    let mut prev_fi = vec![vec![0.0; nrow]; ni];
    let mut events = Vec::new();
    let mut remeshes = Vec::new();
    let mut max_pen: f64 = 0.0;
    let mut max_gap: f64 = 0.0;
    let mut last_progress = 0.0;
    observer.observe(&StepView {
        world: &world,
        out: None,
        pushed_nodes: &[],
        sampled: true,
    });
    while !clock.done(world.time()) {
        let plan = clock.plan(world.time());
        let out = world.step(
            plan.h,
            &StepInputs {
                t_end: plan.lands_on,
                ..StepInputs::default()
            },
        )?;
        for e in &out.events {
            events.push((e.t, e.node, e.instrument, e.kind == ContactEventKind::Onset));
        }
        if let Some(r) = out.remesh.clone() {
            remeshes.push(r);
        }
        let fi: Vec<Vec<f64>> = out.wrenches.iter().map(wrench_row).collect();
        let counts: Vec<usize> = out.wrenches.iter().map(|w| w.contacts).collect();
        let fb = world.bottom_force(&out);
        max_pen = max_pen.max(out.penetration);
        max_gap = max_gap.max(out.interface_gap);
        if out.kappa_switched {
            clock.set_h_max(p.dt.unwrap_or_else(|| tau_cap(world.model(), Kappa::Unloading)));
        }
        let due = sampler.due(out.t);
        observer.observe(&StepView {
            world: &world,
            out: Some(&out),
            pushed_nodes: &[],
            sampled: !due.is_empty() || clock.done(out.t),
        });
        for (ts, w) in due {
            res_t.push(ts);
            res_fb.push(prev_fb + w * (fb - prev_fb));
            res_fi.push(
                (0..ni)
                    .map(|i| {
                        (0..nrow)
                            .map(|k| prev_fi[i][k] + w * (fi[i][k] - prev_fi[i][k]))
                            .collect()
                    })
                    .collect(),
            );
            res_cc.push(counts.clone());
            res_pose.push(pose_row(&world, ts));
        }
        prev_fb = fb;
        prev_fi = fi;
        if let Some(te) = clock.advance(&plan) {
            if p.extra_instants.iter().any(|&x| (x - te).abs() < 1e-12) {
                snapshots.push(snapshot(&format!("t={te}"), &world));
            }
        }
        let frac = world.time() / t_end;
        if frac - last_progress > 0.01 {
            progress(frac);
            last_progress = frac;
        }
    }
    if sampler.needs_final(res_t.last().copied()) {
        res_t.push(t_end);
        res_fb.push(prev_fb);
        res_fi.push(prev_fi.clone());
        res_cc.push(res_cc.last().cloned().unwrap_or_default());
        res_pose.push(pose_row(&world, t_end));
    }
    let mut last = snapshot("final", &world);
    last.t = t_end;
    snapshots.push(last);
    progress(1.0);
    let k = world.kappa_state();
    Ok(ContactRun {
        t: res_t,
        bottom_force: res_fb,
        instrument_forces: res_fi,
        contact_counts: res_cc,
        poses: res_pose,
        snapshots,
        onset: world.first_onsets().to_vec(),
        loss: world.losses().to_vec(),
        events,
        kappa_switch: k.switch_time,
        kappa_switches: k.switches,
        max_penetration: max_pen,
        max_interface_gap: max_gap,
        steps: world.steps(),
        solves: world.solves(),
        remeshes,
        final_state: world.state().clone(),
        final_model: world.model().clone(),
        wall_time: start.elapsed().as_secs_f64(),
        factorizations: world.factorizations(),
    })
}
