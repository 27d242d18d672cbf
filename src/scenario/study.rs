//! Studies of thesis 3.2.3 and the 3D slab used by trials and benchmarks:
//! the push-and-roll scene (Figs. 3.6, 3.7), the displacement and force
//! sweeps (Figs. 3.4, 3.5), the sweets material 1 slab in 3D, and the 3D
//! benchmark. Each drives a [`World`] with a fixed-step [`Clock`].
//!
//! **Kinematic contact.** The contact issue is not part of this module: in
//! the push-and-roll scene the nodes under the instrument are *prescribed* to
//! follow it (no slip, no separation) with [`ConstraintSet`] rows and the
//! floor nodes are fixed, instead of being found by contact detection. The
//! set of driven nodes is chosen once, in the reference configuration, as the
//! boundary nodes within a given angle of the top (instrument) and bottom
//! (floor) of the circle.

#![allow(clippy::needless_range_loop)]

use crate::contact::kappa::KappaControl;
use crate::fem::{FeModel, ModelError, ModelOptions, StrainMeasure, Trajectory};
use crate::material::{FiveElement, Kappa, MaterialPresets, PlaneMode};
use crate::mesh::box3d::box_tets;
use crate::mesh::polygon::{mesh_polygon, Outline, PolygonMeshOptions};
use crate::mesh::structured::{rectangle, DiagonalPattern};
use crate::mesh::{Mesh, MeshError};
use crate::scenario::protocol::{run_protocol, ProtocolError};
use crate::trial::protocol::{IntegratorSettings, ProtocolSpec, PushMode};
use crate::world::{
    Clock, ContactSettings, Dim, DimOps, StepInputs, StepOutput, World, WorldError,
};
use nalgebra::{SVector, Vector2};
use std::time::Instant;

/// Failure of a scene.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("scene mesh: {0}")]
    Mesh(#[from] MeshError),
    #[error("scene model: {0}")]
    Model(#[from] ModelError),
    #[error("scene option '{field}': {message}")]
    Option {
        field: &'static str,
        message: String,
    },
    #[error(transparent)]
    World(#[from] WorldError),
    #[error("protocol: {0}")]
    Protocol(#[from] ProtocolError),
    #[error("material preset: {0}")]
    Preset(String),
}

/// Steps `world` with the fixed step `dt` up to `t_to` (landing on it),
/// calling `each(world, output)` after every step.
fn advance<const D: usize>(
    world: &mut World<D>,
    t_to: f64,
    dt: f64,
    mut each: impl FnMut(&World<D>, &StepOutput<D>),
) -> Result<(), StudyError>
where
    Dim<D>: DimOps<D>,
{
    let mut clock = Clock::new(t_to, [], dt, dt, false);
    while !clock.done(world.time()) {
        let plan = clock.plan(world.time());
        let out = world.step(
            plan.h,
            &StepInputs {
                t_end: plan.lands_on,
                ..StepInputs::default()
            },
        )?;
        clock.advance(&plan);
        each(world, &out);
    }
    Ok(())
}

/// A world without instruments whose κ the study switches.
fn kinematic_world<const D: usize>(model: &FeModel<D>, fix_bottom: bool) -> World<D>
where
    Dim<D>: DimOps<D>,
{
    let settings = ContactSettings {
        kappa: KappaControl::Manual,
        ..ContactSettings::default()
    };
    World::new(model.clone(), fix_bottom, Vec::new(), Vec::new(), settings)
}

fn positive(field: &'static str, v: f64) -> Result<(), StudyError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(StudyError::Option {
            field,
            message: format!("must be > 0 and finite, got {v}"),
        })
    }
}

// ---------------------------------------------------------------------------
// Push and roll (thesis 3.2.3, Figs. 3.6, 3.7)

