//! Condensed step matrices of the implicit integrator.
//!
//! When every constraint row prescribes one distinct dof (`c_r u_d = b_r`,
//! the bottom and pusher rows of the trials and scenes), the KKT system
//!
//!   [K  Aᵀ] [Δu]   [f]
//!   [A  0 ] [y ] = [g]
//!
//! is solved by condensation: the prescribed dofs are x_c = g/c, the free
//! ones solve K_ff x_f = f_f − K_fc x_c by sparse Cholesky (K_ff is
//! symmetric positive definite for M/h² + stiffness), and the multiplier of
//! row r (dof d) is y_r = (f_d − (K x)_d)/c_r.
//!
//! [`CondensedPattern`] is everything that depends only on the mesh and the
//! constrained dofs, computed once per constraint pattern: the numbering of
//! the free dofs, the sparsity of the lower triangle of K_ff (CSC), the
//! coupling entries (K_fc and the full prescribed rows, CSR), the symbolic
//! Cholesky analysis (AMD ordering, or nested dissection where that fills
//! less: [`super::ordering`]), and a scatter map from each element
//! matrix entry to its value slot. A [`CondensedFactor`] then holds only the
//! numeric Cholesky factor and the coupling values: assembling a new matrix
//! is one pass over the elements writing into a value array (no triplet
//! lists, sorting or duplicate merging), and factorizing it reuses the
//! symbolic analysis.

#![allow(clippy::needless_range_loop)]

use super::super::model::FeModel;
use super::super::ElementData;
use super::ordering::nested_dissection;
use crate::fem::ConstraintSet;
use crate::linalg::LinalgError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Par, Side};
use nalgebra::SMatrix;
use std::sync::{Arc, Mutex};

/// Free dofs from which nested dissection is tried next to AMD (below it
/// the analysis costs more than the fill it saves).
const ND_MIN_DOFS: usize = 2000;

/// Free dofs from which the factor is supernodal whatever faer's flop
/// estimate says: on 2D meshes faer picks the simplicial form, whose solve
/// reads a row index with every entry; the supernodal one (with the solve of
/// `trisolve`) solves 35–40 % faster and factorizes faster from about
/// 1,600 free dofs on, though its relaxed supernodes store 40 % more
/// entries. Below, the two are alike.
const SUPERNODAL_MIN_DOFS: usize = 1000;

/// Marks an element-matrix entry that has no slot (upper triangle of K_ff).
const NO_SLOT: u32 = u32::MAX;

/// The structure of the condensed step matrix for one constraint pattern
/// (module docs).
pub(crate) struct CondensedPattern {
    /// [`ConstraintSet::pattern_id`] this was built for.
    pub pattern_id: u64,
    /// Number of dofs and elements of the model it was built for.
    pub n: usize,
    pub n_elements: usize,
    /// Free index of each dof (`usize::MAX` for prescribed dofs).
    pub(super) free: Vec<usize>,
    /// Constraint row of each prescribed dof (`usize::MAX` for free dofs).
    pub(super) row_of: Vec<usize>,
    /// Coefficient c_r of each row.
    pub(super) coef: Vec<f64>,
    /// Number of free dofs.
    pub(super) nf: usize,
    /// Lower triangle of K_ff, compressed columns.
    pub(super) col_ptr: Vec<usize>,
    pub(super) row_idx: Vec<usize>,
    /// Coupling entries, compressed rows over all dofs: for a free row the
    /// entries in prescribed columns, for a prescribed row all entries.
    pub(super) cpl_ptr: Vec<usize>,
    pub(super) cpl_col: Vec<usize>,
    /// Value slot of each element-matrix entry, `per_element` per element in
    /// the order of [`ElementData::add_tangent`] (a, b, i, j): slots below
    /// `nnz_ff` are K_ff entries, the rest coupling entries.
    pub(super) elem_map: Vec<u32>,
    pub(super) per_element: usize,
    /// (slot, mass value) of every mass-matrix entry.
    pub(super) mass_map: Vec<(u32, f64)>,
    /// Symbolic Cholesky analysis of K_ff.
    pub(super) symbolic: SymbolicCholesky<usize>,
    /// Factor entries with the AMD ordering and, when it was tried, with
    /// nested dissection; the smaller is used (read by the ordering tests).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(super) fill: (usize, Option<usize>),
    /// Factor buffers of dropped factorizations and the factorization's
    /// scratch memory, reused by the next [`Self::numeric_llt`]: a fresh
    /// 5 MB buffer costs a page fault per 4 kB on first touch (5 % of the
    /// 3D slab trial, which factorizes 33 times).
    recycled: Mutex<Recycled>,
    /// The element part of the linear (Cauchy) step matrix at unit scale,
    /// per region ([`Self::assemble_linear`]).
    unit_stiffness: Mutex<Option<Arc<UnitStiffness>>>,
}

