//! Implicit integrator: backward Euler for the momentum balance with the exact
//! exponential update of the Maxwell branches, constraints enforced exactly
//! at the end of each step by Lagrange multipliers (a KKT system).
//!
//! Over a step of length h with the strain varying linearly in time
//! (Δε = ε(u_{n+1}) − ε(u_n)), each branch law σ̇_i + σ_i/τ_i = E_i D̂ ε̇
//! (Eqs. 3.25, 3.58, τ_i = (κα_i + c_i)/E_i) integrates exactly to
//!
//!   σ_i^{n+1} = a_i σ_i^n + E_i b_i D̂ Δε,  a_i = e^{−h/τ_i},  b_i = (τ_i/h)(1 − a_i),
//!
//! and the dashpot gives σ_3 = c3 D̂ Δε / h. With Cauchy strain the internal
//! force is f = −Σ_e V_e B_eᵀ σ_e, so the step solves the linear KKT system
//!
//!   [M/h² + K_eff   Aᵀ] [Δu ]   [M v_n / h + f_hist + f_ext]
//!   [A              0 ] [−ℓ ] = [b(t_{n+1}) − A u_n         ],
//!
//! K_eff = Σ_e (Σ_i E_i b_i + c3/h) K̂_e, f_hist = −Σ_e V_e B_eᵀ Σ_i a_i σ_i^n.
//! The multipliers ℓ are the constraint forces (Eq. 3.28). The method is
//! L-stable (any step size), first order in the inertial terms, and exact for
//! the branch stresses when the displacement is piecewise linear in time.
//! Factorizations are cached per (h, κ, constraint pattern) within
//! [`ImplicitSolver::cache_bytes`]; one-off steps go first, then the longest
//! steps, so that the step ladder after each event finds its short steps.
//!
//! **Linear algebra.** When every constraint row prescribes one dof (the
//! trials and scenes), the prescribed dofs are condensed out and the free
//! block is factorized by sparse Cholesky (faer; AMD ordering, or nested
//! dissection where it fills less). The structure of the condensed matrix
//! (symbolic analysis, a scatter map from element entries to value slots)
//! is computed once per constraint pattern and shared by every
//! factorization of that pattern, so a new matrix costs one pass over the
//! elements and one numeric factorization (into the buffer of a dropped
//! one where there is one). A step's solve with a supernodal factor runs
//! our one-column kernel (`trisolve`). Other constraint rows use the full
//! KKT matrix and sparse LU.
//!
//! **Nonlinear strain measures** (Green, co-rotational; see
//! [`super::strain`]). The same time discretization is applied to the strain
//! E(F) instead of ε: σ_i^{n+1} = a_i σ_i^n + E_i b_i D̂ ΔE, σ_3 = c3 D̂ ΔE/h,
//! ΔE = E(F_{n+1}) − E(F_n), and the internal force is
//! f_int(u) = −Σ_e V_e G_e σ_e ∇N_a (G = F for Green, R for co-rotational).
//! The step is then nonlinear in Δu and solved by Newton iterations on
//!
//!   r(Δu) = M(Δu − h v_n)/h² − f_int(u_n + Δu) − f_ext − Aᵀℓ = 0,
//!   A(u_n + Δu) = b(t_{n+1}),
//!
//! each iteration solving [K  Aᵀ; A  0][δ; −ℓ] = [−r̃; b − A(u_n+Δu)]
//! (r̃ = r without the Aᵀℓ term, ℓ is the new multiplier). K is first the
//! cached linear matrix M/h² + K_eff (a chord iteration: cheap, converges
//! fast while rotations and strains are moderate), then, if the chord
//! iteration contracts slowly, the consistent tangent
//! M/h² + Σ_e V_e [k_e B_eᵀ D̂ B_e + geometric] (Green: material + geometric
//! stiffness; co-rotational: R K̂_e Rᵀ with R frozen). The predictor is
//! Δu = h v_n. By default the iteration is a modified Newton method: a
//! factorized tangent is kept and reused for later iterations and later
//! steps with the same (h, κ, constraint pattern), and refactorized at the
//! current iterate only when the observed contraction ‖δ_k‖/‖δ_{k−1}‖
//! exceeds [`NewtonOptions::reuse_contraction`] (full Newton with
//! `reuse_tangent = false`). Any of these iterations converges to the same
//! solution of r = 0, and the stopping test is the same, so the choice of
//! matrix only changes the result within the tolerance. See
//! [`NewtonOptions`]; [`StepReport`] gives the iteration count, the residual
//! at the returned state and whether the tolerance was met. The linear
//! Cauchy step is one solve with the cached factorization.

#![allow(clippy::needless_range_loop)]

use super::constraints::ConstraintSet;
use super::model::FeModel;
use super::state::{State, StepReport};
use super::voigt::strain_to_voigt;
use crate::linalg::{LinalgError, SparseLu, Triplets};
use crate::material::Kappa;
use condensed::{CondensedFactor, CondensedPattern};
use masked::{MaskedBase, MaskedFactor, Prescribed, MASKED_KEY_BIT};
use nalgebra::SMatrix;
use std::sync::Arc;

mod condensed;
mod cpu;
mod masked;
mod ordering;
mod rotation;
mod trisolve;

/// Per-region step coefficients.
#[derive(Debug, Clone, Copy)]
struct RegionCoef {
    a: [f64; 2],
    eb: [f64; 2],
    e_eff: f64,
}