/// The push-and-roll scene of thesis 3.2.3: a disc on a floor is pushed down
/// by a flat instrument for `t_push` at `speed`, the instrument then moves
/// left for `t_roll` at the same speed, and is then released; the object
/// recovers for `t_recover`.
#[derive(Debug, Clone, PartialEq)]
pub struct PushRollSpec {
    /// Disc radius R (m), > 0. Default 0.1 (not stated in the thesis).
    pub radius: f64,
    /// Thickness h of the 2D model (m), > 0. Default 0.01.
    pub thickness: f64,
    /// Density (kg/m³), > 0. Default 1000 (not stated in the thesis).
    pub density: f64,
    /// Material: thesis 3.2.3 gives E1 = 200 Pa, E2 = 500 Pa,
    /// c1 = 8000 Pa·s, c2 = 5000 Pa·s, c3 = 100 Pa·s; γ is not stated,
    /// default 0.49 (nearly incompressible, so that area changes show the
    /// kinematic artefact rather than the material's compressibility).
    pub material: FiveElement,
    /// Instrument speed (m/s), > 0. Default 0.01 (thesis).
    pub speed: f64,
    /// Pushing time (s), > 0. Default 5 (thesis).
    pub t_push: f64,
    /// Rolling (leftward) time (s), ≥ 0. Default 5 (thesis).
    pub t_roll: f64,
    /// Recovery time after release (s), ≥ 0. Default 5 (thesis: 15 s total).
    pub t_recover: f64,
    /// Half-angle (degrees) of the boundary arcs driven by the instrument
    /// (around the top) and fixed to the floor (around the bottom), (0, 90).
    /// Default 20.
    pub contact_half_angle_deg: f64,
    /// Boundary segments of the disc, ≥ 8. Default 48.
    pub segments: usize,
    /// Largest triangle area as a fraction of πR², (0, 1). Default 1/150.
    pub max_area_fraction: f64,
    /// Time step (s), > 0. Default 0.02.
    pub dt: f64,
    /// How the instrument and the floor hold the disc. Default
    /// [`PushRollContact::Instruments`].
    pub contact: PushRollContact,
}

/// Contact of the push-and-roll study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PushRollContact {
    /// A flat plate above (moving down, then sideways, then lifted off) and
    /// a flat floor below, both rigid instruments with sticking contact
    /// (onset by signed area, loss when the contact force turns adhesive):
    /// the disc really rolls between them (thesis Fig. 3.6).
    #[default]
    Instruments,
    /// The boundary arcs within `contact_half_angle_deg` of the top are
    /// prescribed to follow the instrument and those of the bottom are fixed
    /// (the set chosen once in the reference configuration).
    Kinematic,
}

impl Default for PushRollSpec {
    fn default() -> Self {
        Self {
            radius: 0.1,
            thickness: 0.01,
            density: 1000.0,
            material: FiveElement::single(0.49, 200.0, 500.0, 8000.0, 5000.0, 100.0),
            speed: 0.01,
            t_push: 5.0,
            t_roll: 5.0,
            t_recover: 5.0,
            contact_half_angle_deg: 20.0,
            segments: 48,
            max_area_fraction: 1.0 / 150.0,
            dt: 0.02,
            contact: PushRollContact::Instruments,
        }
    }
}

impl PushRollSpec {
    pub fn validate(&self) -> Result<(), StudyError> {
        positive("radius", self.radius)?;
        positive("thickness", self.thickness)?;
        positive("density", self.density)?;
        positive("speed", self.speed)?;
        positive("t_push", self.t_push)?;
        positive("dt", self.dt)?;
        for (f, v) in [("t_roll", self.t_roll), ("t_recover", self.t_recover)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(StudyError::Option {
                    field: f,
                    message: format!("must be >= 0 s, got {v}"),
                });
            }
        }
        let a = self.contact_half_angle_deg;
        if !(a > 0.0 && a < 90.0) {
            return Err(StudyError::Option {
                field: "contact_half_angle_deg",
                message: format!("must be in (0, 90) degrees, got {a}"),
            });
        }
        if self.segments < 8 {
            return Err(StudyError::Option {
                field: "segments",
                message: format!("must be >= 8, got {}", self.segments),
            });
        }
        let f = self.max_area_fraction;
        if !(f > 0.0 && f < 1.0) {
            return Err(StudyError::Option {
                field: "max_area_fraction",
                message: format!("must be in (0, 1), got {f}"),
            });
        }
        self.material.validate().map_err(|e| StudyError::Option {
            field: "material",
            message: e.to_string(),
        })
    }
}