/// Σ_{e ∈ r} V_e B_eᵀ D̂_r B_e in a pattern's value slots for every region
/// r, and the normalized Lamé constants (λ̂, μ̂) per region it was built
/// with.
struct UnitStiffness {
    lame: Vec<(f64, f64)>,
    regions: Vec<Vec<f64>>,
}

/// See [`CondensedPattern::recycled`].
#[derive(Default)]
struct Recycled {
    factors: Vec<Vec<f64>>,
    scratch: Option<MemBuffer>,
}

/// Factor buffers kept for reuse per pattern.
const RECYCLED_FACTORS: usize = 1;

impl CondensedPattern {
    /// The pattern of `model` under `cons`, or `None` when some row is not a
    /// single prescribed dof (then the caller factorizes the full KKT matrix).
    pub fn new<const D: usize>(
        model: &FeModel<D>,
        cons: &ConstraintSet,
    ) -> Result<Option<Self>, LinalgError> {
        let n = model.n_dofs();
        let mut row_of = vec![usize::MAX; n];
        for (r, row) in cons.rows.iter().enumerate() {
            if row.terms.len() != 1 || row.terms[0].1 == 0.0 || row_of[row.terms[0].0] != usize::MAX
            {
                return Ok(None);
            }
            row_of[row.terms[0].0] = r;
        }
        let mut free = vec![usize::MAX; n];
        let mut nf = 0;
        for d in 0..n {
            if row_of[d] == usize::MAX {
                free[d] = nf;
                nf += 1;
            }
        }
        if nf == 0 {
            return Ok(None);
        }
        let nn = D + 1;
        let per_element = nn * nn * D * D;
        // global (row, col) of every element entry and of the mass entries
        let mut mass_entries: Vec<(usize, usize, f64)> = Vec::new();
        match &model.mass_consistent {
            Some(m) => {
                for r in 0..m.n_rows {
                    for k in m.row_ptr[r]..m.row_ptr[r + 1] {
                        mass_entries.push((r, m.cols[k], m.vals[k]));
                    }
                }
            }
            None => {
                mass_entries.extend(model.mass_diag.iter().enumerate().map(|(d, &m)| (d, d, m)))
            }
        }
        let elem_entry = |el: &ElementData<D>, k: usize| -> (usize, usize) {
            // k = ((a·nn + b)·D + i)·D + j
            let j = k % D;
            let i = (k / D) % D;
            let b = (k / (D * D)) % nn;
            let a = k / (D * D * nn);
            (el.nodes[a] * D + i, el.nodes[b] * D + j)
        };
        let mut ff: Vec<(u32, u32)> = Vec::new(); // (free col, free row), row >= col
        let mut cp: Vec<(u32, u32)> = Vec::new(); // (row, col)
        let mut classify = |r: usize, c: usize| {
            let (fr, fc) = (free[r], free[c]);
            if fr != usize::MAX && fc != usize::MAX {
                if fr >= fc {
                    ff.push((fc as u32, fr as u32));
                }
            } else {
                cp.push((r as u32, c as u32));
            }
        };
        for el in &model.elements {
            for k in 0..per_element {
                let (r, c) = elem_entry(el, k);
                classify(r, c);
            }
        }
        for &(r, c, _) in &mass_entries {
            classify(r, c);
        }
        ff.sort_unstable();
        ff.dedup();
        cp.sort_unstable();
        cp.dedup();
        let nnz_ff = ff.len();
        if nnz_ff + cp.len() >= NO_SLOT as usize {
            return Err(LinalgError::Assembly(format!(
                "condensed step matrix too large ({} entries)",
                nnz_ff + cp.len()
            )));
        }
        let mut col_ptr = vec![0usize; nf + 1];
        for &(c, _) in &ff {
            col_ptr[c as usize + 1] += 1;
        }
        for c in 0..nf {
            col_ptr[c + 1] += col_ptr[c];
        }
        let row_idx: Vec<usize> = ff.iter().map(|&(_, r)| r as usize).collect();
        drop(ff);
        let mut cpl_ptr = vec![0usize; n + 1];
        for &(r, _) in &cp {
            cpl_ptr[r as usize + 1] += 1;
        }
        for r in 0..n {
            cpl_ptr[r + 1] += cpl_ptr[r];
        }
        let cpl_col: Vec<usize> = cp.iter().map(|&(_, c)| c as usize).collect();
        drop(cp);
        let slot = |r: usize, c: usize| -> u32 {
            let (fr, fc) = (free[r], free[c]);
            if fr != usize::MAX && fc != usize::MAX {
                if fr < fc {
                    return NO_SLOT;
                }
                let (s, e) = (col_ptr[fc], col_ptr[fc + 1]);
                let k = row_idx[s..e]
                    .binary_search(&fr)
                    .expect("entry in the K_ff pattern");
                (s + k) as u32
            } else {
                let (s, e) = (cpl_ptr[r], cpl_ptr[r + 1]);
                let k = cpl_col[s..e]
                    .binary_search(&c)
                    .expect("entry in the coupling pattern");
                (nnz_ff + s + k) as u32
            }
        };
        let mut elem_map = Vec::with_capacity(model.elements.len() * per_element);
        for el in &model.elements {
            for k in 0..per_element {
                let (r, c) = elem_entry(el, k);
                elem_map.push(slot(r, c));
            }
        }
        let mass_map: Vec<(u32, f64)> = mass_entries
            .iter()
            .filter_map(|&(r, c, v)| {
                let s = slot(r, c);
                (s != NO_SLOT).then_some((s, v))
            })
            .collect();
        let sym = SymbolicSparseColMatRef::new_checked(nf, nf, &col_ptr, None, &row_idx);
        let analyse = |ordering| {
            factorize_symbolic_cholesky(
                sym,
                Side::Lower,
                ordering,
                if nf >= SUPERNODAL_MIN_DOFS {
                    CholeskySymbolicParams {
                        supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                        ..Default::default()
                    }
                } else {
                    CholeskySymbolicParams::default()
                },
            )
            .map_err(|e| LinalgError::Factorization(format!("{e:?}")))
        };
        let mut symbolic = analyse(SymmetricOrdering::Amd)?;
        let mut fill = (symbolic.len_val(), None);
        if nf >= ND_MIN_DOFS {
            // nested dissection where it stores fewer entries (ordering.rs)
            let fwd = nested_dissection(model, &free, nf);
            let mut inv = vec![0usize; nf];
            for (k, &f) in fwd.iter().enumerate() {
                inv[f] = k;
            }
            let nd = analyse(SymmetricOrdering::Custom(PermRef::new_checked(
                &fwd, &inv, nf,
            )))?;
            fill.1 = Some(nd.len_val());
            log::debug!(
                "{nf} free dofs: factor entries {} by AMD, {} by nested dissection",
                fill.0,
                nd.len_val()
            );
            if nd.len_val() < symbolic.len_val() {
                symbolic = nd;
            }
        }
        Ok(Some(Self {
            pattern_id: cons.pattern_id(),
            n,
            n_elements: model.elements.len(),
            free,
            row_of,
            coef: cons.rows.iter().map(|r| r.terms[0].1).collect(),
            nf,
            col_ptr,
            row_idx,
            cpl_ptr,
            cpl_col,
            elem_map,
            per_element,
            mass_map,
            symbolic,
            fill,
            recycled: Mutex::new(Recycled::default()),
            unit_stiffness: Mutex::new(None),
        }))
    }