fn region_coefs(
    model_materials: &[crate::material::FiveElement],
    h: f64,
    kappa: Kappa,
) -> Vec<RegionCoef> {
    model_materials
        .iter()
        .map(|m| {
            let e = m.branch_moduli();
            let c = m.branch_viscosities(kappa);
            let mut a = [0.0; 2];
            let mut eb = [0.0; 2];
            for i in 0..2 {
                let tau = c[i] / e[i];
                let x = h / tau;
                a[i] = (-x).exp();
                // E b = E (τ/h)(1 − e^{−h/τ}) = c/h · (−expm1(−x))
                eb[i] = if x > 1e-12 {
                    e[i] * (-(-x).exp_m1()) / x
                } else {
                    e[i] * (1.0 - 0.5 * x)
                };
            }
            RegionCoef {
                a,
                eb,
                e_eff: eb[0] + eb[1] + m.c3 / h,
            }
        })
        .collect()
}

/// The state at the end of a linear (Cauchy) step of `h` from `state`
/// whose displacement increment is `du`: u + Δu, v = Δu/h, and the exact
/// exponential branch update σ_i ← a_i σ_i + E_i b_i D̂ ε(Δu) per element
/// (the step's Eq. 3.30 history terms, `coefs` of [`region_coefs`]).
/// Linear in (state, Δu), which is what lets contact steps superpose
/// displacements alone and rebuild the branches once.
fn linear_next_state<const D: usize>(
    model: &FeModel<D>,
    state: &State,
    du: &[f64],
    h: f64,
    coefs: &[RegionCoef],
) -> State {
    let nv = FeModel::<D>::NV;
    let inv_h = 1.0 / h;
    // the branch stresses are written once, element by element (no zeroed
    // buffer first: it is 12 values per tetrahedron)
    let mut branch = Vec::with_capacity(state.branch.len());
    let mut deps = [0.0; 6];
    let mut dsig = [0.0; 6];
    let mut new = [0.0; 12];
    for (e, el) in model.elements.iter().enumerate() {
        let c = &coefs[el.region];
        el.cauchy_strain(du, &mut deps[..nv]);
        model.dhat_mul(el.region, &deps[..nv], &mut dsig[..nv]);
        let old = &state.branch[e * 2 * nv..(e + 1) * 2 * nv];
        for k in 0..nv {
            for i in 0..2 {
                new[i * nv + k] = c.a[i] * old[i * nv + k] + c.eb[i] * dsig[k];
            }
        }
        branch.extend_from_slice(&new[..2 * nv]);
    }
    State {
        t: state.t + h,
        u: state.u.iter().zip(du).map(|(u, d)| u + d).collect(),
        v: du.iter().map(|d| d * inv_h).collect(),
        branch,
        kappa: state.kappa,
    }
}

/// Subtracts the decayed branch stresses' nodal forces
/// Σ_e V_e B_eᵀ (a_1 σ_1 + a_2 σ_2) from `rhs` (the history term of the
/// linear step's right-hand side, Eq. 3.30).
fn subtract_history_force<const D: usize>(
    model: &FeModel<D>,
    state: &State,
    coefs: &[RegionCoef],
    rhs: &mut [f64],
) {
    let nv = FeModel::<D>::NV;
    let mut hist = [0.0; 6];
    for (e, el) in model.elements.iter().enumerate() {
        let c = &coefs[el.region];
        let s1 = &state.branch[(e * 2) * nv..(e * 2 + 1) * nv];
        let s2 = &state.branch[(e * 2 + 1) * nv..(e * 2 + 2) * nv];
        for k in 0..nv {
            hist[k] = c.a[0] * s1[k] + c.a[1] * s2[k];
        }
        el.add_bt_sigma(&hist[..nv], -1.0, rhs);
    }
}

/// [`linear_next_state`] with the coefficients of `model`'s materials at
/// (h, κ of `state`), for the contact superposition of `crate::world`.
pub(crate) fn linear_state_after<const D: usize>(
    model: &FeModel<D>,
    state: &State,
    du: &[f64],
    h: f64,
) -> State {
    let coefs = region_coefs(&model.materials, h, state.kappa);
    linear_next_state(model, state, du, h, &coefs)
}

/// Cache key of a step matrix: (h bits, κ, constraint pattern id).
type FactorKey = (u64, Kappa, u64);

/// Most factorizations kept in the cache, whatever their size.
const CACHE_MAX_ENTRIES: usize = 32;

/// A factorized step matrix with its constraints.
enum Factor {
    /// Full KKT matrix [K Aᵀ; A 0] by sparse LU (constraint rows that are
    /// not single prescribed dofs, or K_ff not positive definite).
    Kkt {
        lu: Box<SparseLu>,
        /// Estimated heap bytes (the LU's own size is not exposed by faer:
        /// 16 bytes per assembled entry, times 8 for fill).
        bytes: usize,
    },
    /// Prescribed dofs condensed out, K_ff by sparse Cholesky.
    Condensed(CondensedFactor),
    /// Prescribed dofs masked in the structure of the unconstrained matrix
    /// (one symbolic analysis for every constraint pattern), possibly as a
    /// low-rank update of another pattern's factorization
    /// ([`ImplicitSolver::stable_structure`]). `owns_base`: the factor was
    /// made with its base (its bytes count the base's).
    Masked { f: MaskedFactor, owns_base: bool },
}