/// Figures of a push-and-roll run.
#[derive(Debug, Clone)]
pub struct PushRollResult {
    pub strain: StrainMeasure,
    /// Reference area πR²-ish of the mesh (m²).
    pub area_initial: f64,
    /// Deformed area at the end of pushing, rolling and recovery (m²).
    pub area_pushed: f64,
    pub area_rolled: f64,
    pub area_final: f64,
    /// area_final / area_initial.
    pub area_ratio_final: f64,
    /// Largest area ratio over the run.
    pub area_ratio_max: f64,
    /// Mean rotation (rad, counter-clockwise +) of the elements at the end of
    /// rolling (from the polar decomposition).
    pub rotation_rolled: f64,
    /// Samples (t, area, pusher force x, pusher force y) every step.
    pub history: Vec<[f64; 4]>,
    /// Shapes at t = 0, end of push, end of roll, end.
    pub shapes: Vec<(String, f64, Vec<SVector<f64, 2>>)>,
    pub mesh: Mesh<2>,
    pub driven_nodes: Vec<usize>,
    pub floor_nodes: Vec<usize>,
    pub steps: usize,
}

/// Area-weighted mean rotation (rad, counter-clockwise +) of the elements
/// (polar decomposition of F).
pub fn mean_rotation(model: &FeModel<2>, u: &[f64]) -> f64 {
    model
        .elements
        .iter()
        .map(|el| {
            let rr = crate::fem::polar_rotation(&el.deformation_gradient(u));
            rr[(1, 0)].atan2(rr[(0, 0)]) * el.weight
        })
        .sum::<f64>()
        / model.elements.iter().map(|e| e.weight).sum::<f64>()
}

/// Runs the push-and-roll scene with kinematic contact (module docs).
pub fn push_and_roll(
    strain: StrainMeasure,
    spec: &PushRollSpec,
) -> Result<PushRollResult, StudyError> {
    spec.validate()?;
    let r = spec.radius;
    let outline = Outline::circle(Vector2::new(0.0, r), r, spec.segments)?;
    let mesh = mesh_polygon(
        &outline,
        &PolygonMeshOptions {
            max_area: Some(spec.max_area_fraction * std::f64::consts::PI * r * r),
            ..Default::default()
        },
    )?;
    let opts = ModelOptions {
        thickness: spec.thickness,
        plane: PlaneMode::Strain,
        strain,
        ..ModelOptions::default()
    };
    let model = FeModel::new(mesh, vec![spec.material], vec![spec.density], opts)?;
    if spec.contact == PushRollContact::Instruments {
        return push_and_roll_by_contact(strain, spec, model);
    }
    let centre = Vector2::new(0.0, r);
    let cos_a = spec.contact_half_angle_deg.to_radians().cos();
    let mut driven = Vec::new();
    let mut floor = Vec::new();
    for (i, x) in model.mesh.nodes.iter().enumerate() {
        let d = x - centre;
        if (d.norm() - r).abs() > 1e-6 * r {
            continue;
        }
        let c = d[1] / d.norm();
        if c >= cos_a {
            driven.push(i);
        } else if -c >= cos_a {
            floor.push(i);
        }
    }
    if driven.is_empty() || floor.is_empty() {
        return Err(StudyError::Option {
            field: "contact_half_angle_deg",
            message: "selects no boundary node; use a larger angle or more segments".into(),
        });
    }
    let mut world = kinematic_world(&model, false);
    world.set_external_load(vec![0.0; model.n_dofs()])?;
    for &n in &floor {
        for k in 0..2 {
            world.prescribe(n * 2 + k, Trajectory::constant(0.0), "floor");
        }
    }
    let (v, tp, tr) = (spec.speed, spec.t_push, spec.t_roll);
    for &n in &driven {
        world.prescribe(
            n * 2,
            Trajectory::ramp_hold(0.0, -v, tp, tp + tr),
            "instrument",
        );
        world.prescribe(
            n * 2 + 1,
            Trajectory::ramp_hold(0.0, -v, 0.0, tp),
            "instrument",
        );
    }
    let g_tool = world.group("instrument").expect("instrument group");
    let mut rec = RollRecord::new(&model, &world);
    let mut steps = 0usize;
    // the tool force is the reaction of the "instrument" group's rows
    let mut record = |rec: &mut RollRecord, w: &World<2>, out: &StepOutput<2>| {
        let ft = out
            .group_forces
            .get(g_tool)
            .map_or([0.0; 2], |f| [f[0], f[1]]);
        rec.sample(&model, w, ft);
        steps += 1;
    };
    advance(&mut world, tp, spec.dt, |w, o| record(&mut rec, w, o))?;
    rec.pushed(&model, &world);
    advance(&mut world, tp + tr, spec.dt, |w, o| record(&mut rec, w, o))?;
    rec.rolled(&model, &world);
    world.remove_group("instrument");
    world.set_kappa(Kappa::Unloading);
    let t_end = tp + tr + spec.t_recover;
    advance(&mut world, t_end, spec.dt, |w, o| record(&mut rec, w, o))?;
    Ok(rec.finish(strain, &model, &world, driven, floor, steps))
}