    /// True if this pattern was built for `model` under `cons`.
    pub fn matches<const D: usize>(&self, model: &FeModel<D>, cons: &ConstraintSet) -> bool {
        self.pattern_id == cons.pattern_id()
            && self.n == model.n_dofs()
            && self.n_elements == model.elements.len()
    }

    pub(super) fn nnz_ff(&self) -> usize {
        self.row_idx.len()
    }

    /// Number of value slots (K_ff lower triangle + coupling).
    pub fn n_slots(&self) -> usize {
        self.row_idx.len() + self.cpl_col.len()
    }

    /// Assembles `mass_scale · M + Σ_e (element matrix e)` into `vals`
    /// (resized to [`Self::n_slots`]). `element(e, el, push)` must push the
    /// element's entries exactly as [`ElementData::add_tangent`] does (every
    /// (a, b, i, j) in that order); the row and column passed to `push` are
    /// checked in debug builds.
    pub fn assemble<const D: usize>(
        &self,
        model: &FeModel<D>,
        mass_scale: f64,
        vals: &mut Vec<f64>,
        mut element: impl FnMut(usize, &ElementData<D>, &mut Scatter<'_>),
    ) {
        vals.clear();
        vals.resize(self.n_slots(), 0.0);
        for &(s, m) in &self.mass_map {
            vals[s as usize] += mass_scale * m;
        }
        let per = self.per_element;
        for (e, el) in model.elements.iter().enumerate() {
            let mut sc = Scatter {
                map: &self.elem_map[e * per..(e + 1) * per],
                vals,
                k: 0,
            };
            element(e, el, &mut sc);
            debug_assert_eq!(sc.k, per, "element {e} pushed {} entries", sc.k);
        }
    }

    /// Assembles the linear step matrix `mass_scale · M + Σ_r scale_r K̂_r`
    /// into `vals`, with K̂_r = Σ_{e ∈ r} V_e Bᵀ D̂_r B the unit-scale
    /// stiffness of region r (Eq. 3.30 with E_eff = `scales[r]`). The K̂_r
    /// are assembled once (and again if the model's Lamé constants
    /// change), so a new step size costs one pass over the value slots per
    /// region instead of one over the elements. Equals [`Self::assemble`]
    /// with [`ElementData::add_tangent`]`(I, λ̂, μ̂, scale_r, None)` up to
    /// rounding.
    pub fn assemble_linear<const D: usize>(
        &self,
        model: &FeModel<D>,
        mass_scale: f64,
        scales: &[f64],
        vals: &mut Vec<f64>,
    ) {
        let unit = self.unit_stiffness(model);
        vals.clear();
        vals.resize(self.n_slots(), 0.0);
        for &(s, m) in &self.mass_map {
            vals[s as usize] += mass_scale * m;
        }
        for (k, &c) in unit.regions.iter().zip(scales) {
            for (v, kk) in vals.iter_mut().zip(k) {
                *v += c * kk;
            }
        }
    }

    /// The unit-scale region stiffnesses of `model` (built on first use or
    /// when its Lamé constants differ from the cached ones).
    fn unit_stiffness<const D: usize>(&self, model: &FeModel<D>) -> Arc<UnitStiffness> {
        let mut cached = self
            .unit_stiffness
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some(u) = cached.as_ref() {
            if u.lame == model.lame {
                return u.clone();
            }
        }
        let id = SMatrix::<f64, D, D>::identity();
        let n_regions = model.lame.len();
        let used: Vec<bool> = (0..n_regions)
            .map(|r| model.elements.iter().any(|el| el.region == r))
            .collect();
        let regions = (0..n_regions)
            .map(|r| {
                if !used[r] {
                    return Vec::new();
                }
                let (lam, mu) = model.lame[r];
                let mut k = Vec::new();
                self.assemble(model, 0.0, &mut k, |_, el, sc| {
                    let scale = if el.region == r { 1.0 } else { 0.0 };
                    el.add_tangent(&id, lam, mu, scale, None, |i, j, v| sc.push(i, j, v))
                });
                k
            })
            .collect();
        let u = Arc::new(UnitStiffness {
            lame: model.lame.clone(),
            regions,
        });
        *cached = Some(u.clone());
        u
    }

    /// Factorizes the assembled values; `Ok(None)` if K_ff is not positive
    /// definite.
    pub fn factor(self: &Arc<Self>, vals: &[f64]) -> Result<Option<CondensedFactor>, LinalgError> {
        let nnz_ff = self.nnz_ff();
        Ok(self.numeric_llt(&vals[..nnz_ff])?.map(|l| CondensedFactor {
            pattern: self.clone(),
            l,
            cpl: vals[nnz_ff..].to_vec(),
        }))
    }

    /// Numeric Cholesky factor of the K_ff values `vals_ff` (lower
    /// triangle, this pattern's slots) with the shared symbolic analysis;
    /// `Ok(None)` if not positive definite.
    pub(super) fn numeric_llt(&self, vals_ff: &[f64]) -> Result<Option<Vec<f64>>, LinalgError> {
        let a = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(
                self.nf,
                self.nf,
                &self.col_ptr,
                None,
                &self.row_idx,
            ),
            vals_ff,
        );
        let len = self.symbolic.len_val();
        let (l, mem) = {
            let mut r = self.recycled.lock().unwrap_or_else(|e| e.into_inner());
            (r.factors.pop(), r.scratch.take())
        };
        // faer zeroes the factor's values itself
        let mut l = l.unwrap_or_else(|| vec![0.0; len]);
        l.resize(len, 0.0);
        let mut mem = match mem {
            Some(m) => m,
            None => MemBuffer::try_new(
                self.symbolic
                    .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            )
            .map_err(|e| LinalgError::Factorization(format!("{e:?}")))?,
        };
        let ok = self
            .symbolic
            .factorize_numeric_llt(
                &mut l,
                a,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .is_ok();
        self.recycled
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .scratch = Some(mem);
        if ok {
            Ok(Some(l))
        } else {
            self.recycle(l);
            Ok(None)
        }
    }

    /// Keeps the values of a dropped factor for the next factorization.
    pub(super) fn recycle(&self, l: Vec<f64>) {
        let mut r = self.recycled.lock().unwrap_or_else(|e| e.into_inner());
        if r.factors.len() < RECYCLED_FACTORS && l.len() == self.symbolic.len_val() {
            r.factors.push(l);
        }
    }

    /// Solves K_ff x = r in place with the numeric factor `l` of
    /// [`Self::numeric_llt`].
    pub(super) fn llt_solve(&self, l: &[f64], r: &mut [f64]) {
        let SymbolicCholeskyRaw::Supernodal(sn) = self.symbolic.raw() else {
            return self.llt_solve_many(l, r, 1);
        };
        let mut work = Vec::new();
        match self.symbolic.perm() {
            Some(perm) => {
                let (fwd, inv) = perm.arrays();
                let mut x: Vec<f64> = fwd.iter().map(|&f| r[f]).collect();
                super::trisolve::llt_solve(sn, l, &mut x, &mut work);
                for (ri, &k) in r.iter_mut().zip(inv) {
                    *ri = x[k];
                }
            }
            None => super::trisolve::llt_solve(sn, l, r, &mut work),
        }
    }

    /// Solves K_ff X = R in place for `k` right-hand sides (R column-major,
    /// `nf` × `k`): one blocked pass, far cheaper than `k` single solves.
    pub(super) fn llt_solve_many(&self, l: &[f64], r: &mut [f64], k: usize) {
        let mut mem = MemBuffer::new(self.symbolic.solve_in_place_scratch::<f64>(k, Par::Seq));
        LltRef::new(&self.symbolic, l).solve_in_place_with_conj(
            Conj::No,
            faer::MatMut::from_column_major_slice_mut(r, self.nf, k),
            Par::Seq,
            MemStack::new(&mut mem),
        );
    }
}

/// Writes one element's matrix entries into their value slots.
pub(crate) struct Scatter<'a> {
    map: &'a [u32],
    vals: &'a mut [f64],
    k: usize,
}