impl Factor {
    /// Solves the KKT system in place: on input `b = [f; c]` (n + m), on
    /// output `[Δu; y]` with K Δu + Aᵀ y = f, A Δu = c.
    fn solve_in_place(&self, b: &mut [f64]) {
        match self {
            Factor::Kkt { lu, .. } => lu.solve_in_place(b),
            Factor::Condensed(c) => c.solve_in_place(b),
            Factor::Masked { f, .. } => f.solve_in_place(b),
        }
    }

    /// Heap bytes held (estimated for the LU).
    fn bytes(&self) -> usize {
        match self {
            Factor::Kkt { bytes, .. } => *bytes,
            Factor::Condensed(c) => c.bytes(),
            Factor::Masked { f, owns_base } => {
                f.bytes() + if *owns_base { f.base().bytes() } else { 0 }
            }
        }
    }
}

/// Factorizations by key, bounded in bytes and entries (eviction order in
/// [`FactorCache::victim`]).
#[derive(Default)]
struct FactorCache {
    /// (key, factor, last use, number of uses).
    entries: Vec<(FactorKey, Arc<Factor>, u64, u64)>,
    clock: u64,
}

impl FactorCache {
    fn get(&mut self, key: &FactorKey) -> Option<Arc<Factor>> {
        self.clock += 1;
        let now = self.clock;
        self.entries.iter_mut().find(|e| e.0 == *key).map(|e| {
            e.2 = now;
            e.3 += 1;
            e.1.clone()
        })
    }

    fn bytes(&self) -> usize {
        self.entries.iter().map(|e| e.1.bytes()).sum()
    }

    /// The entry to evict: (1) of the entries used once (a step that
    /// landed on an event), the least recently used, the newest entry
    /// excepted; else (2) of the entries used at most twice (the rungs of
    /// a step ladder: dt_min, 2 dt_min, …, two steps each), the one of the
    /// longest step; else (3) the least recently used. A clock restarts its
    /// ladder at the same sizes after every event, the longest steps last:
    /// keeping the short rungs makes the next ladder find them, where
    /// least-recently-used eviction would evict each rung just before it is
    /// needed again (a cycle longer than the cache misses every time).
    fn victim(&self) -> usize {
        let all = 0..self.entries.len();
        let newest = all
            .clone()
            .max_by_key(|&i| self.entries[i].2)
            .expect("non-empty");
        if let Some(once) = all
            .clone()
            .filter(|&i| i != newest && self.entries[i].3 <= 1)
            .min_by_key(|&i| self.entries[i].2)
        {
            return once;
        }
        if let Some(rung) = all
            .clone()
            .filter(|&i| self.entries[i].3 <= 2)
            .max_by_key(|&i| (self.entries[i].0 .0, self.entries[i].2))
        {
            return rung;
        }
        all.min_by_key(|&i| self.entries[i].2).expect("non-empty")
    }

    /// Inserts `f`, evicting entries ([`Self::victim`]) until the cache
    /// holds at most `budget` bytes (the new entry is always kept).
    fn insert(&mut self, key: FactorKey, f: Arc<Factor>, budget: usize) {
        self.clock += 1;
        let need = f.bytes();
        while !self.entries.is_empty()
            && (self.entries.len() >= CACHE_MAX_ENTRIES || self.bytes() + need > budget)
        {
            let v = self.victim();
            self.entries.swap_remove(v);
        }
        self.entries.push((key, f, self.clock, 1));
    }

    /// Drops the entries whose constraint pattern is not in `keep` (masked
    /// entries, keyed by their rows, are kept).
    fn retain_patterns(&mut self, keep: &[u64]) {
        self.entries
            .retain(|(k, ..)| k.2 & MASKED_KEY_BIT != 0 || keep.contains(&k.2));
    }

    /// Drops the masked entries built on `base`.
    fn remove_base(&mut self, base: &Arc<MaskedBase>) {
        self.entries.retain(|(_, f, ..)| match &**f {
            Factor::Masked { f, .. } => !Arc::ptr_eq(f.base(), base),
            _ => true,
        });
    }
}

/// Newton settings of the implicit step for the nonlinear strain measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Relative tolerance on the correction (-), > 0: converged when the
    /// estimated remaining error (‖δ‖∞, or ρ/(1−ρ)‖δ‖∞ with the observed
    /// contraction ρ = ‖δ_k‖/‖δ_{k−1}‖ < ½) is ≤ rtol · ‖Δu‖∞ + atol.
    /// Default 1e-7.
    pub rtol: f64,
    /// Absolute tolerance as a fraction of the object's size L (bounding-box
    /// diagonal) (-), > 0: atol = atol_rel · L. Default 1e-11.
    pub atol_rel: f64,
    /// Iteration limit per step, ≥ 1. Default 40.
    pub max_iter: usize,
    /// Chord iterations (cached linear matrix) allowed before switching to
    /// the tangent, ≥ 0; the switch also happens as soon as a correction is
    /// more than half the previous one. 0 = always the tangent. Default 6.
    pub chord_iter: usize,
    /// Modified Newton (default true): keep a factorized tangent and reuse it
    /// for later iterations and later steps with the same step size, κ and
    /// constraint pattern, refactorizing at the current iterate only when the
    /// observed contraction ρ exceeds [`Self::reuse_contraction`]. The
    /// convergence test is the same, so the result agrees with full Newton
    /// to the tolerance. false = full Newton: a fresh tangent every
    /// iteration once the chord iterations are over.
    pub reuse_tangent: bool,
    /// Largest contraction ρ = ‖δ_k‖/‖δ_{k−1}‖ accepted from a reused
    /// tangent before it is refactorized (-), in (0, 1). Default 0.2.
    pub reuse_contraction: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-7,
            atol_rel: 1e-11,
            max_iter: 40,
            chord_iter: 6,
            reuse_tangent: true,
            reuse_contraction: 0.2,
        }
    }
}