/// What both push-and-roll drivers record: the area and tool-force history,
/// the named shapes, and the area and rotation at the ends of the phases.
struct RollRecord {
    area_initial: f64,
    area_max: f64,
    area_pushed: f64,
    area_rolled: f64,
    rotation_rolled: f64,
    history: Vec<[f64; 4]>,
    shapes: Vec<(String, f64, Vec<SVector<f64, 2>>)>,
}

impl RollRecord {
    fn new(model: &FeModel<2>, world: &World<2>) -> Self {
        let a = model.deformed_measure(&world.state().u);
        Self {
            area_initial: a,
            area_max: a,
            area_pushed: a,
            area_rolled: a,
            rotation_rolled: 0.0,
            history: vec![[0.0, a, 0.0, 0.0]],
            shapes: vec![("initial".to_string(), 0.0, world.positions())],
        }
    }

    /// One step's sample: time, area, tool force.
    fn sample(&mut self, model: &FeModel<2>, world: &World<2>, f: [f64; 2]) {
        let a = model.deformed_measure(&world.state().u);
        self.area_max = self.area_max.max(a);
        self.history.push([world.time(), a, f[0], f[1]]);
    }

    /// The end of pushing, seen while stepping.
    fn pushed(&mut self, model: &FeModel<2>, world: &World<2>) {
        self.area_pushed = model.deformed_measure(&world.state().u);
        self.shapes
            .push(("pushed".into(), world.time(), world.positions()));
    }

    /// The end of rolling.
    fn rolled(&mut self, model: &FeModel<2>, world: &World<2>) {
        self.area_rolled = model.deformed_measure(&world.state().u);
        self.rotation_rolled = mean_rotation(model, &world.state().u);
        self.shapes
            .push(("rolled".into(), world.time(), world.positions()));
    }

    fn finish(
        mut self,
        strain: StrainMeasure,
        model: &FeModel<2>,
        world: &World<2>,
        driven_nodes: Vec<usize>,
        floor_nodes: Vec<usize>,
        steps: usize,
    ) -> PushRollResult {
        let area_final = model.deformed_measure(&world.state().u);
        self.shapes
            .push(("final".into(), world.time(), world.positions()));
        PushRollResult {
            strain,
            area_initial: self.area_initial,
            area_pushed: self.area_pushed,
            area_rolled: self.area_rolled,
            area_final,
            area_ratio_final: area_final / self.area_initial,
            area_ratio_max: self.area_max / self.area_initial,
            rotation_rolled: self.rotation_rolled,
            history: self.history,
            shapes: self.shapes,
            mesh: model.mesh.clone(),
            driven_nodes,
            floor_nodes,
            steps,
        }
    }
}

