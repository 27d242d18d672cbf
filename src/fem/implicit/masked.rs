//! One symbolic structure for every set of prescribed dofs, and low-rank
//! updates of a factorization when that set changes (the contact rows of
//! a 3D object going into the KKT system).
//!
//! **Masking.** With the prescribed dofs P (rows c_r u_d = b_r), the
//! condensed system K_ff x_f = f_f − K_fp x_p of [`super::condensed`] is
//! the same as the full-size system
//!
//!   K̃ x = f̃,  K̃ = K with the rows and columns of P replaced by the
//!   identity,  f̃_f = f_f − K_fp x_p,  f̃_p = x_p,
//!
//! whose sparsity is that of K whatever P is. So the structure of K (value
//! slots, scatter maps, AMD ordering and symbolic Cholesky) is computed
//! once per mesh ([`CondensedPattern`] of the unconstrained model) and a
//! new P costs one numeric factorization. The reaction at a prescribed dof
//! is f_d − (K x)_d (the multiplier y_r = that / c_r).
//!
//! **Updates.** Let a factorized base have the prescribed set P₀ and the
//! step need P₁ = P₀ ∪ A ∖ R (A: dofs to prescribe, R: dofs to free). With
//! x⁰ the base solution (targets of P₀ ∩ P₁ as given, any values on R),
//! the P₁ solution is x = x⁰ + Σ_{a∈A} μ_a z_a + Σ_{r∈R} g_r w_r, z_a
//! the base response to a unit force on a, w_r the base response to a unit
//! displacement of r, where μ (the force that holds a at its target) and
//! g (the displacement added at r so that it carries no reaction) solve the
//! k × k
//! system (k = |A| + |R|)
//!
//!   x⁰_a + Σ_j s_j v_j[a] = x_a (a ∈ A),  ρ⁰_r + Σ_j s_j ρ_j[r] = 0 (r ∈ R),
//!
//! s = (μ, g), v_j = z_a or w_r, ρ the reactions at P₀. This is the Schur
//! complement of the changed rows: exact, it differs from a refactorization
//! by rounding only. The reaction at a ∈ A is −μ_a. A response costs one
//! solve with the base factor and is kept with the base, so a contact that
//! comes and goes costs nothing the second time; a set more than
//! `max_rank` dofs away from the base is factorized as a new base. The
//! passes of one step (the same loads and kept targets, contacts found or
//! lost) share one base solve x⁰: the base keeps its last solve, and the
//! freed dofs take their values from it.

#![allow(clippy::needless_range_loop)]

use super::super::model::FeModel;
use super::condensed::CondensedPattern;
use crate::fem::ConstraintSet;
use crate::linalg::LinalgError;
use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The prescribed dofs of a constraint set whose rows are each one distinct
/// dof, with the row of each.
pub(crate) struct Prescribed {
    /// Constraint row of each dof (`usize::MAX` = free).
    row_of: Vec<usize>,
    /// Coefficient c_r of each row.
    coef: Vec<f64>,
}

impl Prescribed {
    /// None if some row is not a single distinct dof with c ≠ 0.
    pub fn of(cons: &ConstraintSet, n: usize) -> Option<Self> {
        let mut row_of = vec![usize::MAX; n];
        for (r, row) in cons.rows.iter().enumerate() {
            let &[(d, c)] = row.terms.as_slice() else {
                return None;
            };
            if c == 0.0 || d >= n || row_of[d] != usize::MAX {
                return None;
            }
            row_of[d] = r;
        }
        Some(Self {
            row_of,
            coef: cons.rows.iter().map(|r| r.terms[0].1).collect(),
        })
    }

    fn is_prescribed(&self, d: usize) -> bool {
        self.row_of[d] != usize::MAX
    }

    /// A cache key of the rows (dof, row and coefficient of each), with
    /// the top bit set so that it never equals a constraint pattern id.
    pub fn key(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        for (d, &r) in self.row_of.iter().enumerate() {
            if r != usize::MAX {
                (d, r, self.coef[r].to_bits()).hash(&mut h);
            }
        }
        h.finish() | MASKED_KEY_BIT
    }
}

/// Set in every [`Prescribed::key`].
pub(crate) const MASKED_KEY_BIT: u64 = 1 << 63;

/// Most responses kept per base.
const MAX_RESPONSES: usize = 512;