impl Scatter<'_> {
    /// Adds the next entry (row `_r`, column `_c`, value `v`).
    #[inline]
    pub fn push(&mut self, _r: usize, _c: usize, v: f64) {
        let s = self.map[self.k];
        self.k += 1;
        if s != NO_SLOT {
            self.vals[s as usize] += v;
        }
    }
}

/// A factorized condensed step matrix (module docs).
pub(crate) struct CondensedFactor {
    pattern: Arc<CondensedPattern>,
    /// Numeric Cholesky factor of K_ff.
    l: Vec<f64>,
    /// Coupling values (K_fc and the prescribed rows).
    cpl: Vec<f64>,
}

impl Drop for CondensedFactor {
    fn drop(&mut self) {
        self.pattern.recycle(std::mem::take(&mut self.l));
    }
}

impl CondensedFactor {
    /// Heap bytes held by this factor (the shared pattern excluded).
    pub fn bytes(&self) -> usize {
        8 * (self.l.len() + self.cpl.len())
    }

    /// Solves the KKT system in place: on input `b = [f; g]` (n + m), on
    /// output `[Δu; y]` with K Δu + Aᵀ y = f, A Δu = g.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let p = &*self.pattern;
        let n = p.n;
        let mut x = vec![0.0; n];
        for d in 0..n {
            let r = p.row_of[d];
            if r != usize::MAX {
                x[d] = b[n + r] / p.coef[r];
            }
        }
        // r_f = f_f − K_fc x_c
        let mut rf = vec![0.0; p.nf];
        for d in 0..n {
            let fd = p.free[d];
            if fd == usize::MAX {
                continue;
            }
            let mut sum = b[d];
            for k in p.cpl_ptr[d]..p.cpl_ptr[d + 1] {
                sum -= self.cpl[k] * x[p.cpl_col[k]];
            }
            rf[fd] = sum;
        }
        p.llt_solve(&self.l, &mut rf);
        for d in 0..n {
            if p.free[d] != usize::MAX {
                x[d] = rf[p.free[d]];
            }
        }
        // multipliers of the prescribed rows: y = (f_d − (K x)_d) / c
        for d in 0..n {
            let r = p.row_of[d];
            if r == usize::MAX {
                continue;
            }
            let mut kx = 0.0;
            for k in p.cpl_ptr[d]..p.cpl_ptr[d + 1] {
                kx += self.cpl[k] * x[p.cpl_col[k]];
            }
            b[n + r] = (b[d] - kx) / p.coef[r];
        }
        b[..n].copy_from_slice(&x);
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::fem::{ModelOptions, Trajectory};
    use crate::material::MaterialPresets;
    use crate::mesh::box3d::box_tets;