/// Push and roll by contact ([`PushRollContact::Instruments`]): the plate
/// (a 6R × 0.2R box) starts with its lower face on the top of the disc,
/// moves down `speed · t_push`, sideways (−x) `speed · t_roll`, and is then
/// released (its contacts dropped, [`World::set_active`]); the floor (a static 6R × 0.2R box) has its upper
/// face at y = 0. κ switches when the plate has lost every contact (Eq.
/// 4.5). `driven_nodes` / `floor_nodes` of the result are the nodes in
/// contact with the plate / floor at the end of rolling.
fn push_and_roll_by_contact(
    strain: StrainMeasure,
    spec: &PushRollSpec,
    model: FeModel<2>,
) -> Result<PushRollResult, StudyError> {
    use crate::contact::instrument::{
        Instrument, InstrumentPath, InstrumentShape, ShapeSpec, Waypoint,
    };
    let r = spec.radius;
    let (v, tp, tr) = (spec.speed, spec.t_push, spec.t_roll);
    let plate_h = 0.2 * r;
    let shape = ShapeSpec {
        shape: InstrumentShape::Box,
        width: Some(6.0 * r),
        height: Some(plate_h),
        radius: None,
        length: None,
        points: None,
        segments: crate::contact::instrument::DEFAULT_SEGMENTS,
    };
    let wp = |t: f64, x: f64, y: f64| Waypoint {
        t,
        x,
        y,
        angle: 0.0,
    };
    let y0 = 2.0 * r + 0.5 * plate_h;
    let y1 = y0 - v * tp;
    let plate_path = InstrumentPath::new(
        "plate",
        vec![wp(0.0, 0.0, y0), wp(tp, 0.0, y1), wp(tp + tr, -v * tr, y1)],
    )
    .map_err(|e| StudyError::Option {
        field: "t_roll",
        message: e.to_string(),
    })?;
    let ierr = |e: crate::contact::InstrumentError| StudyError::Option {
        field: "radius",
        message: e.to_string(),
    };
    let plate =
        Instrument::new("plate", shape.clone(), plate_path, Some(true), false).map_err(ierr)?;
    let floor = Instrument::new(
        "floor",
        shape,
        InstrumentPath::fixed(0.0, -0.5 * plate_h, 0.0),
        Some(false),
        false,
    )
    .map_err(ierr)?;
    let t_end = tp + tr + spec.t_recover;
    let params = crate::scenario::scene::SceneParams {
        duration: t_end,
        dt: Some(spec.dt),
        dt_min: spec.dt,
        fix_bottom: false,
        switching: true,
        kappa_rule: crate::contact::kappa::KappaRule::AllLost,
        release_force: 0.0,
        max_iterations: 30,
        sample_interval: spec.dt,
        extra_instants: vec![tp, tp + tr],
        remesh: Default::default(),
    };
    let instruments = [plate, floor];
    let mut world = crate::scenario::scene::scene_world(&model, &instruments, &[], &params);
    let mut clock = crate::scenario::scene::scene_clock(&model, &instruments, &params);
    let mut rec = RollRecord::new(&model, &world);
    let (mut driven, mut floor_nodes) = (Vec::new(), Vec::new());
    while !clock.done(world.time()) {
        let plan = clock.plan(world.time());
        let out = world.step(
            plan.h,
            &StepInputs {
                t_end: plan.lands_on,
                ..StepInputs::default()
            },
        )?;
        let f = out.wrenches[0].force;
        rec.sample(&model, &world, [f.x, f.y]);
        clock.advance(&plan);
        if let Some(te) = plan.lands_on {
            if (te - tp).abs() < 1e-12 {
                rec.pushed(&model, &world);
            }
            if (te - (tp + tr)).abs() < 1e-12 {
                rec.rolled(&model, &world);
                for c in world.contacts() {
                    if c.instrument == 0 {
                        driven.push(c.node);
                    } else {
                        floor_nodes.push(c.node);
                    }
                }
                // release (thesis: the instrument is released after rolling)
                world.set_active(0, false);
            }
        }
    }
    let steps = world.steps();
    Ok(rec.finish(strain, &model, &world, driven, floor_nodes, steps))
}