/// Changed-dof solves after which a kept update is refactorized as a base
/// ([`MaskedFactor::worth_refactorizing`]).
const PROMOTE_WORK: usize = 8000;

/// Base response of one changed dof: the displacement (n) and the
/// reactions at the base's prescribed dofs (n, 0 elsewhere).
struct Response {
    x: Vec<f64>,
    reaction: Vec<f64>,
}

/// A numeric factorization of K̃ for one prescribed set P₀ (module docs).
pub(crate) struct MaskedBase {
    pattern: Arc<CondensedPattern>,
    /// P₀ membership per dof.
    prescribed: Vec<bool>,
    /// Numeric Cholesky factor of K̃.
    l: Vec<f64>,
    /// The columns of the unmasked K (both triangles) at the P₀ dofs:
    /// (dof, rows, values); the only part of K a solve needs.
    k_cols: Vec<(usize, Vec<usize>, Vec<f64>)>,
    /// Responses by dof (a force on a free dof of P₀, a unit
    /// displacement of a prescribed one).
    responses: Mutex<HashMap<usize, Arc<Response>>>,
    /// The last solve: (f, x_p at P₀ in `k_cols` order, x, reactions).
    /// The passes of one step (contacts found, lost) solve with the same
    /// loads and, on the dofs they keep, the same targets: they reuse it.
    last: Mutex<Option<[Vec<f64>; 4]>>,
}

impl Drop for MaskedBase {
    fn drop(&mut self) {
        self.pattern.recycle(std::mem::take(&mut self.l));
    }
}

