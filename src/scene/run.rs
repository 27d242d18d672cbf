//! The scene time loop: instruments, contact onset / constraints / loss,
//! κ switching, layered interfaces, narrow-contact remeshing.
//!
//! Each step t_n → t_{n+1} = t_n + h (implicit solver, constraints exact at
//! t_{n+1}):
//!
//! 1. solve with the current rows (fixed bottom, layer interfaces, contacts);
//! 2. **loss** (4.2.1.3): a contact whose force on the object points into the
//!    instrument (F·n < −`release_force`, n = outward instrument normal at the
//!    touched point) is adhesive — the instrument is leaving faster than the
//!    object recovers — and is released; re-solve;
//! 3. **onset** (4.2.1.1): every free node whose position at t_{n+1} lies in
//!    an instrument triangle (all three signed areas of Eq. 4.3 ≥ 0; parry
//!    AABB broad phase) starts contact: the touched point q (instrument
//!    frame) is where the node's motion relative to the instrument over the
//!    step entered the instrument (or, if it was already inside, the nearest
//!    boundary point), and two rows
//!    u_{P,k}(t) = (p(t) + R(θ(t)) q)_k − X_{P,k} make the node follow it
//!    (4.2.1.2, the limit ω → ∞ of Eq. 4.4); re-solve. For a `remesh`
//!    instrument touching for the first time, the instrument vertices inside
//!    the object are first inserted as boundary nodes (4.2.2) and follow
//!    their vertex;
//! 4. repeat 2–3 until nothing changes (at most `max_iterations`).
//!
//! Contact therefore starts in the step in which the instrument reaches the
//! node, and no free node is left inside an instrument at a step end (up to
//! the iteration cap). The multipliers of the contact rows are the contact
//! forces; per instrument their sum and torque about the reference point are
//! reported. κ (4.5): see [`KappaRule`].

use super::config::{KappaRule, SceneSetup};
use crate::contact::geometry::Locator;
use crate::contact::remesh::{remesh_with_points, RemeshError};
use crate::contact::Instrument;
use crate::fem::{ConstraintSet, FeModel, ImplicitSolver, State, Trajectory};
use crate::linalg::LinalgError;
use crate::material::Kappa;
use nalgebra::Vector2;
use std::sync::Arc;
use std::time::Instant;

/// Failures of a scene run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("linear solve failed at t = {t} s: {source}")]
    Solve {
        t: f64,
        #[source]
        source: LinalgError,
    },
    #[error("the simulation diverged at t = {0} s (non-finite state); use a smaller dt")]
    Diverged(f64),
    #[error("at t = {t} s: {source}")]
    Remesh {
        t: f64,
        #[source]
        source: RemeshError,
    },
}

/// One node in contact.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    pub node: usize,
    pub instrument: usize,
    /// Touched point and outward normal in the instrument frame.
    pub q: Vector2<f64>,
    pub n: Vector2<f64>,
    pub onset: f64,
}

/// One remeshing event.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RemeshEvent {
    pub t: f64,
    pub instrument: String,
    pub inserted: usize,
    pub nodes_before: usize,
    pub nodes_after: usize,
    /// Wall time of the remesh + transfer + model rebuild (s).
    pub wall_time: f64,
}

/// A snapshot: label, time, mesh triangles, node positions.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub label: String,
    pub t: f64,
    pub triangles: Vec<[usize; 3]>,
    pub positions: Vec<[f64; 2]>,
}

