//! The one simulation: a [`World<D>`] (D = 2 or 3) holds the FE model, its
//! state, the constraints, the instruments with their motions, the contact
//! set and the κ state, and advances by one explicit call,
//! [`World::step`]`(h, &inputs)`. Whoever owns the loop — a scenario with
//! its [`clock::Clock`], a test, a physics thread of the ROS node, a rapier
//! hand — calls it; nothing in it owns time.
//!
//! One step t_n → t_{n+1} = t_n + h (implicit solver, constraints exact at
//! t_{n+1}):
//!
//! 1. instruments whose pose is set in `inputs` take it for t_{n+1} (others
//!    follow their scripted path);
//! 2. solve with the current rows (fixed bottom, layer interfaces, kinematic
//!    groups, contacts);
//! 3. **loss** (4.2.1.3): a contact whose force on the object points into
//!    the instrument (F·n < −`release_force`) is released; re-solve;
//! 4. **onset** (4.2.1.1): every free node whose position at t_{n+1} lies in
//!    an instrument (signed areas, Eq. 4.3, in 2D; signed volumes in 3D;
//!    AABB broad phase) starts contact at the point where its motion relative
//!    to the instrument entered it (else the nearest boundary point), and D
//!    rows make it follow that point ([`ContactLaw::Stick`]; Coulomb
//!    instruments: see "Friction" below); re-solve. A
//!    `remesh` instrument touching for the first time first has its vertices
//!    inside the object inserted as nodes (4.2.2, 2D only);
//! 5. stick ↔ slip switches and the friction force of Coulomb contacts
//!    ("Friction" below); repeat 3–5 until nothing changes (at most
//!    `max_iterations` passes);
//! 6. κ switch by the rule (Eq. 4.5), forces and wrenches.
//!
//! Contact rows are solved by superposition of cached unit responses on the
//! base system when the step is linear (Cauchy strain, implicit
//! integrator), else they are put into the KKT system; both give the same
//! solution. A Newton iteration that does not converge is an error.
//!
//! # Friction
//!
//! Each instrument has a [`ContactLaw`] ([`World::set_contact_law`]; a
//! scene's `friction` field; default [`ContactSettings::law`]). Under
//! [`ContactLaw::Stick`] everything above holds unchanged (thesis
//! 4.2.1.2). Under [`ContactLaw::Coulomb`] a contact is in one of two modes
//! ([`StickSlip`]):
//!
//! * **stick**: the D rows u_node = p + R q − X of 4.2.1.2. After a solve,
//!   with f the contact force on the object and n the outward instrument
//!   normal at the anchor, f_n = f·n, f_t = f − f_n n: if |f_t| > μ f_n the
//!   contact turns to slip, its slip direction ŝ = −f_t/|f_t| (the node
//!   slips against the force that held it; [`classify`]).
//! * **slip**: one row n·(u_node − (p + R q − X)) = 0 (a general
//!   constraint row) and the friction force μ f_n t̂ on the node, t̂ = −ŝ.
//!   On the superposition path the friction is implicit in f_n: the row's
//!   multiplier λ = f_n applies the force λ (n + μ t̂) (a non-symmetric
//!   Schur complement, LU), so |f_t| = μ f_n holds exactly in every solve.
//!   On the KKT path (nonlinear strain) the force is a load lagged by one
//!   pass, μ f_n⁽ᵏ⁻¹⁾ t̂, and the passes repeat until it changes by less
//!   than 1e-9 of the largest contact force: a fixed point that converges
//!   while f_n depends weakly on the friction load (measured: a few passes
//!   on a sliding block); if it does not settle within `max_iterations` the
//!   last solve is kept and [`StepOutput::settled`] is false.
//!   The direction ŝ is held within a step (explicit in the direction,
//!   implicit in the magnitude): it is the node's slip relative to the
//!   instrument surface over the previous step (or the stick force's at the
//!   transition). After the step the anchor q moves to where the node is,
//!   projected onto the instrument surface, so a later stick holds it
//!   there, and ŝ is updated from the step's slip.
//! * **slip → stick**: when the step's relative tangential slip reverses
//!   (against ŝ) or its speed falls below [`ContactSettings::stick_speed`],
//!   the contact sticks again at its anchor (once per step per contact; if
//!   the stick force is then outside the cone it slips again and stays so
//!   for the step, which bounds stick–slip chatter within a step).
//! * **onset**: a node that enters a Coulomb instrument with a tangential
//!   speed ≥ `stick_speed` relative to its surface starts in slip (anchored
//!   at its projected start position, ŝ along that speed); slower nodes
//!   start in stick at the nearest surface point. (Sticking the entry point
//!   of a sliding node, as 4.2.1.1 does for the stick law, pulls it back
//!   along the surface and feeds energy into rocking modes.)
//! * **loss** as for sticking contacts: F·n < −release_force (4.2.1.3).
//!
//! Limits: rate-independent Coulomb friction (one μ, static = kinetic), the
//! slip direction lags one step (an O(h) error where the slip direction
//! turns), and a node touching two instruments is held by the first.

pub mod clock;
pub mod dim;
mod superpose;

pub use clock::{Clock, PlannedStep, Sampler};
pub use dim::{Dim, DimOps};

use crate::contact::contacts::{Contact, ContactEvent, ContactEventKind, RemeshEvent, StickSlip};
use crate::contact::friction::{classify, split, ContactMode};
use crate::contact::kappa::{KappaControl, KappaRule, KappaState};
use crate::contact::law::ContactLaw;
use crate::contact::motion::{Motion, RigidPose};
use crate::contact::remesh::{RemeshError, RemeshOptions};
use crate::contact::shape::ContactShape;
use crate::fem::{ConstraintSet, FeModel, ImplicitSolver, Rk4Solver, State, Trajectory};
use crate::linalg::LinalgError;
use crate::material::Kappa;
use nalgebra::{SVector, Vector3};
use std::time::Instant;
use superpose::Superposition;