    /// Sweets material 1 on `mesh` with every dof of the nodes of the
    /// named node sets prescribed (also used by the ordering tests).
    pub(in crate::fem::implicit) fn fixed_model<const D: usize>(
        mesh: crate::mesh::Mesh<D>,
        sets: &[&str],
    ) -> (FeModel<D>, ConstraintSet) {
        let mat = MaterialPresets::shipped()
            .get("sweets-1-dual")
            .unwrap()
            .params;
        let model = FeModel::new(mesh, vec![mat], vec![1250.0], ModelOptions::default()).unwrap();
        let mut cons = ConstraintSet::new();
        let g = cons.group("fixed");
        for set in sets {
            for &nd in model.mesh.node_set(set) {
                for k in 0..D {
                    cons.prescribe(nd * D + k, Trajectory::constant(0.0), g);
                }
            }
        }
        (model, cons)
    }

    /// [`fixed_model`] and its condensed pattern with a step matrix
    /// (M·10⁴ + 2 K̂) factorized.
    fn factorized<const D: usize>(
        mesh: crate::mesh::Mesh<D>,
        sets: &[&str],
    ) -> (Arc<CondensedPattern>, Vec<f64>, CondensedFactor) {
        let (model, cons) = fixed_model(mesh, sets);
        let p = Arc::new(CondensedPattern::new(&model, &cons).unwrap().unwrap());
        let mut vals = Vec::new();
        let id = SMatrix::<f64, D, D>::identity();
        let (lam, mu) = model.lame[0];
        p.assemble(&model, 1e4, &mut vals, |_, el, sc| {
            el.add_tangent(&id, lam, mu, 2.0, None, &mut |r, c, v| sc.push(r, c, v))
        });
        let f = p.factor(&vals).unwrap().unwrap();
        (p, vals, f)
    }