/// Everything a scene run produces.
#[derive(Debug, Clone)]
pub struct SceneResult {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Bottom (fixed nodes) force, compressive positive (N); 0 if no fixed bottom.
    pub bottom_force: Vec<f64>,
    /// Per sample, per instrument: [Fx, Fy, torque] — the force of the
    /// instrument on the object (N) and its moment about the instrument's
    /// reference point (N·m, counter-clockwise positive).
    pub instrument_forces: Vec<Vec<[f64; 3]>>,
    /// Per sample, per instrument: number of nodes in contact.
    pub contact_counts: Vec<Vec<usize>>,
    /// Per sample, per instrument: pose [x, y, angle].
    pub poses: Vec<Vec<[f64; 3]>>,
    pub snapshots: Vec<Snapshot>,
    /// Per instrument: first onset and last loss (s); loss None if still
    /// in contact at the end (or never touched).
    pub onset: Vec<Option<f64>>,
    pub loss: Vec<Option<f64>>,
    /// Every (time, node, instrument, true = onset / false = loss) event.
    pub events: Vec<(f64, usize, usize, bool)>,
    /// Time at which κ switched to −1, if it did; number of switches.
    pub kappa_switch: Option<f64>,
    pub kappa_switches: usize,
    /// Largest depth of any node inside any instrument at any step end (m).
    pub max_penetration: f64,
    /// Largest |u_a − u_b| over the layer interface pairs at any step end (m).
    pub max_interface_gap: f64,
    pub steps: usize,
    pub solves: usize,
    pub remeshes: Vec<RemeshEvent>,
    pub final_state: State,
    pub final_model: FeModel<2>,
    /// Seconds of wall time of the loop.
    pub wall_time: f64,
    /// KKT factorizations performed.
    pub factorizations: usize,
}

fn contact_rows(cons: &mut ConstraintSet, c: &Contact, inst: &Instrument, x_ref: Vector2<f64>) {
    let g = cons.group(&format!("contact:{}", inst.name));
    for k in 0..2 {
        let path = Arc::clone(&inst.path);
        let q = c.q;
        let xr = x_ref[k];
        let traj = Trajectory::new(move |t| {
            let pose = path.pose(t);
            let (s, co) = pose.angle.sin_cos();
            let rq = Vector2::new(co * q.x - s * q.y, s * q.x + co * q.y);
            let perp = Vector2::new(-rq.y, rq.x);
            let x = pose.p + rq;
            let v = pose.v + pose.omega * perp;
            let a = -pose.omega * pose.omega * rq;
            [x[k] - xr, v[k], a[k]]
        });
        cons.prescribe(c.node * 2 + k, traj, g);
    }
}

struct Built {
    cons: ConstraintSet,
    g_bottom: Option<usize>,
}

fn build_constraints(
    model: &FeModel<2>,
    fix_bottom: bool,
    pairs: &[(usize, usize)],
    contacts: &[Contact],
    instruments: &[Instrument],
) -> Built {
    let mut cons = ConstraintSet::new();
    let mut g_bottom = None;
    if fix_bottom {
        let g = cons.group("bottom");
        g_bottom = Some(g);
        for &n in model.mesh.node_set("bottom") {
            for k in 0..2 {
                cons.prescribe(n * 2 + k, Trajectory::constant(0.0), g);
            }
        }
    }
    crate::contact::layers::add_interface_rows(&mut cons, pairs);
    for inst in instruments {
        cons.group(&format!("contact:{}", inst.name));
    }
    for c in contacts {
        contact_rows(
            &mut cons,
            c,
            &instruments[c.instrument],
            model.mesh.nodes[c.node],
        );
    }
    Built { cons, g_bottom }
}

/// Outward normal at a polygon vertex: the normalized sum of the adjacent
/// edges' outward normals.
fn vertex_normal(v: &[Vector2<f64>], k: usize) -> Vector2<f64> {
    let n = v.len();
    let e1 = v[k] - v[(k + n - 1) % n];
    let e2 = v[(k + 1) % n] - v[k];
    let n1 = Vector2::new(e1.y, -e1.x).normalize();
    let n2 = Vector2::new(e2.y, -e2.x).normalize();
    (n1 + n2).normalize()
}