/// Relative tolerance of the friction fixed point: passes repeat until no
/// slipping contact's friction force changes by more than this times the
/// largest contact force of the pass.
const FRICTION_RTOL: f64 = 1e-9;

/// The instrument type of dimension D.
pub type InstrumentOf<const D: usize> = <Dim<D> as DimOps<D>>::Instrument;

/// Failures of a step.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error("linear solve failed at t = {t} s: {source}")]
    Solve {
        t: f64,
        #[source]
        source: LinalgError,
    },
    #[error("the simulation diverged at t = {t} s (non-finite state); use a smaller dt")]
    Diverged { t: f64 },
    #[error("the Newton iteration of the step ending at t = {t} s did not converge in {iterations} iterations (constraint residual {residual:e} m); use a smaller dt")]
    NewtonNotConverged {
        t: f64,
        iterations: usize,
        residual: f64,
    },
    #[error("at t = {t} s: {source}")]
    Remesh {
        t: f64,
        #[source]
        source: RemeshError,
    },
    #[error("step input: {0}")]
    Input(String),
}

/// The time integrator of a world.
// One integrator per world, held inline (never in a collection): the size
// difference between the variants costs nothing.
#[allow(clippy::large_enum_variant)]
pub enum Integrator {
    /// Backward Euler + exact exponential branch update, exact constraints.
    Implicit(ImplicitSolver),
    /// Classical Runge–Kutta with constraint stabilization (no contacts).
    Rk4(Rk4Solver),
}

impl Integrator {
    fn step<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        h: f64,
        f_ext: &[f64],
    ) -> Result<(State, crate::fem::StepReport), LinalgError> {
        match self {
            Integrator::Implicit(s) => s.step(model, cons, state, h, f_ext),
            Integrator::Rk4(s) => s.step(model, cons, state, h, f_ext),
        }
    }

    /// Factorizations performed so far (implicit only).
    pub fn factorizations(&self) -> usize {
        match self {
            Integrator::Implicit(s) => s.factorizations,
            Integrator::Rk4(_) => 0,
        }
    }
}

/// Contact settings of a world.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSettings {
    /// A contact is released when F·n < −release_force (N), ≥ 0. Default 0.
    pub release_force: f64,
    /// Solve / release / onset passes per step, ≥ 2. Default 30.
    pub max_iterations: usize,
    /// Who switches κ. Default the contacts, by Eq. 4.5.
    pub kappa: KappaControl,
    /// The contact law of every instrument that has none of its own
    /// ([`crate::contact::shape::ContactShape::contact_law`]); change one
    /// with [`World::set_contact_law`]. Default sticking.
    pub law: ContactLaw,
    /// Slip → stick: a slipping contact sticks again when its slip speed
    /// relative to the instrument surface falls below this (m/s), > 0.
    /// Default 1e-5.
    pub stick_speed: f64,
    /// Narrow-area remeshing options (2D).
    pub remesh: RemeshOptions,
}

impl Default for ContactSettings {
    fn default() -> Self {
        Self {
            release_force: 0.0,
            max_iterations: 30,
            kappa: KappaControl::Contact(KappaRule::AllLost),
            law: ContactLaw::Stick,
            stick_speed: 1e-5,
            remesh: RemeshOptions::default(),
        }
    }
}

/// What the caller sets for one step.
#[derive(Debug, Clone, Default)]
pub struct StepInputs<const D: usize> {
    /// (instrument index, pose X_WI and velocity at the end of the step):
    /// replaces the scripted path of that instrument from this step on,
    /// until set again or [`World::follow_script`] is called.
    pub poses: Vec<(usize, RigidPose<D>)>,
    /// Exact end time of the step, to land on an event without rounding
    /// drift (must be within 1e-9 h of t + h). Default t + h.
    pub t_end: Option<f64>,
}

/// Force and moment of one instrument on the object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench<const D: usize> {
    /// Σ of its contact forces on the object (N).
    pub force: SVector<f64, D>,
    /// Σ (R q) × f about the instrument's reference point (N·m); 2D: z only.
    pub moment: Vector3<f64>,
    /// Nodes in contact.
    pub contacts: usize,
    /// Σ f·n over its contacts (N): the normal force sum, n the outward
    /// instrument normal at each touched point (≥ 0 while it presses).
    pub normal: f64,
    /// Σ f_t (N, world): the tangential (friction) force sum.
    pub tangential: SVector<f64, D>,
    /// Σ |f_t| (N): equals μ · (normal sum of the slipping contacts) for the
    /// slipping contacts.
    pub tangential_magnitude: f64,
    /// Contacts in slip (Coulomb law).
    pub slipping: usize,
}

/// What one step produces.
#[derive(Debug, Clone)]
pub struct StepOutput<const D: usize> {
    /// End time of the step (s).
    pub t: f64,
    /// Force of each base constraint group on the object (N, per component;
    /// indices of [`World::group`]).
    pub group_forces: Vec<Vec<f64>>,
    /// Per instrument.
    pub wrenches: Vec<Wrench<D>>,
    /// Onsets and losses of this step.
    pub events: Vec<ContactEvent>,
    /// Whether κ switched to −1 in this step.
    pub kappa_switched: bool,
    /// Remeshing done in this step.
    pub remesh: Option<RemeshEvent>,
    /// Largest depth of a node inside an instrument at the step end (m).
    pub penetration: f64,
    /// Largest |u_a − u_b| over the layer interface pairs (m).
    pub interface_gap: f64,
    /// Linear solves of this step.
    pub solves: usize,
    /// Newton iterations of this step (nonlinear strain measures).
    pub newton_iterations: usize,
    /// Solve / release / onset / stick–slip passes of this step.
    pub passes: usize,
    /// False if the passes hit `max_iterations` before contacts, modes and
    /// friction forces stopped changing (the last solve is kept).
    pub settled: bool,
}

