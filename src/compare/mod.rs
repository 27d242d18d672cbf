//! Speed comparison with rapier's FEM soft bodies (cargo feature
//! `rapier-compare`, issue 3; figures in README-rapier.md).
//!
//! [`rapier_slab_benchmark`] builds the sweets material 1 slab of
//! [`crate::scenario::study::bench_3d_slab`] — the same tetrahedra from
//! [`box_tets`]`(W, T, H, nx, ny, nz)`, the same lumped nodal masses
//! `m_a = Σ_e ρ V_e / 4` with `ρ = mass / (W T H)` — as one rapier
//! `SoftBody` with [`SoftBodySolver::Fem`] (implicit Euler,
//! `(M + h D + h² K) Δv = b` per substep) and
//! [`SoftBodyCellModel::Corotational`] cells, and runs the push / hold /
//! release protocol of [`sweets1_protocol`] on it:
//!
//! * bottom nodes (z = 0) pinned (infinite mass, held in place);
//! * top nodes (z = H) pinned and moved kinematically to
//!   `z = H − v·min(t, t_push)` with `set_particle_kinematic_target` once
//!   per step (the exact prescribed position at the end of each step);
//! * at `t_push + t_hold` the top nodes are un-pinned (`set_particle_pinned(i,
//!   false)`, keeping their velocity, which is 0 during the hold) and the
//!   body recovers freely for `t_recover`;
//! * gravity off, no colliders (no contacts), sleeping disabled.
//!
//! The material is linear elastic (co-rotational) with Young's modulus
//! `E = E1 + E2` of preset `sweets-1-free` (the instantaneous modulus of the
//! five-element model: at t = 0⁺ the dashpots c2, c3 are
//! rigid, so the model answers with E1 ∥ E2) and Poisson ratio γ of that
//! preset. rapier has no viscoelastic law, so this is a *speed* comparison on
//! the same mesh and scene, not a comparison of physics.
//!
//! Reaction force: rapier does not expose the force a pinned particle
//! exerts (the FEM system treats it as a Dirichlet row internally). Only
//! rigid-body attachments report an impulse
//! ([`SoftParticleAttachment::impulse`]); [`RapierOptions::attach_bottom`]
//! replaces the pinned bottom by attachments to a fixed rigid body and then
//! reports `Σ impulse_z / h_substep` as the bottom force of the last substep
//! (compressive positive). The attachment is a soft point constraint, so
//! the bottom is slightly compliant in that mode.

use std::time::Instant;

use rapier3d_f64::prelude::*;

use crate::material::MaterialPresets;
use crate::mesh::box3d::box_tets;
use crate::mesh::signed_measure;
use crate::scenario::study::{peak_rss_kib, sweets1_protocol, SWEETS1_MASS, SWEETS1_SIZE};

/// Options of [`rapier_slab_benchmark_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct RapierOptions {
    /// Mesh divisions `[nx, ny, nz]` of [`box_tets`] (each ≥ 1; default
    /// `[12, 4, 18]`, 5184 tetrahedra).
    pub divisions: [usize; 3],
    /// Time step h (s), `0 < h ≤ 0.1`; default 0.01.
    pub dt: f64,
    /// rapier substeps per step (`IntegrationParameters::num_solver_iterations`),
    /// 1..=64; default 1 (one implicit-Euler FEM solve per step, as ours).
    pub substeps: usize,
    /// Hold time (s) replacing the protocol's 182.06 s when given (> 0);
    /// default None.
    pub t_hold: Option<f64>,
    /// Bottom nodes attached to a fixed rigid body instead of pinned, so the
    /// attachment impulses give the bottom reaction force; default false.
    pub attach_bottom: bool,
    /// Cell model (Corotational or NeoHookean); default Corotational.
    pub cell_model: SoftBodyCellModel,
}

impl Default for RapierOptions {
    fn default() -> Self {
        Self {
            divisions: [12, 4, 18],
            dt: 0.01,
            substeps: 1,
            t_hold: None,
            attach_bottom: false,
            cell_model: SoftBodyCellModel::Corotational,
        }
    }
}