impl NewtonOptions {
    /// Checks the ranges; the error is (field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        for (f, v) in [("rtol", self.rtol), ("atol_rel", self.atol_rel)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err((f.into(), format!("must be > 0, got {v}")));
            }
        }
        if self.max_iter == 0 {
            return Err(("max_iter".into(), "must be >= 1, got 0".into()));
        }
        if !(self.reuse_contraction > 0.0 && self.reuse_contraction < 1.0) {
            return Err((
                "reuse_contraction".into(),
                format!("must be in (0, 1), got {}", self.reuse_contraction),
            ));
        }
        Ok(())
    }
}

/// Default bound of the factorization cache (bytes): 32 MiB.
pub const DEFAULT_CACHE_BYTES: usize = 32 << 20;

/// The implicit integrator with its factorization cache.
///
/// `Send` and `Sync` (the caches hold `Arc`s), so a solver can move to a
/// physics thread with its caches.
pub struct ImplicitSolver {
    /// Linear step matrices M/h² + K_eff per (h, κ, constraint pattern).
    cache: FactorCache,
    /// Condensed structure (symbolic Cholesky, scatter maps) of the most
    /// recent constraint patterns, newest last (at most 2).
    patterns: Vec<Arc<CondensedPattern>>,
    /// Pattern ids known to need the full KKT LU.
    kkt_patterns: Vec<u64>,
    /// The last factorized tangent (nonlinear measures) and its key.
    tangent: Option<(FactorKey, Arc<Factor>)>,
    /// Assembly buffer of the condensed values.
    values: Vec<f64>,
    /// Polar rotation of each element at the last co-rotational iterate
    /// (column-major D × D per element, NaN = none), the warm start of the
    /// next polar decomposition.
    rotations: Vec<f64>,
    /// Bound of the linear-matrix cache (bytes), default
    /// [`DEFAULT_CACHE_BYTES`]; the most recent factorization is always
    /// kept. Peak memory of a long run is about this plus one tangent plus
    /// the model.
    pub cache_bytes: usize,
    /// Number of factorizations performed (for diagnostics and benchmarks).
    pub factorizations: usize,
    /// Newton settings (nonlinear strain measures only).
    pub newton: NewtonOptions,
    /// Total Newton iterations so far (diagnostics).
    pub newton_iterations: usize,
    /// Tangent factorizations so far (diagnostics; with
    /// [`NewtonOptions::reuse_tangent`] a factorized tangent serves several
    /// iterations).
    pub tangent_iterations: usize,
    /// Strains at the end of the last nonlinear step: (strain measure, u, E per element),
    /// reused as E(F_n) when the next step starts from that u.
    last_strain: Option<(super::StrainMeasure, Vec<f64>, Vec<f64>)>,
    /// One symbolic structure for every constraint pattern whose rows are
    /// single prescribed dofs (default false): the prescribed dofs are
    /// masked in the structure of the unconstrained matrix, which is
    /// analysed once per mesh, and a linear step matrix whose prescribed
    /// set differs from the last factorized one (same h and κ) by at most
    /// [`Self::max_update_rank`] dofs is solved as a low-rank (Schur
    /// complement) update of that factorization instead of being
    /// refactorized. Exact (rounding differences only); for constraint
    /// sets that change often, such as contact rows in the KKT system.
    /// Tangents of the nonlinear strain measures are masked but not
    /// updated.
    pub stable_structure: bool,
    /// Largest number of changed prescribed dofs solved as an update of a
    /// factorization ([`Self::stable_structure`]), ≥ 0 (0 = refactorize
    /// every new set). Each changed dof costs one solve with the base
    /// factorization, once per base. Default 96.
    pub max_update_rank: usize,
    /// The structure of the unconstrained model ([`Self::stable_structure`]).
    full_pattern: Option<Arc<CondensedPattern>>,
    /// The newest masked factorization per (h bits, κ), at most
    /// [`MAX_BASES`].
    bases: Vec<((u64, Kappa), Arc<MaskedBase>)>,
}

/// Masked base factorizations kept (one per step size and κ in use).
const MAX_BASES: usize = 3;

impl Default for ImplicitSolver {
    fn default() -> Self {
        Self {
            cache: FactorCache::default(),
            patterns: Vec::new(),
            kkt_patterns: Vec::new(),
            tangent: None,
            values: Vec::new(),
            rotations: Vec::new(),
            cache_bytes: DEFAULT_CACHE_BYTES,
            factorizations: 0,
            newton: NewtonOptions::default(),
            newton_iterations: 0,
            tangent_iterations: 0,
            last_strain: None,
            stable_structure: false,
            max_update_rank: 96,
            full_pattern: None,
            bases: Vec::new(),
        }
    }
}

const _: fn() = || {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<ImplicitSolver>();
};