impl MaskedBase {
    /// Factorizes the assembled unmasked values `vals` of the unconstrained
    /// `pattern` with the dofs `prescribed` masked; `Ok(None)` if K_ff is
    /// not positive definite.
    pub fn factor(
        pattern: &Arc<CondensedPattern>,
        vals: &[f64],
        prescribed: &Prescribed,
    ) -> Result<Option<Self>, LinalgError> {
        let n = pattern.n;
        let mask: Vec<bool> = (0..n).map(|d| prescribed.is_prescribed(d)).collect();
        let mut masked = vals[..pattern.nnz_ff()].to_vec();
        for j in 0..n {
            for s in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let i = pattern.row_idx[s];
                if mask[i] || mask[j] {
                    masked[s] = if i == j { 1.0 } else { 0.0 };
                }
            }
        }
        let Some(l) = pattern.numeric_llt(&masked)? else {
            return Ok(None);
        };
        let mut slot = vec![usize::MAX; n];
        let mut k_cols = Vec::new();
        for d in 0..n {
            if mask[d] {
                slot[d] = k_cols.len();
                k_cols.push((d, Vec::new(), Vec::new()));
            }
        }
        for j in 0..n {
            for s in pattern.col_ptr[j]..pattern.col_ptr[j + 1] {
                let (i, v) = (pattern.row_idx[s], vals[s]);
                if mask[j] {
                    let c = &mut k_cols[slot[j]];
                    c.1.push(i);
                    c.2.push(v);
                }
                if mask[i] && i != j {
                    let c = &mut k_cols[slot[i]];
                    c.1.push(j);
                    c.2.push(v);
                }
            }
        }
        Ok(Some(Self {
            pattern: pattern.clone(),
            prescribed: mask,
            l,
            k_cols,
            responses: Mutex::new(HashMap::new()),
            last: Mutex::new(None),
        }))
    }

    /// Heap bytes of the factor and the kept responses.
    pub fn bytes(&self) -> usize {
        let nr = self.responses.lock().map_or(0, |r| r.len());
        let nk: usize = self.k_cols.iter().map(|c| c.1.len()).sum();
        8 * (self.l.len() + 2 * nk + (2 * nr + 4) * self.pattern.n)
    }

    /// The masked right-hand side f̃ (f_f − K_fp x_p, x_p) for loads `f`
    /// and prescribed displacements `xp` (read at P₀).
    fn masked_rhs(&self, f: &[f64], xp: &[f64], r: &mut [f64]) {
        r.copy_from_slice(f);
        for (d, rows, vals) in &self.k_cols {
            let x = xp[*d];
            if x != 0.0 {
                for (&i, &v) in rows.iter().zip(vals) {
                    r[i] -= v * x;
                }
            }
        }
        for (d, _, _) in &self.k_cols {
            r[*d] = xp[*d];
        }
    }

    /// The reactions f_d − (K x)_d at P₀ (0 elsewhere).
    fn reactions(&self, f: &[f64], x: &[f64]) -> Vec<f64> {
        let mut reaction = vec![0.0; self.pattern.n];
        for (d, rows, vals) in &self.k_cols {
            let kx: f64 = rows.iter().zip(vals).map(|(&i, &v)| v * x[i]).sum();
            reaction[*d] = f[*d] - kx;
        }
        reaction
    }

    /// Solves with P₀: `f` the loads (n), `xp` the displacements of the
    /// prescribed dofs (read at P₀ only). Returns x (n) and the reactions
    /// f_d − (K x)_d at P₀ (0 elsewhere).
    fn solve_dofs(&self, f: &[f64], xp: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let xp0: Vec<f64> = self.k_cols.iter().map(|c| xp[c.0]).collect();
        let mut last = match self.last.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        if let Some([lf, lx, x, r]) = &*last {
            if lf[..] == f[..] && *lx == xp0 {
                return (x.clone(), r.clone());
            }
        }
        let mut x = vec![0.0; self.pattern.n];
        self.masked_rhs(f, xp, &mut x);
        self.pattern.llt_solve(&self.l, &mut x);
        let reaction = self.reactions(f, &x);
        *last = Some([f.to_vec(), xp0, x.clone(), reaction.clone()]);
        (x, reaction)
    }

    /// Sets `xp` at the P₀ dofs that `rows` frees to the values of the
    /// last solve (any value gives the same updated solution; these let the
    /// last solve be reused).
    fn fill_freed(&self, rows: &Prescribed, xp: &mut [f64]) {
        let last = match self.last.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        if let Some([_, lx, _, _]) = &*last {
            for (c, &v) in self.k_cols.iter().zip(lx) {
                if !rows.is_prescribed(c.0) {
                    xp[c.0] = v;
                }
            }
        }
    }

    /// The responses of the changed dofs `ds`, the missing ones computed
    /// in one blocked solve and kept.
    fn responses(&self, ds: &[usize]) -> Vec<Arc<Response>> {
        let n = self.pattern.n;
        let mut map = match self.responses.lock() {
            Ok(m) => m,
            Err(p) => p.into_inner(),
        };
        let missing: Vec<usize> = ds
            .iter()
            .copied()
            .filter(|d| !map.contains_key(d))
            .collect();
        // bound the kept responses: a base far from the sets in use is
        // replaced soon anyway
        if map.len() + missing.len() > MAX_RESPONSES {
            map.retain(|d, _| ds.contains(d));
        }
        if !missing.is_empty() {
            let k = missing.len();
            let zero = vec![0.0; n];
            let mut unit = vec![0.0; n];
            let mut block = vec![0.0; n * k];
            for (j, &d) in missing.iter().enumerate() {
                unit[d] = 1.0;
                let col = &mut block[j * n..(j + 1) * n];
                if self.prescribed[d] {
                    self.masked_rhs(&zero, &unit, col);
                } else {
                    self.masked_rhs(&unit, &zero, col);
                }
                unit[d] = 0.0;
            }
            self.pattern.llt_solve_many(&self.l, &mut block, k);
            for (j, &d) in missing.iter().enumerate() {
                let x = block[j * n..(j + 1) * n].to_vec();
                unit[d] = if self.prescribed[d] { 0.0 } else { 1.0 };
                let reaction = self.reactions(&unit, &x);
                unit[d] = 0.0;
                map.insert(d, Arc::new(Response { x, reaction }));
            }
        }
        ds.iter().map(|d| map[d].clone()).collect()
    }

    /// Dofs by which `p` differs from P₀ (ascending), or None if more than
    /// `max_rank`.
    fn changed(&self, p: &Prescribed, max_rank: usize) -> Option<Vec<usize>> {
        let mut out = Vec::new();
        for d in 0..self.pattern.n {
            if self.prescribed[d] != p.is_prescribed(d) {
                if out.len() == max_rank {
                    return None;
                }
                out.push(d);
            }
        }
        Some(out)
    }

    /// True if this base was factorized for `model`'s structure.
    pub fn matches<const D: usize>(&self, model: &FeModel<D>) -> bool {
        self.pattern.n == model.n_dofs() && self.pattern.n_elements == model.elements.len()
    }
}