// ---------------------------------------------------------------------------
// Displacement and force sweeps (thesis 3.2.3, Figs. 3.4, 3.5)

/// The 2D square object of the sweeps of Figs. 3.4 and 3.5 (its size,
/// density and Poisson's ratio are not stated in the thesis).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// Width = height of the square (m), > 0. Default 0.1.
    pub size: f64,
    /// Divisions per side, ≥ 2 (even, so a top centre node exists). Default 8.
    pub divisions: usize,
    /// Thickness (m), > 0. Default 0.01.
    pub thickness: f64,
    /// Density (kg/m³), > 0. Default 1000.
    pub density: f64,
    /// Material; default that of 3.2.3 (E1 = 200, E2 = 500, c1 = 8000,
    /// c2 = 5000, c3 = 100, γ = 0.4 chosen).
    pub material: FiveElement,
    /// Loading time (s), > 0. Default 2 (thesis).
    pub t_load: f64,
    /// Holding time (s) of the displacement sweep, ≥ 0. Default 2 (thesis).
    pub t_hold: f64,
    /// Recovery time after release (s), ≥ 0. Default 2.
    pub t_recover: f64,
    /// Number of top nodes pushed around the centre in the displacement
    /// sweep, ≥ 1 (thesis: 3); `usize::MAX` = the whole top edge.
    pub pushed_nodes: usize,
    /// Time step (s), > 0. Default 0.01.
    pub dt: f64,
}

impl Default for SweepSpec {
    fn default() -> Self {
        Self {
            size: 0.1,
            divisions: 8,
            thickness: 0.01,
            density: 1000.0,
            material: FiveElement::single(0.4, 200.0, 500.0, 8000.0, 5000.0, 100.0),
            t_load: 2.0,
            t_hold: 2.0,
            t_recover: 2.0,
            pushed_nodes: 3,
            dt: 0.01,
        }
    }
}

impl SweepSpec {
    fn model(&self, strain: StrainMeasure) -> Result<FeModel<2>, StudyError> {
        positive("size", self.size)?;
        positive("thickness", self.thickness)?;
        positive("density", self.density)?;
        positive("t_load", self.t_load)?;
        positive("dt", self.dt)?;
        if self.divisions < 2 || !self.divisions.is_multiple_of(2) {
            return Err(StudyError::Option {
                field: "divisions",
                message: format!("must be even and >= 2, got {}", self.divisions),
            });
        }
        if self.pushed_nodes == 0 {
            return Err(StudyError::Option {
                field: "pushed_nodes",
                message: "must be >= 1".into(),
            });
        }
        let mesh = rectangle(
            self.size,
            self.size,
            self.divisions,
            self.divisions,
            DiagonalPattern::Symmetric,
        )?;
        let opts = ModelOptions {
            thickness: self.thickness,
            strain,
            ..ModelOptions::default()
        };
        Ok(FeModel::new(
            mesh,
            vec![self.material],
            vec![self.density],
            opts,
        )?)
    }
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// The input: displacement (m) or force (N).
    pub input: f64,
    /// Displacement sweep: bottom force at the end of pushing (N,
    /// compressive +). Force sweep: upward displacement of the pulled corner
    /// at the end of pulling (m).
    pub loaded_output: f64,
    /// Displacement sweep: residual dent of the top centre node at the end
    /// (m). Force sweep: residual upward displacement of the corner (m).
    pub residual: f64,
    /// Final shape.
    pub final_shape: Vec<SVector<f64, 2>>,
}