/// Contact rows by superposition on the base system (fixed bottom, layer
/// interfaces), so that contact changes need no new factorization.
///
/// The implicit step is linear in its inputs: with the base rows
/// homogeneous (targets 0), the step with extra prescribed dofs d_j is
/// x = x⁰ + Σ_j λ_j z_j, where x⁰ is the base step from the current state
/// and z_j the base step from the zero state under a unit force on dof d_j
/// (u, v, branch stresses and base multipliers all superpose). λ solves the
/// small dense system Σ_j z_j[d_i] λ_j = b_i(t_{n+1}) − u⁰[d_i] (the
/// Schur complement A K⁻¹ Aᵀ of the contact rows) and λ_j is the contact
/// force on dof d_j (N). This is exactly the KKT solution with the contact
/// rows added. Unit responses are cached per (h, κ, base pattern).
struct Stepper {
    solver: ImplicitSolver,
    key: Option<(u64, Kappa, u64)>,
    resp: std::collections::HashMap<usize, (State, Vec<f64>)>,
}

impl Stepper {
    fn new() -> Self {
        Self {
            solver: ImplicitSolver::new(),
            key: None,
            resp: Default::default(),
        }
    }

    fn reset(&mut self) {
        self.key = None;
        self.resp.clear();
    }

    #[allow(clippy::too_many_arguments)]
    fn contact_step(
        &mut self,
        model: &FeModel<2>,
        base: &ConstraintSet,
        state: &State,
        x0: &State,
        m0: &[f64],
        targets: &[(usize, f64)],
        h: f64,
    ) -> Result<(State, Vec<f64>, Vec<f64>), LinalgError> {
        let key = (h.to_bits(), state.kappa, base.pattern_id());
        if self.key != Some(key) {
            self.resp.clear();
            self.key = Some(key);
        }
        let n = model.n_dofs();
        for &(d, _) in targets {
            if !self.resp.contains_key(&d) {
                let mut zero = State::rest(n, model.n_elements(), FeModel::<2>::NV);
                zero.t = state.t;
                zero.kappa = state.kappa;
                let mut f = vec![0.0; n];
                f[d] = 1.0;
                let (z, rep) = self.solver.step(model, base, &zero, h, &f)?;
                self.resp.insert(d, (z, rep.multipliers));
            }
        }
        let m = targets.len();
        let mut next = x0.clone();
        let mut mult = m0.to_vec();
        if m == 0 {
            return Ok((next, mult, Vec::new()));
        }
        let mut sm = nalgebra::DMatrix::<f64>::zeros(m, m);
        let mut rhs = nalgebra::DVector::<f64>::zeros(m);
        for (j, &(dj, _)) in targets.iter().enumerate() {
            let z = &self.resp[&dj].0;
            for (i, &(di, _)) in targets.iter().enumerate() {
                sm[(i, j)] = z.u[di];
            }
        }
        for (i, &(di, b)) in targets.iter().enumerate() {
            rhs[i] = b - x0.u[di];
        }
        let lam = match sm.clone().cholesky() {
            Some(c) => c.solve(&rhs),
            None => sm.lu().solve(&rhs).ok_or(LinalgError::Factorization(
                "singular contact Schur complement (a node constrained twice?)".into(),
            ))?,
        };
        for (j, &(dj, _)) in targets.iter().enumerate() {
            let (z, zm) = &self.resp[&dj];
            let l = lam[j];
            for k in 0..n {
                next.u[k] += l * z.u[k];
                next.v[k] += l * z.v[k];
            }
            for (a, b) in next.branch.iter_mut().zip(&z.branch) {
                *a += l * b;
            }
            for (a, b) in mult.iter_mut().zip(zm) {
                *a += l * b;
            }
        }
        Ok((next, mult, lam.iter().copied().collect()))
    }
}