/// The step matrix for one constraint set: a [`MaskedBase`] and, when its
/// prescribed set differs from the base's, the Schur complement of the
/// changed dofs (module docs).
pub(crate) struct MaskedFactor {
    base: Arc<MaskedBase>,
    rows: Prescribed,
    /// Changed dofs and their responses.
    changed: Vec<usize>,
    responses: Vec<Arc<Response>>,
    /// LU of the k × k system.
    schur: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    /// Solves made with it (for [`Self::worth_refactorizing`]).
    uses: AtomicUsize,
}

impl MaskedFactor {
    /// The factor of `rows` on `base`, or None if more than `max_rank` dofs
    /// differ (or the update system is singular).
    pub fn update(base: &Arc<MaskedBase>, rows: Prescribed, max_rank: usize) -> Option<Self> {
        let changed = base.changed(&rows, max_rank)?;
        let responses = base.responses(&changed);
        let k = changed.len();
        let schur = if k == 0 {
            None
        } else {
            let m = DMatrix::from_fn(k, k, |i, j| {
                let d = changed[i];
                if base.prescribed[d] {
                    responses[j].reaction[d]
                } else {
                    responses[j].x[d]
                }
            });
            let lu = m.lu();
            if !lu.is_invertible() {
                return None;
            }
            Some(lu)
        };
        Some(Self {
            base: base.clone(),
            rows,
            changed,
            responses,
            schur,
            uses: AtomicUsize::new(0),
        })
    }

    /// A factor on `base` with no change (its own prescribed set).
    pub fn of_base(base: Arc<MaskedBase>, rows: Prescribed) -> Self {
        Self {
            base,
            rows,
            changed: Vec::new(),
            responses: Vec::new(),
            schur: None,
            uses: AtomicUsize::new(0),
        }
    }

    /// Counts one more use and says whether the updates it has cost
    /// (k changed dofs: k response columns added per solve) now exceed
    /// about one factorization: after `PROMOTE_WORK / k` uses (each use
    /// reads k · n response entries, about as much as the factor itself
    /// when k ≈ 100). A contact set kept that long is then factorized as a
    /// base of its own.
    pub fn worth_refactorizing(&self) -> bool {
        let k = self.changed.len();
        if k == 0 {
            return false;
        }
        let uses = self.uses.fetch_add(1, Ordering::Relaxed) + 1;
        uses * k >= PROMOTE_WORK
    }

    pub fn base(&self) -> &Arc<MaskedBase> {
        &self.base
    }

    /// Heap bytes of its own (the base excluded).
    pub fn bytes(&self) -> usize {
        8 * (self.rows.row_of.len() + self.rows.coef.len() + self.changed.len().pow(2))
    }

    /// Solves the KKT system in place: on input `b = [f; g]` (n + m), on
    /// output `[Δu; y]` with K Δu + Aᵀ y = f, A Δu = g.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.base.pattern.n;
        let rows = &self.rows;
        let mut xp = vec![0.0; n];
        for d in 0..n {
            let r = rows.row_of[d];
            if r != usize::MAX {
                xp[d] = b[n + r] / rows.coef[r];
            }
        }
        if self.schur.is_some() {
            self.base.fill_freed(rows, &mut xp);
        }
        let (mut x, mut reaction) = self.base.solve_dofs(&b[..n], &xp);
        if let Some(lu) = &self.schur {
            let k = self.changed.len();
            let rhs = DVector::from_fn(k, |i, _| {
                let d = self.changed[i];
                if self.base.prescribed[d] {
                    -reaction[d]
                } else {
                    xp[d] - x[d]
                }
            });
            let s = lu.solve(&rhs).expect("invertible (checked at creation)");
            for (j, resp) in self.responses.iter().enumerate() {
                let sj = s[j];
                for (xd, rd) in x.iter_mut().zip(&resp.x) {
                    *xd += sj * rd;
                }
                for (d, _, _) in &self.base.k_cols {
                    reaction[*d] += sj * resp.reaction[*d];
                }
            }
            for (i, &d) in self.changed.iter().enumerate() {
                if self.base.prescribed[d] {
                    // freed: exactly at its solved displacement, no reaction
                    reaction[d] = 0.0;
                } else {
                    x[d] = xp[d];
                    reaction[d] = -s[i];
                }
            }
        }
        for d in 0..n {
            let r = rows.row_of[d];
            if r != usize::MAX {
                b[n + r] = reaction[d] / rows.coef[r];
            }
        }
        b[..n].copy_from_slice(&x);
    }
}