/// Fig. 3.4: `pushed_nodes` top nodes around the centre pushed down to each
/// displacement `d` in `t_load`, held `t_hold`, released, recovery
/// `t_recover`; bottom fixed.
pub fn displacement_sweep(
    strain: StrainMeasure,
    spec: &SweepSpec,
    displacements: &[f64],
) -> Result<Vec<SweepPoint>, StudyError> {
    let model = spec.model(strain)?;
    let top = model.mesh.node_set("top").to_vec();
    let xc = 0.5 * spec.size;
    let mut by_dist = top.clone();
    by_dist.sort_by(|&a, &b| {
        let da = (model.mesh.nodes[a][0] - xc).abs();
        let db = (model.mesh.nodes[b][0] - xc).abs();
        da.total_cmp(&db)
    });
    let pushed: Vec<usize> = by_dist.iter().copied().take(spec.pushed_nodes).collect();
    let centre = by_dist[0];
    let mut out = Vec::new();
    for &d in displacements {
        positive("displacement", d)?;
        let mut world = kinematic_world(&model, true);
        world.set_external_load(vec![0.0; model.n_dofs()])?;
        for &n in &pushed {
            world.prescribe(n * 2, Trajectory::constant(0.0), "pusher");
            world.prescribe(
                n * 2 + 1,
                Trajectory::ramp_hold(0.0, -d / spec.t_load, 0.0, spec.t_load),
                "pusher",
            );
        }
        let mut fb = 0.0;
        advance(&mut world, spec.t_load, spec.dt, |w, out| {
            fb = w.bottom_force(out);
        })?;
        let t_rel = spec.t_load + spec.t_hold;
        advance(&mut world, t_rel, spec.dt, |_, _| {})?;
        world.remove_group("pusher");
        world.set_kappa(Kappa::Unloading);
        advance(&mut world, t_rel + spec.t_recover, spec.dt, |_, _| {})?;
        let st = world.state();
        out.push(SweepPoint {
            input: d,
            loaded_output: fb,
            residual: -st.u[centre * 2 + 1],
            final_shape: model.positions(&st.u),
        });
    }
    Ok(out)
}