/// A simulated object with its constraints and instruments, stepped from
/// outside.
pub struct World<const D: usize>
where
    Dim<D>: DimOps<D>,
{
    model: FeModel<D>,
    state: State,
    f_ext: Vec<f64>,
    fix_bottom: bool,
    interface_pairs: Vec<(usize, usize)>,
    /// Fixed bottom, interfaces, kinematic groups (contact rows excluded).
    base: ConstraintSet,
    /// base + contact rows (KKT mode only).
    cons: ConstraintSet,
    cons_valid: bool,
    g_bottom: Option<usize>,
    fixed: Vec<bool>,
    instruments: Vec<InstrumentOf<D>>,
    motion: Vec<Motion<D>>,
    /// Contact law per instrument.
    laws: Vec<ContactLaw>,
    contacts: Vec<Contact<D>>,
    settings: ContactSettings,
    integrator: Integrator,
    superpose: Option<Superposition>,
    kappa: KappaState,
    remeshed: Vec<bool>,
    active: Vec<bool>,
    onset: Vec<Option<f64>>,
    loss: Vec<Option<f64>>,
    prev_counts: Vec<usize>,
    steps: usize,
    solves: usize,
}

const _: () = {
    const fn assert_send<T: Send>() {}
    assert_send::<World<2>>();
    assert_send::<World<3>>();
};