impl ImplicitSolver {
    pub fn new() -> Self {
        Self::default()
    }

    /// Heap bytes held by the cached factorizations (linear matrices and the
    /// kept tangent; the shared symbolic structures excluded).
    pub fn cached_bytes(&self) -> usize {
        self.cache.bytes() + self.tangent.as_ref().map_or(0, |t| t.1.bytes())
    }

    /// Drops every cached factorization and structure (they are rebuilt on
    /// demand); the counters and options are kept.
    pub fn clear_cache(&mut self) {
        self.cache = FactorCache::default();
        self.patterns.clear();
        self.kkt_patterns.clear();
        self.tangent = None;
        self.values = Vec::new();
        self.rotations = Vec::new();
        self.last_strain = None;
        self.full_pattern = None;
        self.bases.clear();
    }

    /// The condensed structure of `cons` (built and kept on first use), or
    /// None if the constraints need the full KKT LU. Entering a new pattern
    /// drops the factorizations of patterns older than the previous one.
    fn pattern<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
    ) -> Result<Option<Arc<CondensedPattern>>, LinalgError> {
        let id = cons.pattern_id();
        if let Some(i) = self.patterns.iter().position(|p| p.matches(model, cons)) {
            let p = self.patterns.remove(i);
            self.patterns.push(p.clone());
            return Ok(Some(p));
        }
        if self.kkt_patterns.contains(&id) {
            return Ok(None);
        }
        let built = CondensedPattern::new(model, cons)?.map(Arc::new);
        match &built {
            Some(p) => {
                self.patterns.push(p.clone());
                if self.patterns.len() > 2 {
                    self.patterns.remove(0);
                }
            }
            None => {
                self.kkt_patterns.push(id);
                if self.kkt_patterns.len() > 2 {
                    self.kkt_patterns.remove(0);
                }
            }
        }
        let keep: Vec<u64> = self
            .patterns
            .iter()
            .map(|p| p.pattern_id)
            .chain(self.kkt_patterns.iter().copied())
            .collect();
        self.cache.retain_patterns(&keep);
        if self
            .tangent
            .as_ref()
            .is_some_and(|t| !keep.contains(&t.0 .2))
        {
            self.tangent = None;
        }
        Ok(built)
    }

    /// The linear step matrix M/h² + K_eff, from the cache or factorized.
    fn factor<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        h: f64,
        kappa: Kappa,
        coefs: &[RegionCoef],
    ) -> Result<Arc<Factor>, LinalgError> {
        let key = (h.to_bits(), kappa, self.cons_key(cons, model.n_dofs()));
        let mut promote = false;
        if let Some(f) = self.cache.get(&key) {
            match &*f {
                // a contact set kept for many steps: its own base
                Factor::Masked { f: m, .. } if m.worth_refactorizing() => promote = true,
                _ => return Ok(f),
            }
        }
        if key.2 & MASKED_KEY_BIT != 0 && !promote {
            if let Some(f) = self.masked_update(model, cons, (key.0, kappa)) {
                let f = Arc::new(f);
                self.cache.insert(key, f.clone(), self.cache_bytes);
                return Ok(f);
            }
        }
        if promote {
            self.cache.entries.retain(|e| e.0 != key);
        }
        let id = SMatrix::<f64, D, D>::identity();
        let scales: Vec<f64> = coefs.iter().map(|c| c.e_eff).collect();
        let f = Arc::new(
            self.build_factor(model, cons, h, Some(&scales), |_, el, push| {
                let (lam, mu) = model.lame[el.region];
                el.add_tangent(&id, lam, mu, coefs[el.region].e_eff, None, push);
            })?,
        );
        if let Factor::Masked { f: m, .. } = &*f {
            self.set_base((key.0, kappa), m.base().clone());
        }
        self.cache.insert(key, f.clone(), self.cache_bytes);
        Ok(f)
    }

    /// The cache key of `cons`: its pattern id, or under
    /// [`Self::stable_structure`] with single-dof rows a key of the rows
    /// themselves (the same rows rebuilt keep their factorization).
    fn cons_key(&self, cons: &ConstraintSet, n_dofs: usize) -> u64 {
        if self.stable_structure {
            if let Some(p) = Prescribed::of(cons, n_dofs) {
                return p.key();
            }
        }
        cons.pattern_id()
    }

    /// `cons` as an update of the newest masked factorization of (h, κ),
    /// if it differs by at most [`Self::max_update_rank`] dofs.
    fn masked_update<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        hk: (u64, Kappa),
    ) -> Option<Factor> {
        let base = self.bases.iter().find(|b| b.0 == hk)?.1.clone();
        if !base.matches(model) {
            return None;
        }
        let rows = Prescribed::of(cons, model.n_dofs())?;
        let f = MaskedFactor::update(&base, rows, self.max_update_rank)?;
        Some(Factor::Masked {
            f,
            owns_base: false,
        })
    }

    /// Makes `base` the newest masked factorization of (h, κ), dropping the
    /// cached factors of the one it replaces.
    fn set_base(&mut self, hk: (u64, Kappa), base: Arc<MaskedBase>) {
        if let Some(i) = self.bases.iter().position(|b| b.0 == hk) {
            let (_, old) = self.bases.remove(i);
            if !Arc::ptr_eq(&old, &base) {
                self.cache.remove_base(&old);
            }
        }
        self.bases.push((hk, base));
        if self.bases.len() > MAX_BASES {
            let (_, old) = self.bases.remove(0);
            self.cache.remove_base(&old);
        }
    }

    /// The structure of the unconstrained model, built on first use.
    fn full_pattern<const D: usize>(
        &mut self,
        model: &FeModel<D>,
    ) -> Result<Option<Arc<CondensedPattern>>, LinalgError> {
        let unconstrained = ConstraintSet::new();
        if let Some(p) = &self.full_pattern {
            if p.n == model.n_dofs() && p.n_elements == model.elements.len() {
                return Ok(Some(p.clone()));
            }
        }
        self.full_pattern = CondensedPattern::new(model, &unconstrained)?.map(Arc::new);
        Ok(self.full_pattern.clone())
    }

    /// Assembles and factorizes M/h² + Σ_e K_e, with `element(el, push)`
    /// pushing the entries of K_e in the order of
    /// [`ElementData::add_tangent`]: by condensation and sparse Cholesky
    /// when every constraint row prescribes a distinct single dof and the
    /// condensed matrix is positive definite, else as the full KKT matrix by
    /// sparse LU. `linear_scales`: the step matrix is the linear one,
    /// `element` = `add_tangent(I, λ̂, μ̂, linear_scales[region], None)`, and
    /// the condensed paths assemble it from the pattern's unit-scale region
    /// stiffnesses ([`CondensedPattern::assemble_linear`]).
    fn build_factor<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        h: f64,
        linear_scales: Option<&[f64]>,
        mut element: impl FnMut(usize, &super::ElementData<D>, &mut dyn FnMut(usize, usize, f64)),
    ) -> Result<Factor, LinalgError> {
        self.factorizations += 1;
        let inv_h2 = 1.0 / (h * h);
        if self.stable_structure {
            if let Some(rows) = Prescribed::of(cons, model.n_dofs()) {
                if let Some(p) = self.full_pattern(model)? {
                    let mut vals = std::mem::take(&mut self.values);
                    match linear_scales {
                        Some(k) => p.assemble_linear(model, inv_h2, k, &mut vals),
                        None => p.assemble(model, inv_h2, &mut vals, |e, el, sc| {
                            element(e, el, &mut |r, c, v| sc.push(r, c, v))
                        }),
                    }
                    let base = MaskedBase::factor(&p, &vals, &rows)?;
                    self.values = vals;
                    if let Some(base) = base {
                        return Ok(Factor::Masked {
                            f: MaskedFactor::of_base(Arc::new(base), rows),
                            owns_base: true,
                        });
                    }
                }
            }
        }
        if let Some(p) = self.pattern(model, cons)? {
            let mut vals = std::mem::take(&mut self.values);
            match linear_scales {
                Some(k) => p.assemble_linear(model, inv_h2, k, &mut vals),
                None => p.assemble(model, inv_h2, &mut vals, |e, el, sc| {
                    element(e, el, &mut |r, c, v| sc.push(r, c, v))
                }),
            }
            let f = p.factor(&vals)?;
            self.values = vals;
            if let Some(f) = f {
                return Ok(Factor::Condensed(f));
            }
        }
        let n = model.n_dofs();
        let m = cons.len();
        let mut t = Triplets::new(n + m, n + m);
        model.push_mass(&mut t, inv_h2);
        for (e, el) in model.elements.iter().enumerate() {
            element(e, el, &mut |r, c, v| t.push(r, c, v));
        }
        for (r, row) in cons.rows.iter().enumerate() {
            for &(d, c) in &row.terms {
                t.push(d, n + r, c);
                t.push(n + r, d, c);
            }
        }
        let bytes = 16 * 8 * t.entries.len();
        Ok(Factor::Kkt {
            lu: Box::new(SparseLu::factor(&t)?),
            bytes,
        })
    }

    /// Advances `state` by `h` (s) under the constraints and the external
    /// load `f_ext` (N per dof, held constant over the step). κ is taken from
    /// the state.
    pub fn step<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        h: f64,
        f_ext: &[f64],
    ) -> Result<(State, StepReport), LinalgError> {
        if !model.options.strain.is_linear() {
            return self.step_nonlinear(model, cons, state, h, f_ext);
        }
        let coefs = region_coefs(&model.materials, h, state.kappa);
        let (du, multipliers) = self.increment_with(model, cons, state, h, f_ext, &coefs)?;
        let next = linear_next_state(model, state, &du, h, &coefs);

        Ok((
            next,
            StepReport {
                multipliers,
                ..StepReport::default()
            },
        ))
    }

    /// The linear (Cauchy) step's displacement increment Δu and constraint
    /// multipliers ℓ, without the next state (module docs; the state is
    /// [`linear_state_after`] of Δu). The contact superposition combines
    /// increments and builds the state once.
    pub(crate) fn linear_increment<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        h: f64,
        f_ext: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), LinalgError> {
        let coefs = region_coefs(&model.materials, h, state.kappa);
        self.increment_with(model, cons, state, h, f_ext, &coefs)
    }

    /// [`Self::linear_increment`] with the region coefficients at (h, κ)
    /// already computed.
    fn increment_with<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        h: f64,
        f_ext: &[f64],
        coefs: &[RegionCoef],
    ) -> Result<(Vec<f64>, Vec<f64>), LinalgError> {
        let n = model.n_dofs();
        let m = cons.len();
        let lu = self.factor(model, cons, h, state.kappa, coefs)?;

        // right-hand side
        let mut rhs = vec![0.0; n + m];
        model.mass_mul_add(1.0 / h, &state.v, &mut rhs[..n]);
        for i in 0..n {
            rhs[i] += f_ext[i];
        }
        subtract_history_force(model, state, coefs, &mut rhs[..n]);
        let t1 = state.t + h;
        for (r, row) in cons.rows.iter().enumerate() {
            let au: f64 = row.terms.iter().map(|&(d, c)| c * state.u[d]).sum();
            rhs[n + r] = row.target.eval(t1)[0] - au;
        }
        lu.solve_in_place(&mut rhs);

        let multipliers = rhs[n..].iter().map(|y| -y).collect();
        rhs.truncate(n);
        Ok((rhs, multipliers))
    }

    /// The Newton step of the nonlinear strain measures (module docs).
    fn step_nonlinear<const D: usize>(
        &mut self,
        model: &FeModel<D>,
        cons: &ConstraintSet,
        state: &State,
        h: f64,
        f_ext: &[f64],
    ) -> Result<(State, StepReport), LinalgError> {
        let measure = model.options.strain;
        let nv = FeModel::<D>::NV;
        let n = model.n_dofs();
        let m = cons.len();
        let ne = model.n_elements();
        let coefs = region_coefs(&model.materials, h, state.kappa);
        let opts = self.newton;
        let t1 = state.t + h;

        // strain at the start of the step and the decayed branch history
        let cached = match self.last_strain.take() {
            Some((ms, u, e)) if ms == measure && u == state.u && e.len() == ne * nv => Some(e),
            _ => None,
        };
        let have_e0 = cached.is_some();
        let mut e0 = cached.unwrap_or_else(|| vec![0.0; ne * nv]);
        let mut hist = vec![0.0; ne * nv];
        for (e, el) in model.elements.iter().enumerate() {
            let c = &coefs[el.region];
            if !have_e0 {
                let k = el.kinematics(measure, &state.u);
                e0[e * nv..(e + 1) * nv].copy_from_slice(&k.strain[..nv]);
            }
            let s1 = &state.branch[(e * 2) * nv..(e * 2 + 1) * nv];
            let s2 = &state.branch[(e * 2 + 1) * nv..(e * 2 + 2) * nv];
            for k in 0..nv {
                hist[e * nv + k] = c.a[0] * s1[k] + c.a[1] * s2[k];
            }
        }
        let (lo, hi) = model.mesh.bounding_box();
        let atol = opts.atol_rel * (hi - lo).norm();
        let targets: Vec<f64> = cons.rows.iter().map(|r| r.target.eval(t1)[0]).collect();

        // stress σ_tot = hist + k D̂ (E − E_n) of element e at displacement u
        // co-rotational tetrahedra in the optimised path: the polar rotation
        // of each element starts from the element's previous one
        let warm = D == 3 && measure == super::StrainMeasure::Corotational && opts.reuse_tangent;
        let mut rots = std::mem::take(&mut self.rotations);
        if warm && rots.len() != ne * D * D {
            rots.clear();
            rots.resize(ne * D * D, f64::NAN);
        }
        // (`last`: the evaluation at the step's result, which also
        // re-orthonormalizes the kept rotations)
        let mut stress = |e: usize, el: &super::ElementData<D>, u: &[f64], last: bool| {
            let mut strain = [0.0; 6];
            let g = if warm {
                let f = el.deformation_gradient(u);
                let slot = &mut rots[e * D * D..(e + 1) * D * D];
                let prev =
                    (!slot[0].is_nan()).then(|| SMatrix::<f64, D, D>::from_column_slice(slot));
                let (r, rt_f) = rotation::polar_rotation_from(&f, prev.as_ref(), last);
                slot.copy_from_slice(r.as_slice());
                strain_to_voigt(&(rt_f - SMatrix::<f64, D, D>::identity()), &mut strain);
                r
            } else {
                let kin = el.kinematics(measure, u);
                strain = kin.strain;
                kin.g
            };
            let c = &coefs[el.region];
            let mut de = [0.0; 6];
            for k in 0..nv {
                de[k] = strain[k] - e0[e * nv + k];
            }
            // D̂ (E − E_n) and the stress
            let mut dh_de = [0.0; 6];
            model.dhat_mul(el.region, &de[..nv], &mut dh_de[..nv]);
            let mut s = [0.0; 6];
            for k in 0..nv {
                s[k] = hist[e * nv + k] + c.e_eff * dh_de[k];
            }
            (g, s, de, dh_de)
        };

        let mut du: Vec<f64> = state.v.iter().map(|v| h * v).collect();
        let mut u = vec![0.0; n];
        let mut rhs = vec![0.0; n + m];
        let mut multipliers = vec![0.0; m];
        let key: FactorKey = (
            h.to_bits(),
            state.kappa,
            self.cons_key(cons, model.n_dofs()),
        );
        // the tangent in use: a kept one of this key (modified Newton), else
        // the chord iterations come first
        let mut tangent: Option<Arc<Factor>> = match &self.tangent {
            Some((k, f)) if opts.reuse_tangent && *k == key => Some(f.clone()),
            _ => None,
        };
        let mut use_tangent = opts.chord_iter == 0 || tangent.is_some();
        let mut refactor = tangent.is_none();
        let mut prev_norm = f64::INFINITY;
        let mut dn = f64::INFINITY;
        let mut tol = 0.0;
        let mut converged = false;
        let mut iters = 0;
        let fact0 = self.factorizations;
        let mut gs: Vec<(nalgebra::SMatrix<f64, D, D>, [f64; 6])> = Vec::with_capacity(ne);
        while iters < opts.max_iter {
            iters += 1;
            for i in 0..n {
                u[i] = state.u[i] + du[i];
            }
            rhs.iter_mut().for_each(|x| *x = 0.0);
            model.mass_mul_add(1.0 / h, &state.v, &mut rhs[..n]);
            model.mass_mul_add(-1.0 / (h * h), &du, &mut rhs[..n]);
            for i in 0..n {
                rhs[i] += f_ext[i];
            }
            // the frames and stresses are kept only for a tangent built now
            let build_tangent = use_tangent && (refactor || tangent.is_none());
            gs.clear();
            for (e, el) in model.elements.iter().enumerate() {
                let (g, s, _, _) = stress(e, el, &u, false);
                el.add_g_sigma(&g, &s, -1.0, &mut rhs[..n]);
                if build_tangent {
                    gs.push((g, s));
                }
            }
            for (r, row) in cons.rows.iter().enumerate() {
                let au: f64 = row.terms.iter().map(|&(d, c)| c * u[d]).sum();
                rhs[n + r] = targets[r] - au;
            }
            if use_tangent {
                if build_tangent {
                    let f = Arc::new(self.build_factor(model, cons, h, None, |e, el, push| {
                        let (lam, mu) = model.lame[el.region];
                        let (g, s) = &gs[e];
                        let geo = (measure == super::StrainMeasure::Green).then_some(&s[..nv]);
                        el.add_tangent(g, lam, mu, coefs[el.region].e_eff, geo, push);
                    })?);
                    self.tangent_iterations += 1;
                    if opts.reuse_tangent {
                        self.tangent = Some((key, f.clone()));
                    }
                    tangent = Some(f);
                    refactor = false;
                }
                tangent
                    .as_ref()
                    .expect("tangent factorized")
                    .solve_in_place(&mut rhs);
            } else {
                let lu = self.factor(model, cons, h, state.kappa, &coefs)?;
                lu.solve_in_place(&mut rhs);
            }
            dn = 0.0f64;
            let mut un = 0.0f64;
            for i in 0..n {
                du[i] += rhs[i];
                dn = dn.max(rhs[i].abs());
                un = un.max(du[i].abs());
            }
            for r in 0..m {
                multipliers[r] = -rhs[n + r];
            }
            if !dn.is_finite() || rhs[..n].iter().any(|x| !x.is_finite()) {
                dn = f64::NAN;
                break;
            }
            // error left after this correction: ‖δ‖ itself, or ρ/(1−ρ)‖δ‖
            // with the observed contraction ρ < 1/2
            let rho = dn / prev_norm;
            let err = if prev_norm.is_finite() && rho < 0.5 {
                dn * rho / (1.0 - rho)
            } else {
                dn
            };
            tol = opts.rtol * un + atol;
            if err <= tol {
                converged = true;
                break;
            }
            if !use_tangent {
                if iters >= opts.chord_iter || dn > 0.5 * prev_norm {
                    use_tangent = true;
                    refactor = true;
                }
            } else if !opts.reuse_tangent || (prev_norm.is_finite() && rho > opts.reuse_contraction)
            {
                refactor = true;
            }
            prev_norm = dn;
        }
        self.newton_iterations += iters;

        let mut next = state.clone();
        next.t = t1;
        for i in 0..n {
            next.u[i] = state.u[i] + du[i];
            next.v[i] = du[i] / h;
        }
        // branch update and the residual r = M(Δu − h v_n)/h² − f_int − f_ext
        // − Aᵀℓ at the returned state
        let mut res = vec![0.0; n];
        model.mass_mul_add(-1.0 / h, &state.v, &mut res);
        model.mass_mul_add(1.0 / (h * h), &du, &mut res);
        for i in 0..n {
            res[i] -= f_ext[i];
        }
        for (r, row) in cons.rows.iter().enumerate() {
            for &(d, c) in &row.terms {
                res[d] -= c * multipliers[r];
            }
        }
        let mut e1 = vec![0.0; ne * nv];
        for (e, el) in model.elements.iter().enumerate() {
            let c = &coefs[el.region];
            let (g, s, de, dh_de) = stress(e, el, &next.u, true);
            el.add_g_sigma(&g, &s, 1.0, &mut res);
            for k in 0..nv {
                e1[e * nv + k] = e0[e * nv + k] + de[k];
            }
            for i in 0..2 {
                let s = &mut next.branch[(e * 2 + i) * nv..(e * 2 + i + 1) * nv];
                for k in 0..nv {
                    s[k] = c.a[i] * s[k] + c.eb[i] * dh_de[k];
                }
            }
        }
        let residual = res.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        if warm {
            self.rotations = rots;
        }
        self.last_strain = Some((measure, next.u.clone(), e1));
        Ok((
            next,
            StepReport {
                multipliers,
                newton_iterations: iters,
                newton_converged: converged,
                newton_residual: residual,
                newton_correction: dn,
                newton_tolerance: tol,
                factorizations: self.factorizations - fact0,
            },
        ))
    }
}