/// Fig. 3.5: the top right corner pulled upward by a constant force `F` for
/// `t_load`, then released (recovery `t_recover`); bottom fixed.
pub fn force_sweep(
    strain: StrainMeasure,
    spec: &SweepSpec,
    forces: &[f64],
) -> Result<Vec<SweepPoint>, StudyError> {
    let model = spec.model(strain)?;
    let corner = *model
        .mesh
        .node_set("top")
        .iter()
        .max_by(|&&a, &&b| model.mesh.nodes[a][0].total_cmp(&model.mesh.nodes[b][0]))
        .ok_or(StudyError::Option {
            field: "divisions",
            message: "no top node".into(),
        })?;
    let mut out = Vec::new();
    for &force in forces {
        positive("force", force)?;
        let mut world = kinematic_world(&model, true);
        let mut f = vec![0.0; model.n_dofs()];
        f[corner * 2 + 1] = force;
        world.set_external_load(f)?;
        advance(&mut world, spec.t_load, spec.dt, |_, _| {})?;
        let loaded = world.state().u[corner * 2 + 1];
        world.set_external_load(vec![0.0; model.n_dofs()])?;
        world.set_kappa(Kappa::Unloading);
        advance(&mut world, spec.t_load + spec.t_recover, spec.dt, |_, _| {})?;
        let st = world.state();
        out.push(SweepPoint {
            input: force,
            loaded_output: loaded,
            residual: st.u[corner * 2 + 1],
            final_shape: model.positions(&st.u),
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// The sweets material 1 slab in 3D and the benchmark

/// Sweets material 1 object of thesis Table 6.2: W = 58.0 mm (x),
/// T = 12.0 mm (y), H = 59.5 mm (z), mass 52.43 g.
pub const SWEETS1_SIZE: [f64; 3] = [0.058, 0.012, 0.0595];
/// Mass of the sweets material 1 object (kg).
pub const SWEETS1_MASS: f64 = 0.05243;

/// The protocol of `config/trials/sweets-1-dual.toml`: whole top face pushed
/// 6 mm at 0.2 mm/s (28.87 s), held 182.06 s, recovery 40 s.
pub fn sweets1_protocol() -> ProtocolSpec {
    ProtocolSpec {
        push: PushMode::Top,
        push_width: None,
        velocity: 0.0002,
        displacement: Some(0.006),
        t_push: 28.87,
        t_hold: 182.06,
        t_recover: 40.0,
    }
}

/// A 3D box object `size = [W, T, H]` (m) meshed by
/// [`box_tets`]`(W, T, H, nx, ny, nz)` with one material and the density
/// `mass / (W T H)`; z up, node sets bottom/top/front/back/left/right.
pub fn slab_3d(
    size: [f64; 3],
    mass: f64,
    divisions: [usize; 3],
    material: FiveElement,
    strain: StrainMeasure,
) -> Result<FeModel<3>, StudyError> {
    positive("mass", mass)?;
    let mesh = box_tets(
        size[0],
        size[1],
        size[2],
        divisions[0],
        divisions[1],
        divisions[2],
    )?;
    let density = mass / (size[0] * size[1] * size[2]);
    let opts = ModelOptions {
        strain,
        ..ModelOptions::default()
    };
    Ok(FeModel::new(mesh, vec![material], vec![density], opts)?)
}

/// The sweets material 1 slab (Table 6.2 size and mass, preset
/// `sweets-1-dual`, Table 6.13) in 3D.
pub fn sweets1_slab(
    divisions: [usize; 3],
    strain: StrainMeasure,
) -> Result<FeModel<3>, StudyError> {
    let presets = MaterialPresets::shipped();
    let p = presets
        .get("sweets-1-dual")
        .map_err(|e| StudyError::Preset(e.to_string()))?;
    slab_3d(SWEETS1_SIZE, SWEETS1_MASS, divisions, p.params, strain)
}

/// Figures of one benchmark run.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchFigures {
    pub strain: StrainMeasure,
    pub divisions: [usize; 3],
    pub tetrahedra: usize,
    pub nodes: usize,
    pub dofs: usize,
    /// Simulated time (s).
    pub simulated: f64,
    /// Wall-clock time of the simulation (s), model construction excluded.
    pub wall: f64,
    /// simulated / wall.
    pub realtime_factor: f64,
    pub steps: usize,
    /// Numeric factorizations of step matrices over the run.
    pub factorizations: usize,
    /// Newton iterations over the run (0 for the linear strain).
    pub newton_iterations: usize,
    pub peak_bottom_force: f64,
    pub residual_top_center: f64,
    /// Peak resident set size of the whole process (KiB, VmHWM of
    /// /proc/self/status) after the run; None where unavailable. It is a
    /// process-wide high-water mark, so it includes earlier runs.
    pub peak_rss_kib: Option<u64>,
}

/// Peak resident set size of this process (KiB) from /proc/self/status.
pub fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Runs the sweets material 1 protocol ([`sweets1_protocol`], optionally
/// with a shorter hold `t_hold`) on the 3D slab with `divisions` and the
/// default implicit integrator, timing the run (one thread). Build in
/// release mode for meaningful figures.
pub fn bench_3d_slab(
    strain: StrainMeasure,
    divisions: [usize; 3],
    t_hold: Option<f64>,
) -> Result<BenchFigures, StudyError> {
    let model = sweets1_slab(divisions, strain)?;
    let mut spec = sweets1_protocol();
    if let Some(t) = t_hold {
        spec.t_hold = t;
    }
    let integ = IntegratorSettings::default();
    let start = Instant::now();
    let r = run_protocol(&model, &spec, &integ, 1.0, &[], |_| {})?;
    let wall = start.elapsed().as_secs_f64();
    let simulated = spec.total_time();
    Ok(BenchFigures {
        strain,
        divisions,
        tetrahedra: model.n_elements(),
        nodes: model.mesh.n_nodes(),
        dofs: model.n_dofs(),
        simulated,
        wall,
        realtime_factor: simulated / wall,
        steps: r.steps,
        factorizations: r.factorizations,
        newton_iterations: r.newton_iterations,
        peak_bottom_force: r.peak_bottom_force,
        residual_top_center: r.residual_top_center,
        peak_rss_kib: peak_rss_kib(),
    })
}