/// Runs a scene. `progress(fraction)` is called now and then.
pub fn run_scene(
    setup: &SceneSetup,
    mut progress: impl FnMut(f64),
) -> Result<SceneResult, RunError> {
    let start = Instant::now();
    let s = &setup.settings;
    let instruments = &setup.instruments;
    let ni = instruments.len();
    let mut model = setup.model.clone();
    let pairs = setup.interface_pairs.clone();
    let t_end = s.duration;
    let mut state = State::rest(model.n_dofs(), model.n_elements(), FeModel::<2>::NV);
    let mut f_ext = model.gravity_load();
    let mut contacts: Vec<Contact> = Vec::new();
    let mut built = build_constraints(&model, s.fix_bottom, &pairs, &[], instruments);
    let mut stepper = Stepper::new();

    // events: waypoint times, extra instants, end
    let mut events: Vec<f64> = instruments
        .iter()
        .flat_map(|i| i.path.kinks())
        .chain(setup.extra_instants.iter().copied())
        .filter(|&t| t > 0.0 && t < t_end)
        .collect();
    events.push(t_end);
    events.sort_by(|a, b| a.total_cmp(b));
    events.dedup_by(|a, b| (*a - *b).abs() < 1e-12);

    let materials = model.materials.clone();
    let tau_min = |kappa: Kappa| -> f64 {
        materials
            .iter()
            .flat_map(|m| {
                let e = m.branch_moduli();
                let c = m.branch_viscosities(kappa);
                [c[0] / e[0], c[1] / e[1]]
            })
            .fold(f64::INFINITY, f64::min)
    };
    let max_step = |kappa: Kappa| s.dt.unwrap_or_else(|| (tau_min(kappa) / 10.0).min(0.2));
    let mut h_max = max_step(Kappa::Loading);
    let mut h_cur = s.dt_min.min(h_max);
    let mut since_growth = 0usize;

    let n_samples_est = (t_end / setup.sample_interval) as usize + 2;
    let mut res_t = Vec::with_capacity(n_samples_est);
    let mut res_fb = Vec::with_capacity(n_samples_est);
    let mut res_fi: Vec<Vec<[f64; 3]>> = Vec::with_capacity(n_samples_est);
    let mut res_cc: Vec<Vec<usize>> = Vec::new();
    let mut res_pose: Vec<Vec<[f64; 3]>> = Vec::new();
    let pose_row = |t: f64| -> Vec<[f64; 3]> {
        instruments
            .iter()
            .map(|i| {
                let p = i.pose(t);
                [p.p.x, p.p.y, p.angle]
            })
            .collect()
    };
    let snapshot = |label: &str, t: f64, model: &FeModel<2>, u: &[f64]| Snapshot {
        label: label.to_string(),
        t,
        triangles: model
            .mesh
            .element_iter()
            .map(|e| [e[0], e[1], e[2]])
            .collect(),
        positions: model.positions(u).iter().map(|p| [p.x, p.y]).collect(),
    };
    let mut snapshots = vec![snapshot("initial", 0.0, &model, &state.u)];
    res_t.push(0.0);
    res_fb.push(0.0);
    res_fi.push(vec![[0.0; 3]; ni]);
    res_cc.push(vec![0; ni]);
    res_pose.push(pose_row(0.0));
    let mut next_sample = 1usize;
    let mut prev_t = 0.0;
    let mut prev_fb = 0.0;
    let mut prev_fi = vec![[0.0; 3]; ni];
    let mut prev_counts = vec![0usize; ni];

    let mut onset: Vec<Option<f64>> = vec![None; ni];
    let mut loss: Vec<Option<f64>> = vec![None; ni];
    let mut ev_log = Vec::new();
    let mut kappa_switch = None;
    let mut kappa_switches = 0usize;
    let mut had_driving_contact = false;
    let mut max_pen: f64 = 0.0;
    let mut max_gap: f64 = 0.0;
    let mut steps = 0usize;
    let mut solves = 0usize;
    let mut remeshes = Vec::new();
    let mut remeshed_inst = vec![false; ni];
    let mut ev_idx = 0usize;
    let mut last_progress = 0.0;
    let tol_area = 0.0;

    while state.t < t_end - 1e-12 {
        let next_event = events[ev_idx];
        let h_try = h_cur.min(h_max);
        let remaining = next_event - state.t;
        // land on events; keep h bit-identical when the event is one step
        // away up to rounding (the factorization cache is keyed by h)
        let h = if (remaining - h_try).abs() <= 1e-9 * h_try {
            h_try
        } else if remaining < h_try || remaining - h_try < 1e-9 * h_max {
            remaining
        } else {
            h_try
        };
        let t1 = state.t + h;
        let mut released_now: Vec<usize> = Vec::new();
        let mut iter = 0usize;
        let fixed: std::collections::HashSet<usize> = if s.fix_bottom {
            model.mesh.node_set("bottom").iter().copied().collect()
        } else {
            Default::default()
        };
        let (mut x0, mut rep0) = stepper
            .solver
            .step(&model, &built.cons, &state, h, &f_ext)
            .map_err(|source| RunError::Solve { t: state.t, source })?;
        solves += 1;
        let (mut next, base_mult, lambda) = loop {
            iter += 1;
            let targets: Vec<(usize, f64)> = contacts
                .iter()
                .flat_map(|c| {
                    let x = instruments[c.instrument].point_motion(&c.q, t1)[0];
                    let xr = model.mesh.nodes[c.node];
                    [(c.node * 2, x.x - xr.x), (c.node * 2 + 1, x.y - xr.y)]
                })
                .collect();
            let (next, base_mult, lambda) = stepper
                .contact_step(
                    &model,
                    &built.cons,
                    &state,
                    &x0,
                    &rep0.multipliers,
                    &targets,
                    h,
                )
                .map_err(|source| RunError::Solve { t: state.t, source })?;
            if !next.u.iter().all(|x| x.is_finite()) {
                return Err(RunError::Diverged(t1));
            }
            if iter >= s.max_iterations {
                break (next, base_mult, lambda);
            }
            // 2. losses
            let mut keep = Vec::with_capacity(contacts.len());
            let mut changed = false;
            for (ci, c) in contacts.iter().enumerate() {
                let f = Vector2::new(lambda[2 * ci], lambda[2 * ci + 1]);
                let n = instruments[c.instrument].pose(t1).rotation() * c.n;
                if f.dot(&n) < -s.release_force {
                    changed = true;
                    released_now.push(c.node);
                    ev_log.push((t1, c.node, c.instrument, false));
                } else {
                    keep.push(c.clone());
                }
            }
            if changed {
                contacts = keep;
                continue;
            }
            // 3. onsets
            let pos = model.positions(&next.u);
            let mut in_contact = vec![false; model.mesh.n_nodes()];
            for c in &contacts {
                in_contact[c.node] = true;
            }
            let mut new_contacts = Vec::new();
            let mut remesh_for: Option<usize> = None;
            for (ii, inst) in instruments.iter().enumerate() {
                let pose = inst.pose(t1);
                let (bl, bh) = inst.aabb(t1);
                for (node, x) in pos.iter().enumerate() {
                    if in_contact[node] || released_now.contains(&node) || fixed.contains(&node) {
                        continue;
                    }
                    if x.x < bl.x || x.y < bl.y || x.x > bh.x || x.y > bh.y {
                        continue;
                    }
                    let q = pose.inverse_apply(x);
                    if q.norm() > inst.radius * (1.0 + 1e-9) || !inst.contains_local(&q, tol_area) {
                        continue;
                    }
                    if inst.remesh && !remeshed_inst[ii] {
                        remesh_for = Some(ii);
                        break;
                    }
                    // touched point: where the node's motion relative to
                    // the instrument entered it; else the nearest boundary point
                    let xp = model.mesh.nodes[node]
                        + Vector2::new(state.u[node * 2], state.u[node * 2 + 1]);
                    let q_prev = inst.pose(state.t).inverse_apply(&xp);
                    let (qb, n) = inst
                        .entry_point(&q_prev, &q)
                        .unwrap_or_else(|| inst.project_local(&q));
                    in_contact[node] = true;
                    new_contacts.push(Contact {
                        node,
                        instrument: ii,
                        q: qb,
                        n,
                        onset: t1,
                    });
                }
                if remesh_for.is_some() {
                    break;
                }
            }
            if let Some(ii) = remesh_for {
                // 4.2.2: instrument vertices inside the deformed object at
                // t_{n+1}, mapped back to the reference configuration
                let inst = &instruments[ii];
                let wv = inst.world_vertices(t1);
                let loc = Locator::new(&model.mesh, pos.clone());
                let mut refs = Vec::new();
                let mut verts = Vec::new();
                for (k, x) in wv.iter().enumerate() {
                    if let Some((e, w)) = loc.locate(x) {
                        if w.iter().all(|&wi| wi >= -1e-9) {
                            let ids = model.mesh.element(e);
                            let xr = model.mesh.nodes[ids[0]] * w[0]
                                + model.mesh.nodes[ids[1]] * w[1]
                                + model.mesh.nodes[ids[2]] * w[2];
                            refs.push(xr);
                            verts.push(k);
                        }
                    }
                }
                remeshed_inst[ii] = true;
                if !refs.is_empty() {
                    let t0 = Instant::now();
                    let before = model.mesh.n_nodes();
                    let r = remesh_with_points(&model, &state, &refs, &setup.remesh)
                        .map_err(|source| RunError::Remesh { t: state.t, source })?;
                    let mut moved = Vec::new();
                    for c in &contacts {
                        if let Some(nn) = r.old_to_new[c.node] {
                            moved.push(Contact {
                                node: nn,
                                ..c.clone()
                            });
                        }
                    }
                    for (j, &nn) in r.inserted.iter().enumerate() {
                        if moved.iter().any(|c| c.node == nn) {
                            continue;
                        }
                        let k = verts[j];
                        moved.push(Contact {
                            node: nn,
                            instrument: ii,
                            q: inst.vertices[k],
                            n: vertex_normal(&inst.vertices, k),
                            onset: t1,
                        });
                        ev_log.push((t1, nn, ii, true));
                    }
                    contacts = moved;
                    model = r.model;
                    state = r.state;
                    f_ext = model.gravity_load();
                    remeshes.push(RemeshEvent {
                        t: state.t,
                        instrument: inst.name.clone(),
                        inserted: refs.len(),
                        nodes_before: before,
                        nodes_after: model.mesh.n_nodes(),
                        wall_time: t0.elapsed().as_secs_f64(),
                    });
                    if onset[ii].is_none() {
                        onset[ii] = Some(t1);
                    }
                    released_now.clear();
                }
                built = build_constraints(&model, s.fix_bottom, &pairs, &[], instruments);
                stepper.reset();
                let (a, b) = stepper
                    .solver
                    .step(&model, &built.cons, &state, h, &f_ext)
                    .map_err(|source| RunError::Solve { t: state.t, source })?;
                x0 = a;
                rep0 = b;
                solves += 1;
                continue;
            }
            if !new_contacts.is_empty() {
                for c in &new_contacts {
                    ev_log.push((t1, c.node, c.instrument, true));
                    if onset[c.instrument].is_none() {
                        onset[c.instrument] = Some(t1);
                    }
                }
                contacts.extend(new_contacts);
                continue;
            }
            break (next, base_mult, lambda);
        };
        steps += 1;
        let at_event = (t1 - next_event).abs() < 1e-9 * h.max(1e-12) || t1 >= next_event;
        next.t = if at_event { next_event } else { t1 };

        // per-instrument forces and torques
        let mut fi = vec![[0.0; 3]; ni];
        let mut counts = vec![0usize; ni];
        for (ci, c) in contacts.iter().enumerate() {
            let f = Vector2::new(lambda[2 * ci], lambda[2 * ci + 1]);
            let inst = &instruments[c.instrument];
            let pose = inst.pose(next.t);
            let arm = pose.rotation() * c.q;
            fi[c.instrument][0] += f.x;
            fi[c.instrument][1] += f.y;
            fi[c.instrument][2] += arm.x * f.y - arm.y * f.x;
            counts[c.instrument] += 1;
        }
        let fb = built
            .g_bottom
            .map(|g| built.cons.group_forces(2, &base_mult)[g][1])
            .unwrap_or(0.0);
        // losses per instrument: the step at which its count drops to 0
        for ii in 0..ni {
            if counts[ii] == 0 && prev_counts[ii] > 0 {
                loss[ii] = Some(next.t);
            } else if counts[ii] > 0 {
                loss[ii] = None;
            }
        }
        prev_counts.clone_from(&counts);
        // penetration and interface gap
        let pos = model.positions(&next.u);
        for inst in instruments {
            let (bl, bh) = inst.aabb(next.t);
            for x in &pos {
                if x.x >= bl.x && x.y >= bl.y && x.x <= bh.x && x.y <= bh.y {
                    max_pen = max_pen.max(inst.depth(x, next.t));
                }
            }
        }
        for &(a, b) in &pairs {
            let d = ((next.u[a * 2] - next.u[b * 2]).powi(2)
                + (next.u[a * 2 + 1] - next.u[b * 2 + 1]).powi(2))
            .sqrt();
            max_gap = max_gap.max(d);
        }
        // κ (Eq. 4.5)
        let driving: Vec<&Contact> = contacts
            .iter()
            .filter(|c| instruments[c.instrument].drives_kappa)
            .collect();
        if !driving.is_empty() {
            had_driving_contact = true;
        }
        if s.switching && next.kappa == Kappa::Loading && had_driving_contact {
            let switch = match s.kappa_rule {
                KappaRule::AllLost => driving.is_empty(),
                KappaRule::Unloading => {
                    driving.is_empty()
                        || driving.iter().all(|c| {
                            let inst = &instruments[c.instrument];
                            let pose = inst.pose(next.t);
                            let [_, v, _] = inst.point_motion(&c.q, next.t);
                            v.dot(&(pose.rotation() * c.n)) < 0.0
                        })
                }
            };
            if switch {
                next.kappa = Kappa::Unloading;
                kappa_switch = Some(next.t);
                kappa_switches += 1;
                h_max = max_step(Kappa::Unloading);
            }
        }
        // samples (linear interpolation between step ends)
        loop {
            let ts = next_sample as f64 * setup.sample_interval;
            if ts > next.t + 1e-12 || ts > t_end + 1e-12 {
                break;
            }
            let w = if next.t > prev_t {
                (ts - prev_t) / (next.t - prev_t)
            } else {
                1.0
            };
            res_t.push(ts);
            res_fb.push(prev_fb + w * (fb - prev_fb));
            res_fi.push(
                (0..ni)
                    .map(|i| {
                        let mut o = [0.0; 3];
                        for k in 0..3 {
                            o[k] = prev_fi[i][k] + w * (fi[i][k] - prev_fi[i][k]);
                        }
                        o
                    })
                    .collect(),
            );
            res_cc.push(counts.clone());
            res_pose.push(pose_row(ts));
            next_sample += 1;
        }
        prev_t = next.t;
        prev_fb = fb;
        prev_fi = fi;
        state = next;
        since_growth += 1;
        if since_growth >= 2 && h_cur < h_max {
            h_cur = (2.0 * h_cur).min(h_max);
            since_growth = 0;
        }
        if at_event {
            let te = events[ev_idx];
            ev_idx = (ev_idx + 1).min(events.len() - 1);
            if setup.extra_instants.iter().any(|&x| (x - te).abs() < 1e-12) {
                snapshots.push(snapshot(&format!("t={te}"), te, &model, &state.u));
            }
        }
        let frac = state.t / t_end;
        if frac - last_progress > 0.01 {
            progress(frac);
            last_progress = frac;
        }
    }
    if res_t.last().is_some_and(|&t| t < t_end - 1e-9) {
        res_t.push(t_end);
        res_fb.push(prev_fb);
        res_fi.push(prev_fi.clone());
        res_cc.push(res_cc.last().cloned().unwrap_or_default());
        res_pose.push(pose_row(t_end));
    }
    snapshots.push(snapshot("final", t_end, &model, &state.u));
    progress(1.0);
    Ok(SceneResult {
        t: res_t,
        bottom_force: res_fb,
        instrument_forces: res_fi,
        contact_counts: res_cc,
        poses: res_pose,
        snapshots,
        onset,
        loss,
        events: ev_log,
        kappa_switch,
        kappa_switches,
        max_penetration: max_pen,
        max_interface_gap: max_gap,
        steps,
        solves,
        remeshes,
        final_state: state,
        final_model: model,
        wall_time: start.elapsed().as_secs_f64(),
        factorizations: stepper.solver.factorizations,
    })
}