    /// A box of tetrahedra (`cells` hexahedra of six), [`factorized`].
    fn box_factor(
        size: [f64; 3],
        cells: [usize; 3],
        faces: &[&str],
    ) -> (Arc<CondensedPattern>, Vec<f64>, CondensedFactor) {
        let mesh = box_tets(size[0], size[1], size[2], cells[0], cells[1], cells[2]).unwrap();
        factorized(mesh, faces)
    }

    /// A 2D rectangle of 40 × 30 cells (2,460 free dofs, bottom fixed),
    /// [`factorized`] (supernodal: above [`SUPERNODAL_MIN_DOFS`]).
    fn rectangle_factor() -> (Arc<CondensedPattern>, Vec<f64>, CondensedFactor) {
        use crate::mesh::structured::{rectangle, DiagonalPattern};
        let mesh = rectangle(0.04, 0.03, 40, 30, DiagonalPattern::default()).unwrap();
        factorized(mesh, &["bottom"])
    }

    /// K_ff x for the assembled lower triangle `vals` of `p` (independent
    /// of any factor).
    fn kff_mul(p: &CondensedPattern, vals: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; p.nf];
        for c in 0..p.nf {
            for k in p.col_ptr[c]..p.col_ptr[c + 1] {
                let r = p.row_idx[k];
                y[r] += vals[k] * x[c];
                if r != c {
                    y[c] += vals[k] * x[r];
                }
            }
        }
        y
    }

    /// The one-column supernodal solve (`trisolve`) solves K_ff x = b: its
    /// residual is at rounding level, and it agrees with faer's general
    /// solve, on the benchmark slab (top and bottom prescribed), the block
    /// of the 3D node scene (bottom only) and a 2D rectangle, with both the
    /// run-time-selected and the portable kernel.
    #[test]
    fn supernodal_solve_matches_faer_and_has_a_small_residual() {
        let slab = box_factor([0.058, 0.012, 0.0595], [12, 4, 18], &["bottom", "top"]);
        let block = box_factor([0.03, 0.04, 0.03], [10, 10, 9], &["bottom"]);
        let plane = rectangle_factor();
        for (p, vals, f) in [&slab, &block, &plane] {
            let SymbolicCholeskyRaw::Supernodal(sn) = p.symbolic.raw() else {
                panic!("the pattern of {} free dofs is not supernodal", p.nf);
            };
            let widths: Vec<usize> = (0..sn.n_supernodes())
                .map(|s| sn.supernode_end()[s] - sn.supernode_begin()[s])
                .collect();
            let mut sorted = widths.clone();
            sorted.sort_unstable();
            println!(
                "{} free dofs: {} supernodes, columns min {} median {} max {}",
                p.nf,
                sorted.len(),
                sorted[0],
                sorted[sorted.len() / 2],
                sorted[sorted.len() - 1]
            );
            assert!(widths.iter().any(|w| w % 4 != 0) && widths.iter().any(|&w| w >= 8));
            let b: Vec<f64> = (0..p.nf)
                .map(|i| ((i * 7919) % 1000) as f64 / 1000.0 - 0.5)
                .collect();
            let mut reference = b.clone();
            p.llt_solve_many(&f.l, &mut reference, 1);
            let mut x = b.clone();
            p.llt_solve(&f.l, &mut x);
            // the portable kernel on the permuted vector
            let (fwd, inv) = p.symbolic.perm().unwrap().arrays();
            let mut xp: Vec<f64> = fwd.iter().map(|&k| b[k]).collect();
            super::super::trisolve::llt_solve_portable(sn, &f.l, &mut xp, &mut Vec::new());
            let x_portable: Vec<f64> = inv.iter().map(|&k| xp[k]).collect();
            let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
            let scale = norm(&reference);
            for y in [&x, &x_portable] {
                let diff: Vec<f64> = y.iter().zip(&reference).map(|(a, r)| a - r).collect();
                assert!(
                    norm(&diff) <= 1e-12 * scale,
                    "differs from faer by {}",
                    norm(&diff) / scale
                );
                let r: Vec<f64> = kff_mul(p, vals, y)
                    .iter()
                    .zip(&b)
                    .map(|(k, b)| k - b)
                    .collect();
                assert!(
                    norm(&r) <= 1e-10 * norm(&b),
                    "relative residual {}",
                    norm(&r) / norm(&b)
                );
            }
        }
    }

    /// The linear step matrix from the cached unit-scale region
    /// stiffnesses equals the element-by-element assembly, on a box of two
    /// materials (the lower half of its tetrahedra region 1), and is
    /// rebuilt when the model's Lamé constants change.
    #[test]
    fn linear_assembly_from_region_stiffnesses_equals_element_assembly() {
        let presets = MaterialPresets::shipped();
        let m0 = presets.get("sweets-1-dual").unwrap().params;
        let m1 = presets.get("clay-red-08-sumc").unwrap().params;
        let mut mesh = box_tets(0.03, 0.02, 0.03, 4, 3, 4).unwrap();
        let ne = mesh.n_elements();
        for e in 0..ne / 2 {
            mesh.regions[e] = 1;
        }
        let opts = ModelOptions::default();
        let mut model = FeModel::new(mesh, vec![m0, m1], vec![1250.0, 1800.0], opts).unwrap();
        let mut cons = ConstraintSet::new();
        let g = cons.group("bottom");
        for &nd in model.mesh.node_set("bottom") {
            for k in 0..3 {
                cons.prescribe(nd * 3 + k, Trajectory::constant(0.0), g);
            }
        }
        let p = CondensedPattern::new(&model, &cons).unwrap().unwrap();
        let id = SMatrix::<f64, 3, 3>::identity();
        for round in 0..2 {
            let scales = [2.5e4, 7.0e3];
            let (mass, lame) = (3.0e3, model.lame.clone());
            let mut by_element = Vec::new();
            p.assemble(&model, mass, &mut by_element, |_, el, sc| {
                let (lam, mu) = lame[el.region];
                el.add_tangent(&id, lam, mu, scales[el.region], None, |i, j, v| {
                    sc.push(i, j, v)
                })
            });
            let mut by_region = Vec::new();
            p.assemble_linear(&model, mass, &scales, &mut by_region);
            let big = by_element.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(big > 0.0);
            let worst = by_element
                .iter()
                .zip(&by_region)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            assert!(worst <= 1e-13 * big, "round {round}: {worst} of {big}");
            // other Lamé constants for region 1: the cache must follow
            model.lame[1] = (model.lame[1].0 * 0.5, model.lame[1].1 * 1.5);
        }
    }
}