impl RapierOptions {
    /// Checks the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), RapierError> {
        if self.divisions.contains(&0) {
            return Err(RapierError::Invalid(format!(
                "divisions must be at least 1 each, got {:?}",
                self.divisions
            )));
        }
        if !(self.dt > 0.0 && self.dt <= 0.1) {
            return Err(RapierError::Invalid(format!(
                "dt must be in (0, 0.1] s, got {}",
                self.dt
            )));
        }
        if !(1..=64).contains(&self.substeps) {
            return Err(RapierError::Invalid(format!(
                "substeps must be in 1..=64, got {}",
                self.substeps
            )));
        }
        if let Some(t) = self.t_hold {
            if !(t > 0.0 && t.is_finite()) {
                return Err(RapierError::Invalid(format!(
                    "t_hold must be positive and finite (s), got {t}"
                )));
            }
        }
        if self.cell_model == SoftBodyCellModel::Volume {
            return Err(RapierError::Invalid(
                "cell_model must be Corotational or NeoHookean (Volume has no Young modulus)"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// Errors of the rapier comparison.
#[derive(Debug, thiserror::Error)]
pub enum RapierError {
    #[error("rapier comparison: invalid option: {0}")]
    Invalid(String),
    #[error("rapier comparison: mesh: {0}")]
    Mesh(#[from] crate::mesh::MeshError),
    #[error("rapier comparison: material preset: {0}")]
    Preset(String),
    #[error("rapier comparison: simulation diverged at t = {t} s (non-finite particle position)")]
    Diverged { t: f64 },
}

/// Figures of one rapier run.
#[derive(Debug, Clone, PartialEq)]
pub struct RapierFigures {
    pub tets: usize,
    pub nodes: usize,
    pub steps: usize,
    /// Time step (s).
    pub dt: f64,
    pub substeps: usize,
    /// Simulated time (s).
    pub simulated: f64,
    /// Wall-clock time of the stepping loop (s), set-up excluded.
    pub wall_s: f64,
    /// simulated / wall_s.
    pub realtime_factor: f64,
    /// Peak RSS of the process after the run (KiB, VmHWM), None where
    /// unavailable; process-wide high-water mark.
    pub peak_rss_kib: Option<u64>,
    /// Top-centre node: initial z minus final z (m), the residual
    /// compression after recovery.
    pub residual_top_center: f64,
    /// Largest downward displacement of the top-centre node (m).
    pub max_top_displacement: f64,
    /// Peak bottom reaction force (N, compressive +) when
    /// `attach_bottom`, else None (not exposed for pinned particles).
    pub peak_bottom_force: Option<f64>,
    /// Bottom force at the end of the hold (N) when `attach_bottom`.
    pub bottom_force_end_of_hold: Option<f64>,
    /// What was run and what differs from ours.
    pub notes: String,
}

/// [`rapier_slab_benchmark_with`] with the default options, `divisions`
/// and `dt`.
pub fn rapier_slab_benchmark(divisions: [usize; 3], dt: f64) -> Result<RapierFigures, RapierError> {
    rapier_slab_benchmark_with(&RapierOptions {
        divisions,
        dt,
        ..RapierOptions::default()
    })
}

/// Runs the sweets material 1 protocol on the slab as a rapier FEM soft
/// body (see the module docs) and times the stepping loop (one thread).
pub fn rapier_slab_benchmark_with(opts: &RapierOptions) -> Result<RapierFigures, RapierError> {
    opts.validate()?;
    let [w, t_thick, h] = SWEETS1_SIZE;
    let [nx, ny, nz] = opts.divisions;
    let mesh = box_tets(w, t_thick, h, nx, ny, nz)?;
    let presets = MaterialPresets::shipped();
    let p = presets
        .get("sweets-1-free")
        .map_err(|e| RapierError::Preset(e.to_string()))?
        .params;
    let young = p.E1 + p.E2;
    let poisson = p.gamma;
    let density = SWEETS1_MASS / (w * t_thick * h);

    // Particles, lumped masses, positively oriented cells.
    let positions: Vec<Vector> = mesh
        .nodes
        .iter()
        .map(|x| Vector::new(x[0], x[1], x[2]))
        .collect();
    let mut masses = vec![0.0; mesh.n_nodes()];
    let mut cells = Vec::with_capacity(mesh.n_elements());
    for e in 0..mesh.n_elements() {
        let ids = mesh.element(e);
        let vol = signed_measure::<3>(&mesh.element_positions(e));
        let mut c = [ids[0] as u32, ids[1] as u32, ids[2] as u32, ids[3] as u32];
        if vol < 0.0 {
            c.swap(2, 3);
        }
        for &a in ids {
            masses[a] += density * vol.abs() / 4.0;
        }
        cells.push(c);
    }
    let bottom: Vec<usize> = mesh.node_set("bottom").to_vec();
    let top: Vec<usize> = mesh.node_set("top").to_vec();
    let centre = top
        .iter()
        .copied()
        .min_by(|&a, &b| {
            let d = |i: usize| {
                (mesh.nodes[i][0] - w / 2.0).powi(2) + (mesh.nodes[i][1] - t_thick / 2.0).powi(2)
            };
            d(a).total_cmp(&d(b))
        })
        .ok_or_else(|| RapierError::Invalid("mesh has no top nodes".into()))?;
    let z_top0 = h;

    let material = SoftBodyMaterial {
        young_modulus: young,
        poisson_ratio: poisson,
        ..SoftBodyMaterial::default()
    };
    let mut pinned: Vec<u32> = top.iter().map(|&i| i as u32).collect();
    if !opts.attach_bottom {
        pinned.extend(bottom.iter().map(|&i| i as u32));
    }
    let builder = SoftBodyBuilder::new(positions)
        .masses(masses)
        .cells(cells)
        .material(material)
        .cell_model(opts.cell_model)
        .solver(SoftBodySolver::Fem)
        .pinned_particles(pinned)
        .no_surface_collider()
        .gravity_scale(0.0)
        .can_sleep(false);

    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    world.integration_parameters.dt = opts.dt;
    world.integration_parameters.num_solver_iterations = opts.substeps;
    world.integration_parameters.length_unit = 0.01;
    let handle = world.insert_soft_body(builder);
    if opts.attach_bottom {
        let ground = world.bodies.insert(RigidBodyBuilder::fixed());
        let sb = world
            .soft_bodies
            .get_mut(handle)
            .ok_or_else(|| RapierError::Invalid("soft body not inserted".into()))?;
        for &i in &bottom {
            sb.attach_particle(i, ground, &world.bodies);
        }
    }

    let spec = sweets1_protocol();
    let t_hold = opts.t_hold.unwrap_or(spec.t_hold);
    let t_release = spec.t_push + t_hold;
    let total = t_release + spec.t_recover;
    let n_steps = (total / opts.dt).round() as usize;
    let h_sub = opts.dt / opts.substeps as f64;
    let mut released = false;
    let mut max_disp: f64 = 0.0;
    let mut peak_force: Option<f64> = None;
    let mut force_end_hold: Option<f64> = None;

    let start = Instant::now();
    for k in 0..n_steps {
        let t_end = (k + 1) as f64 * opts.dt;
        {
            let sb = world
                .soft_bodies
                .get_mut(handle)
                .ok_or_else(|| RapierError::Invalid("soft body vanished".into()))?;
            if !released && t_end > t_release + 0.5 * opts.dt {
                for &i in &top {
                    sb.set_particle_pinned(i, false);
                }
                released = true;
            }
            if !released {
                let z = z_top0 - spec.velocity * t_end.min(spec.t_push);
                for &i in &top {
                    let mut x = sb.particle_position(i);
                    x.z = z;
                    sb.set_particle_kinematic_target(i, x);
                }
            }
        }
        world.step();
        let sb = world
            .soft_bodies
            .get(handle)
            .ok_or_else(|| RapierError::Invalid("soft body vanished".into()))?;
        let zc = sb.particle_position(centre).z;
        if !zc.is_finite() {
            return Err(RapierError::Diverged { t: t_end });
        }
        max_disp = max_disp.max(z_top0 - zc);
        if opts.attach_bottom {
            // Impulse on the particle toward its anchor; the body pushes
            // the ground down by the opposite: compressive = -Σ J_z / h.
            let f: f64 = -sb
                .particle_attachments()
                .iter()
                .map(|a| a.impulse().z)
                .sum::<f64>()
                / h_sub;
            peak_force = Some(peak_force.map_or(f, |p: f64| p.max(f)));
            if !released {
                force_end_hold = Some(f);
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let sb = world
        .soft_bodies
        .get(handle)
        .ok_or_else(|| RapierError::Invalid("soft body vanished".into()))?;
    let residual = z_top0 - sb.particle_position(centre).z;
    let simulated = n_steps as f64 * opts.dt;
    let notes = format!(
        "rapier3d-f64 0.36 SoftBodySolver::Fem, {:?} cells, E = E1+E2 = {young:.4e} Pa, \
         nu = {poisson}, rho = {density:.2} kg/m^3, lumped masses, gravity off, no colliders, \
         no sleeping; bottom {}; top pinned and driven by kinematic targets, un-pinned at \
         t = {t_release:.2} s; linear (co-rotational) elasticity with rapier's default \
         elastic_damping_ratio {} — no five-element viscoelasticity, so the physics differ",
        opts.cell_model,
        if opts.attach_bottom {
            "attached to a fixed rigid body (reaction from attachment impulses)"
        } else {
            "pinned (reaction force not exposed by rapier)"
        },
        SoftBodyMaterial::default().elastic_damping_ratio,
    );
    Ok(RapierFigures {
        tets: mesh.n_elements(),
        nodes: mesh.n_nodes(),
        steps: n_steps,
        dt: opts.dt,
        substeps: opts.substeps,
        simulated,
        wall_s: wall,
        realtime_factor: simulated / wall,
        peak_rss_kib: peak_rss_kib(),
        residual_top_center: residual,
        max_top_displacement: max_disp,
        peak_bottom_force: peak_force,
        bottom_force_end_of_hold: force_end_hold,
        notes,
    })
}