impl<const D: usize> World<D>
where
    Dim<D>: DimOps<D>,
{
    /// A world at rest at t = 0: `model`, the bottom node set fixed if
    /// `fix_bottom`, layer `interface_pairs` (u_a = u_b, 2D), `instruments`
    /// on their scripted paths, the implicit integrator.
    pub fn new(
        model: FeModel<D>,
        fix_bottom: bool,
        interface_pairs: Vec<(usize, usize)>,
        instruments: Vec<InstrumentOf<D>>,
        settings: ContactSettings,
    ) -> Self {
        let state = State::rest(model.n_dofs(), model.n_elements(), FeModel::<D>::NV);
        let f_ext = model.gravity_load();
        let ni = instruments.len();
        let laws = instruments
            .iter()
            .map(|i| i.contact_law().unwrap_or(settings.law))
            .collect();
        let mut w = Self {
            model,
            state,
            f_ext,
            fix_bottom,
            interface_pairs,
            base: ConstraintSet::new(),
            cons: ConstraintSet::new(),
            cons_valid: false,
            g_bottom: None,
            fixed: Vec::new(),
            instruments,
            motion: vec![Motion::Scripted; ni],
            laws,
            contacts: Vec::new(),
            settings,
            integrator: Integrator::Implicit(ImplicitSolver::new()),
            superpose: None,
            kappa: KappaState {
                had_driving_contact: false,
                switch_time: None,
                switches: 0,
            },
            remeshed: vec![false; ni],
            active: vec![true; ni],
            onset: vec![None; ni],
            loss: vec![None; ni],
            prev_counts: vec![0; ni],
            steps: 0,
            solves: 0,
        };
        w.build_base();
        w.choose_solution();
        w
    }

    /// Uses RK4 (ω = `omega` 1/s) instead of the implicit integrator; only
    /// for worlds without instruments.
    pub fn with_rk4(mut self, omega: f64) -> Self {
        self.integrator = Integrator::Rk4(Rk4Solver::new(omega));
        self.choose_solution();
        self
    }

    /// Solves contact rows in the KKT system (`false`) instead of by
    /// superposition of cached unit responses (`true`, the default where
    /// the step is linear). Superposition costs one solve and one stored
    /// state per contact dof, which is fast for tens of contacts; with
    /// hundreds (a 3D object resting on a table) the KKT system, which
    /// refactors only when the contact set changes, is faster and far
    /// smaller. With the KKT system the implicit solver keeps one symbolic
    /// structure for every contact set and solves a set a few contact dofs
    /// away from the last factorized one as a low-rank update of it
    /// ([`ImplicitSolver::stable_structure`]).
    pub fn set_superposition(&mut self, on: bool) {
        if on {
            self.choose_solution();
        } else {
            self.superpose = None;
            self.cons_valid = false;
        }
        if let Integrator::Implicit(s) = &mut self.integrator {
            s.stable_structure = !on;
        }
    }

    fn choose_solution(&mut self) {
        let linear = self.model.options.strain.is_linear();
        self.superpose = (linear && matches!(self.integrator, Integrator::Implicit(_)))
            .then(Superposition::default);
    }

    fn build_base(&mut self) {
        let mut cons = ConstraintSet::new();
        self.g_bottom = None;
        self.fixed = vec![false; self.model.mesh.n_nodes()];
        if self.fix_bottom {
            let g = cons.group("bottom");
            self.g_bottom = Some(g);
            for &n in self.model.mesh.node_set("bottom") {
                self.fixed[n] = true;
                for k in 0..D {
                    cons.prescribe(n * D + k, Trajectory::constant(0.0), g);
                }
            }
        }
        if !self.interface_pairs.is_empty() {
            let g = cons.group("interface");
            for &(a, b) in &self.interface_pairs {
                for k in 0..D {
                    cons.push(
                        vec![(a * D + k, 1.0), (b * D + k, -1.0)],
                        Trajectory::constant(0.0),
                        g,
                    );
                }
            }
        }
        for inst in &self.instruments {
            cons.group(&format!("contact:{}", inst.name()));
        }
        // kinematic groups added by the driver survive a rebuild
        for row in &self.base.rows {
            let name = &self.base.groups[row.group];
            if name != "bottom" && name != "interface" && !name.starts_with("contact:") {
                let g = cons.group(name);
                cons.push(row.terms.clone(), row.target.clone(), g);
            }
        }
        self.base = cons;
        self.cons_valid = false;
    }

    /// Prescribes `dof` (node · D + component) to follow `target` (m) in the
    /// kinematic group `group` (created if new; e.g. a protocol's pusher).
    pub fn prescribe(&mut self, dof: usize, target: Trajectory, group: &str) {
        let g = self.base.group(group);
        self.base.prescribe(dof, target, g);
        self.cons_valid = false;
    }

    /// Removes every row of a kinematic group (e.g. release of a pusher).
    pub fn remove_group(&mut self, group: &str) {
        if let Some(g) = self.base.groups.iter().position(|n| n == group) {
            self.base.remove_group(g);
            self.cons_valid = false;
        }
    }

    /// Index of a base constraint group ("bottom", "interface",
    /// "contact:<name>", or a kinematic group), for
    /// [`StepOutput::group_forces`].
    pub fn group(&self, name: &str) -> Option<usize> {
        self.base.groups.iter().position(|n| n == name)
    }

    /// Sets κ (e.g. −1 at a protocol's release, Eq. 2.31).
    pub fn set_kappa(&mut self, kappa: Kappa) {
        self.state.kappa = kappa;
    }

    /// Replaces the external load (N per dof; default gravity).
    pub fn set_external_load(&mut self, f_ext: Vec<f64>) -> Result<(), WorldError> {
        if f_ext.len() != self.model.n_dofs() {
            return Err(WorldError::Input(format!(
                "external load has {} entries, the model {} dofs",
                f_ext.len(),
                self.model.n_dofs()
            )));
        }
        self.f_ext = f_ext;
        Ok(())
    }

    /// Releases (false) or re-engages (true) instrument `i`: a released
    /// instrument drops its contacts at once (the thesis's "released") and
    /// touches nothing until re-engaged.
    pub fn set_active(&mut self, i: usize, active: bool) {
        if i >= self.active.len() {
            return;
        }
        self.active[i] = active;
        if !active {
            let before = self.contacts.len();
            self.contacts.retain(|c| c.instrument != i);
            if self.contacts.len() != before {
                self.cons_valid = false;
            }
        }
    }

    /// Sets the contact law of instrument `i` (from the next step on). A
    /// slipping contact of it that becomes [`ContactLaw::Stick`] sticks
    /// where its node is now.
    pub fn set_contact_law(&mut self, i: usize, law: ContactLaw) -> Result<(), WorldError> {
        if i >= self.laws.len() {
            return Err(WorldError::Input(format!(
                "instrument index {i} out of range ({} instruments)",
                self.laws.len()
            )));
        }
        law.validate()
            .map_err(|e| WorldError::Input(format!("contact law of instrument {i}: {e}")))?;
        self.laws[i] = law;
        if law.is_stick() {
            for c in self.contacts.iter_mut().filter(|c| c.instrument == i) {
                if c.mode == StickSlip::Slip {
                    c.mode = StickSlip::Stick;
                    c.friction = SVector::zeros();
                    self.cons_valid = false;
                }
            }
        }
        Ok(())
    }

    /// The contact law of instrument `i` (None if out of range).
    pub fn contact_law(&self, i: usize) -> Option<ContactLaw> {
        self.laws.get(i).copied()
    }

    /// Returns instrument `i` to its scripted path.
    pub fn follow_script(&mut self, i: usize) {
        if let Some(m) = self.motion.get_mut(i) {
            *m = Motion::Scripted;
        }
    }

    pub fn model(&self) -> &FeModel<D> {
        &self.model
    }
    pub fn state(&self) -> &State {
        &self.state
    }
    pub fn time(&self) -> f64 {
        self.state.t
    }
    pub fn instruments(&self) -> &[InstrumentOf<D>] {
        &self.instruments
    }
    pub fn contacts(&self) -> &[Contact<D>] {
        &self.contacts
    }
    pub fn kappa_state(&self) -> &KappaState {
        &self.kappa
    }
    /// Per instrument: first onset (s).
    pub fn first_onsets(&self) -> &[Option<f64>] {
        &self.onset
    }
    /// Per instrument: time its last contact was lost (None while touching
    /// or never touched).
    pub fn losses(&self) -> &[Option<f64>] {
        &self.loss
    }
    pub fn steps(&self) -> usize {
        self.steps
    }
    pub fn solves(&self) -> usize {
        self.solves
    }
    pub fn factorizations(&self) -> usize {
        self.integrator.factorizations()
    }
    /// Node positions x = X + u (m).
    pub fn positions(&self) -> Vec<SVector<f64, D>> {
        self.model.positions(&self.state.u)
    }

    /// Pose X_WI of instrument i at time t under its current motion.
    pub fn pose(&self, i: usize, t: f64) -> RigidPose<D> {
        match &self.motion[i] {
            Motion::Scripted => self.instruments[i].scripted_pose(t),
            Motion::Set(p) => *p,
        }
    }

    fn point_motion(&self, i: usize, q: &SVector<f64, D>, t: f64) -> [SVector<f64, D>; 3] {
        match &self.motion[i] {
            Motion::Scripted => self.instruments[i].scripted_point_motion(q, t),
            Motion::Set(p) => p.point_motion(q),
        }
    }

    fn rebuild_cons(&mut self, rows: &[(Vec<(usize, f64)>, f64)]) {
        let mut cons = self.base.clone();
        if !self.contacts.is_empty() {
            let groups: Vec<usize> = self
                .instruments
                .iter()
                .map(|i| cons.group(&format!("contact:{}", i.name())))
                .collect();
            let mut r = 0;
            for c in &self.contacts {
                let nr = match c.mode {
                    StickSlip::Stick => D,
                    StickSlip::Slip => 1,
                };
                for (terms, _) in &rows[r..r + nr] {
                    cons.push(
                        terms.clone(),
                        Trajectory::constant(0.0),
                        groups[c.instrument],
                    );
                }
                r += nr;
            }
        }
        self.cons = cons;
        self.cons_valid = true;
    }

    /// Contact rows of the current contacts at t1, `(terms, b)` with
    /// Σ c_k u[d_k] = b: a sticking contact D rows u_node = p + R q − X
    /// (4.2.1.2), a slipping one the normal row n·(u_node − (p + R q − X))
    /// = 0; and the friction loads `(dof, f)` of the slipping contacts.
    #[allow(clippy::type_complexity)]
    fn contact_rows(&self, t1: f64) -> (Vec<(Vec<(usize, f64)>, f64)>, Vec<(usize, f64)>) {
        let mut rows = Vec::with_capacity(self.contacts.len() * D);
        let mut loads = Vec::new();
        for c in &self.contacts {
            let x = self.point_motion(c.instrument, &c.q, t1)[0];
            let xr = self.model.mesh.nodes[c.node];
            match c.mode {
                StickSlip::Stick => {
                    for k in 0..D {
                        rows.push((vec![(c.node * D + k, 1.0)], x[k] - xr[k]));
                    }
                }
                StickSlip::Slip => {
                    let n = self.pose(c.instrument, t1).R_WI * c.n;
                    let terms = (0..D).map(|k| (c.node * D + k, n[k])).collect();
                    rows.push((terms, n.dot(&(x - xr))));
                    for k in 0..D {
                        if c.friction[k] != 0.0 {
                            loads.push((c.node * D + k, c.friction[k]));
                        }
                    }
                }
            }
        }
        (rows, loads)
    }

    /// Per contact row, the force terms of a slipping contact on the
    /// superposition path: w = n + μ t̂ (t̂ = −slip direction), so that its
    /// multiplier λ = f_n carries the friction μ f_n t̂ implicitly; None for
    /// sticking rows (and on the KKT path, where the friction is a lagged
    /// load).
    fn row_forces(&self, t1: f64) -> Vec<Option<Vec<(usize, f64)>>> {
        let mut out = Vec::with_capacity(self.contacts.len() * D);
        for c in &self.contacts {
            match c.mode {
                StickSlip::Stick => out.extend((0..D).map(|_| None)),
                StickSlip::Slip => {
                    let n = self.pose(c.instrument, t1).R_WI * c.n;
                    let w = n - c.slip_dir * self.laws[c.instrument].mu();
                    out.push(Some((0..D).map(|k| (c.node * D + k, w[k])).collect()));
                }
            }
        }
        out
    }

    /// Force of each contact on the object (N, world) from the row
    /// multipliers λ: sticking λ itself; slipping λ_n n + friction, the
    /// friction μ λ_n t̂ on the superposition path (implicit), the lagged
    /// load on the KKT path.
    fn contact_forces(&self, lambda: &[f64], t1: f64) -> Vec<SVector<f64, D>> {
        let mut r = 0;
        let implicit = self.superpose.is_some();
        self.contacts
            .iter()
            .map(|c| match c.mode {
                StickSlip::Stick => {
                    let f = SVector::<f64, D>::from_fn(|k, _| lambda[r + k]);
                    r += D;
                    f
                }
                StickSlip::Slip => {
                    let n = self.pose(c.instrument, t1).R_WI * c.n;
                    let f = if implicit {
                        (n - c.slip_dir * self.laws[c.instrument].mu()) * lambda[r]
                    } else {
                        n * lambda[r] + c.friction
                    };
                    r += 1;
                    f
                }
            })
            .collect()
    }

    /// One solve with the current contacts: (next, base multipliers, λ).
    fn solve(
        &mut self,
        h: f64,
        t1: f64,
        x0: &mut Option<(Vec<f64>, Vec<f64>)>,
        newton: &mut usize,
    ) -> Result<(State, Vec<f64>, Vec<f64>), WorldError> {
        let t = self.state.t;
        let (rows, loads) = self.contact_rows(t1);
        let row_forces = if self.superpose.is_some() {
            self.row_forces(t1)
        } else {
            Vec::new()
        };
        if let Some(sp) = self.superpose.as_mut() {
            let Integrator::Implicit(solver) = &mut self.integrator else {
                unreachable!("superposition needs the implicit integrator")
            };
            if x0.is_none() {
                let inc = solver
                    .linear_increment(&self.model, &self.base, &self.state, h, &self.f_ext)
                    .map_err(|source| WorldError::Solve { t, source })?;
                self.solves += 1;
                *x0 = Some(inc);
            }
            let (xs, ms) = x0.as_ref().expect("set above");
            if rows.is_empty() {
                let next = crate::fem::linear_state_after(&self.model, &self.state, xs, h);
                return Ok((next, ms.clone(), Vec::new()));
            }
            return sp
                .contact_step(
                    solver,
                    &self.model,
                    &self.base,
                    &self.state,
                    xs,
                    ms,
                    &rows,
                    &row_forces,
                    &[],
                    h,
                )
                .map_err(|source| WorldError::Solve { t, source });
        }
        let nb = self.base.len();
        // a slipping contact's normal row changes its coefficients when the
        // instrument turns or the anchor moves on a curved surface
        let stale = self.cons_valid
            && self.contacts.iter().any(|c| c.mode == StickSlip::Slip)
            && (self.cons.len() != nb + rows.len()
                || rows
                    .iter()
                    .zip(&self.cons.rows[nb..])
                    .any(|((terms, _), row)| *terms != row.terms));
        if !self.cons_valid || stale {
            self.rebuild_cons(&rows);
        }
        for (r, (_, b)) in rows.iter().enumerate() {
            self.cons.set_target(nb + r, Trajectory::constant(*b));
        }
        let f_ext: std::borrow::Cow<[f64]> = if loads.is_empty() {
            std::borrow::Cow::Borrowed(&self.f_ext)
        } else {
            let mut f = self.f_ext.clone();
            for &(d, v) in &loads {
                f[d] += v;
            }
            std::borrow::Cow::Owned(f)
        };
        let (next, rep) = self
            .integrator
            .step(&self.model, &self.cons, &self.state, h, &f_ext)
            .map_err(|source| WorldError::Solve { t, source })?;
        self.solves += 1;
        *newton += rep.newton_iterations;
        if !rep.newton_converged {
            let residual = self
                .cons
                .residual(&next.u, t1)
                .iter()
                .fold(0.0f64, |a, r| a.max(r.abs()));
            return Err(WorldError::NewtonNotConverged {
                t: t1,
                iterations: rep.newton_iterations,
                residual,
            });
        }
        let mut m = rep.multipliers;
        let lambda = m.split_off(nb);
        Ok((next, m, lambda))
    }

    /// Advances the world by one step of `h` seconds (module docs). On
    /// error the world is left at the start of the step.
    pub fn step(&mut self, h: f64, inputs: &StepInputs<D>) -> Result<StepOutput<D>, WorldError> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(WorldError::Input(format!("step must be > 0 s, got {h}")));
        }
        let ni = self.instruments.len();
        let t0 = self.state.t;
        let t1 = t0 + h;
        let t_out = match inputs.t_end {
            Some(te) if (te - t1).abs() <= 1e-6 * h.max(1e-12) => te,
            Some(te) => {
                return Err(WorldError::Input(format!(
                    "t_end = {te} s is not the end of a {h} s step from {t0} s"
                )))
            }
            None => t1,
        };
        // poses at the start of the step, then the inputs for its end
        let pose0: Vec<RigidPose<D>> = (0..ni).map(|i| self.pose(i, t0)).collect();
        for (i, p) in &inputs.poses {
            if *i >= ni {
                return Err(WorldError::Input(format!(
                    "instrument index {i} out of range ({ni} instruments)"
                )));
            }
            self.motion[*i] = Motion::Set(*p);
        }
        let pose1: Vec<RigidPose<D>> = (0..ni).map(|i| self.pose(i, t1)).collect();

        let mut out_events = Vec::new();
        let mut remesh_event = None;
        let mut released_now: Vec<usize> = Vec::new();
        let mut iter = 0usize;
        let mut newton = 0usize;
        let solves0 = self.solves;
        // the base step's (Δu, multipliers), shared by the passes
        let mut x0: Option<(Vec<f64>, Vec<f64>)> = None;
        let mut settled = true;
        for c in self.contacts.iter_mut() {
            c.restuck = 0;
        }
        let (mut next, base_mult, forces) = loop {
            iter += 1;
            let (next, base_mult, lambda) = self.solve(h, t1, &mut x0, &mut newton)?;
            if !next.u.iter().all(|x| x.is_finite()) {
                return Err(WorldError::Diverged { t: t1 });
            }
            let forces = self.contact_forces(&lambda, t1);
            if ni == 0 {
                break (next, base_mult, forces);
            }
            if iter >= self.settings.max_iterations {
                settled = false;
                break (next, base_mult, forces);
            }
            // losses
            let mut keep = Vec::with_capacity(self.contacts.len());
            let mut changed = false;
            for (ci, c) in self.contacts.iter().enumerate() {
                let f = forces[ci];
                let n = pose1[c.instrument].R_WI * c.n;
                if !self.laws[c.instrument].keeps(f.dot(&n), self.settings.release_force) {
                    changed = true;
                    released_now.push(c.node);
                    out_events.push(ContactEvent {
                        t: t1,
                        node: c.node,
                        instrument: c.instrument,
                        kind: ContactEventKind::Loss,
                    });
                } else {
                    keep.push(c.clone());
                }
            }
            if changed {
                self.contacts = keep;
                self.cons_valid = false;
                continue;
            }
            // stick ↔ slip and the lagged friction force (module docs)
            let (modes_changed, friction_changed) =
                self.update_friction(&next, &forces, &pose1, h, t1);
            if modes_changed {
                self.cons_valid = false;
            }
            if modes_changed || friction_changed {
                continue;
            }
            // onsets
            let pos = self.model.positions(&next.u);
            let mut in_contact = vec![false; self.model.mesh.n_nodes()];
            for c in &self.contacts {
                in_contact[c.node] = true;
            }
            let mut new_contacts = Vec::new();
            let mut remesh_for: Option<usize> = None;
            for (ii, inst) in self.instruments.iter().enumerate() {
                if !self.active[ii] {
                    continue;
                }
                let pose = &pose1[ii];
                let (bl, bh) = inst.aabb(pose);
                for (node, x) in pos.iter().enumerate() {
                    if in_contact[node] || released_now.contains(&node) || self.fixed[node] {
                        continue;
                    }
                    if (0..D).any(|k| x[k] < bl[k] || x[k] > bh[k]) {
                        continue;
                    }
                    let q = pose.inverse_apply(x);
                    if !inst.inside_local(&q) {
                        continue;
                    }
                    if inst.remesh() && !self.remeshed[ii] {
                        remesh_for = Some(ii);
                        break;
                    }
                    let xp = self.model.mesh.nodes[node]
                        + SVector::<f64, D>::from_fn(|k, _| self.state.u[node * D + k]);
                    let q_prev = pose0[ii].inverse_apply(&xp);
                    // sticking law: where the relative motion entered
                    // (4.2.1.1); Coulomb law: the nearest surface point, so
                    // that a node arriving with tangential speed is not
                    // pulled back along the surface to its entry point
                    let (qb, n) = if self.laws[ii].is_stick() {
                        inst.entry_point(&q_prev, &q)
                            .unwrap_or_else(|| inst.project_local(&q))
                    } else {
                        inst.project_local(&q)
                    };
                    in_contact[node] = true;
                    let mut contact = Contact::stick(node, ii, qb, n, t1);
                    if !self.laws[ii].is_stick() {
                        // a node arriving with a tangential speed relative to
                        // the surface starts sliding (friction against that
                        // speed); else it sticks
                        let va = self.point_motion(ii, &qb, t1)[1];
                        let nw = pose.R_WI * n;
                        let v_rel = (x - xp) / h - va;
                        let v_t = v_rel - nw * v_rel.dot(&nw);
                        if v_t.norm() >= self.settings.stick_speed {
                            // anchored where the node was at the step start
                            // (projected), so that its slip over the step is
                            // measured from there as for any slipping contact
                            let (q0, n0) = inst.project_local(&q_prev);
                            contact.q = q0;
                            contact.n = n0;
                            contact.mode = StickSlip::Slip;
                            contact.slip_dir = v_t / v_t.norm();
                        }
                    }
                    new_contacts.push(contact);
                }
                if remesh_for.is_some() {
                    break;
                }
            }
            if let Some(ii) = remesh_for {
                let started = Instant::now();
                self.remeshed[ii] = true;
                let inst = &self.instruments[ii];
                let verts = inst.vertices_local();
                let wv: Vec<SVector<f64, D>> = verts.iter().map(|q| pose1[ii].apply(q)).collect();
                let before = self.model.mesh.n_nodes();
                let r = <Dim<D> as DimOps<D>>::remesh(
                    &self.model,
                    &self.state,
                    &pos,
                    &wv,
                    &self.settings.remesh,
                )
                .map_err(|source| WorldError::Remesh { t: t0, source })?;
                if let Some(r) = r {
                    let mut moved = Vec::new();
                    for c in &self.contacts {
                        if let Some(nn) = r.old_to_new[c.node] {
                            moved.push(Contact {
                                node: nn,
                                ..c.clone()
                            });
                        }
                    }
                    for &(nn, k) in &r.inserted {
                        if moved.iter().any(|c| c.node == nn) {
                            continue;
                        }
                        moved.push(Contact::stick(
                            nn,
                            ii,
                            verts[k],
                            <Dim<D> as DimOps<D>>::vertex_normal(&verts, k),
                            t1,
                        ));
                        out_events.push(ContactEvent {
                            t: t1,
                            node: nn,
                            instrument: ii,
                            kind: ContactEventKind::Onset,
                        });
                    }
                    let name = self.instruments[ii].name().to_string();
                    self.contacts = moved;
                    self.model = r.model;
                    self.state = r.state;
                    self.f_ext = self.model.gravity_load();
                    remesh_event = Some(RemeshEvent {
                        t: self.state.t,
                        instrument: name,
                        inserted: r.points,
                        nodes_before: before,
                        nodes_after: self.model.mesh.n_nodes(),
                        wall_time: started.elapsed().as_secs_f64(),
                        remesh_time: r.remesh_time,
                    });
                    if self.onset[ii].is_none() {
                        self.onset[ii] = Some(t1);
                    }
                    self.prev_counts_resize();
                    released_now.clear();
                }
                self.build_base();
                if let Some(sp) = self.superpose.as_mut() {
                    sp.reset();
                }
                x0 = None;
                continue;
            }
            if !new_contacts.is_empty() {
                for c in &new_contacts {
                    out_events.push(ContactEvent {
                        t: t1,
                        node: c.node,
                        instrument: c.instrument,
                        kind: ContactEventKind::Onset,
                    });
                    if self.onset[c.instrument].is_none() {
                        self.onset[c.instrument] = Some(t1);
                    }
                }
                self.contacts.extend(new_contacts);
                self.cons_valid = false;
                continue;
            }
            break (next, base_mult, forces);
        };
        self.steps += 1;
        next.t = t_out;
        let t = t_out;

        // wrenches
        let mut wrenches = vec![
            Wrench {
                force: SVector::<f64, D>::zeros(),
                moment: Vector3::zeros(),
                contacts: 0,
                normal: 0.0,
                tangential: SVector::<f64, D>::zeros(),
                tangential_magnitude: 0.0,
                slipping: 0,
            };
            ni
        ];
        let pose_t: Vec<RigidPose<D>> = (0..ni).map(|i| self.pose(i, t)).collect();
        for (ci, c) in self.contacts.iter().enumerate() {
            let f = forces[ci];
            let arm = pose_t[c.instrument].R_WI * c.q;
            let w = &mut wrenches[c.instrument];
            w.force += f;
            let (f_n, f_t) = split(&f, &(pose_t[c.instrument].R_WI * c.n));
            w.normal += f_n;
            w.tangential += f_t;
            w.tangential_magnitude += f_t.norm();
            if c.mode == StickSlip::Slip {
                w.slipping += 1;
            }
            if D == 2 {
                w.moment.z += arm[0] * f[1] - arm[1] * f[0];
            } else {
                let m = Vector3::new(arm[0], arm[1], arm[2]).cross(&Vector3::new(f[0], f[1], f[2]));
                w.moment += m;
            }
            w.contacts += 1;
        }
        let group_forces = self.base.group_forces(D, &base_mult);
        // a slipping contact's anchor moves to where its node is now,
        // projected onto the instrument surface (so a later stick holds it
        // there)
        let stick_slip = self.settings.stick_speed * h;
        for ci in 0..self.contacts.len() {
            if self.contacts[ci].mode == StickSlip::Slip {
                let c = &self.contacts[ci];
                let x = self.model.mesh.nodes[c.node]
                    + SVector::<f64, D>::from_fn(|k, _| next.u[c.node * D + k]);
                // the step's slip sets the direction of the next step's
                // friction
                let n = pose_t[c.instrument].R_WI * c.n;
                let s = x - self.point_motion(c.instrument, &c.q, t)[0];
                let s_t = s - n * s.dot(&n);
                let dir = if s_t.norm() >= stick_slip {
                    s_t / s_t.norm()
                } else {
                    c.slip_dir
                };
                let (qb, nb) = self.instruments[c.instrument]
                    .project_local(&pose_t[c.instrument].inverse_apply(&x));
                let c = &mut self.contacts[ci];
                c.q = qb;
                c.n = nb;
                c.slip_dir = dir;
            }
        }
        for ii in 0..ni {
            let count = wrenches[ii].contacts;
            if count == 0 && self.prev_counts[ii] > 0 {
                self.loss[ii] = Some(t);
            } else if count > 0 {
                self.loss[ii] = None;
            }
            self.prev_counts[ii] = count;
        }
        // penetration and interface gap
        let pos = self.model.positions(&next.u);
        let mut penetration: f64 = 0.0;
        for (ii, inst) in self.instruments.iter().enumerate() {
            let (bl, bh) = inst.aabb(&pose_t[ii]);
            for x in &pos {
                if (0..D).all(|k| x[k] >= bl[k] && x[k] <= bh[k]) {
                    penetration = penetration.max(inst.depth(&pose_t[ii], x));
                }
            }
        }
        let mut gap: f64 = 0.0;
        for &(a, b) in &self.interface_pairs {
            let d = (0..D)
                .map(|k| (next.u[a * D + k] - next.u[b * D + k]).powi(2))
                .sum::<f64>()
                .sqrt();
            gap = gap.max(d);
        }
        // κ (Eq. 4.5)
        let mut kappa_switched = false;
        if let KappaControl::Contact(rule) = self.settings.kappa {
            let driving: Vec<&Contact<D>> = self
                .contacts
                .iter()
                .filter(|c| self.instruments[c.instrument].drives_kappa())
                .collect();
            if !driving.is_empty() {
                self.kappa.had_driving_contact = true;
            }
            if next.kappa == Kappa::Loading && self.kappa.had_driving_contact {
                let switch = match rule {
                    KappaRule::AllLost => driving.is_empty(),
                    KappaRule::Unloading => {
                        driving.is_empty()
                            || driving.iter().all(|c| {
                                let [_, v, _] = self.point_motion(c.instrument, &c.q, t);
                                v.dot(&(pose_t[c.instrument].R_WI * c.n)) < 0.0
                            })
                    }
                };
                if switch {
                    next.kappa = Kappa::Unloading;
                    self.kappa.switch_time = Some(t);
                    self.kappa.switches += 1;
                    kappa_switched = true;
                }
            }
        }
        self.state = next;
        Ok(StepOutput {
            t,
            group_forces,
            wrenches,
            events: out_events,
            kappa_switched,
            remesh: remesh_event,
            penetration,
            interface_gap: gap,
            solves: self.solves - solves0,
            newton_iterations: newton,
            passes: iter,
            settled,
        })
    }

    /// Stick ↔ slip decisions and the lagged friction force after a solve
    /// (module docs, "Friction"). Returns (a mode changed, a friction force
    /// of a slipping contact changed by more than the tolerance).
    fn update_friction(
        &mut self,
        next: &State,
        forces: &[SVector<f64, D>],
        pose1: &[RigidPose<D>],
        h: f64,
        t1: f64,
    ) -> (bool, bool) {
        let mut modes = false;
        let mut friction = false;
        let fscale = forces.iter().fold(0.0f64, |m, f| m.max(f.norm()));
        let tol = FRICTION_RTOL * fscale;
        let stick_speed = self.settings.stick_speed;
        let release = self.settings.release_force;
        let implicit = self.superpose.is_some();
        for ci in 0..self.contacts.len() {
            let c = &self.contacts[ci];
            let law = self.laws[c.instrument];
            let ContactLaw::Coulomb { mu } = law else {
                continue;
            };
            let n = pose1[c.instrument].R_WI * c.n;
            let f = forces[ci];
            match c.mode {
                StickSlip::Stick => {
                    if let ContactMode::Slip { force } = classify(law, &f, &n, release) {
                        let (_, f_t) = split(&f, &n);
                        // first slip pass: the node slips against the
                        // tangential force that held it
                        let dir = -f_t / f_t.norm();
                        let c = &mut self.contacts[ci];
                        c.mode = StickSlip::Slip;
                        c.friction = force;
                        c.slip_dir = dir;
                        modes = true;
                    }
                }
                StickSlip::Slip => {
                    // relative tangential motion over the step: the node
                    // started the step at its anchor
                    let x = self.model.mesh.nodes[c.node]
                        + SVector::<f64, D>::from_fn(|k, _| next.u[c.node * D + k]);
                    let xa = self.point_motion(c.instrument, &c.q, t1)[0];
                    let s = x - xa;
                    let s_t = s - n * s.dot(&n);
                    let assumed = c.slip_dir;
                    let slow = s_t.norm() < stick_speed * h;
                    let reversed = !slow && s_t.dot(&assumed) < 0.0;
                    let f_n = f.dot(&n);
                    if (reversed || slow) && c.restuck == 0 {
                        let c = &mut self.contacts[ci];
                        c.mode = StickSlip::Stick;
                        c.friction = SVector::zeros();
                        c.restuck += 1;
                        modes = true;
                        continue;
                    }
                    // the direction is held within the step (updated from
                    // the step's slip at its end); the magnitude μ f_n is
                    // implicit on the superposition path, a lagged fixed
                    // point on the KKT path
                    let new_f = -assumed * (mu * f_n.max(0.0));
                    let c = &mut self.contacts[ci];
                    if !implicit && (new_f - c.friction).norm() > tol {
                        friction = true;
                    }
                    c.friction = new_f;
                }
            }
        }
        (modes, friction)
    }

    fn prev_counts_resize(&mut self) {
        // counts are per instrument; nothing depends on the node count
    }

    /// Force of the fixed bottom on the object at the end of a step (N),
    /// vertical component (compressive positive); 0 without a fixed bottom.
    pub fn bottom_force(&self, out: &StepOutput<D>) -> f64 {
        self.g_bottom
            .map(|g| out.group_forces[g][D - 1])
            .unwrap_or(0.0)
    }
}
