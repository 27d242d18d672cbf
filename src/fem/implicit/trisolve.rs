//! The two triangular solves L y = b, Lᵀ x = y with a supernodal Cholesky
//! factor of faer, for one right-hand side.
//!
//! faer's own solve handles any number of right-hand sides and sends every
//! supernode's dense triangular solve and product through its generic
//! matrix kernels, whose set-up is a large part of the work on the small
//! supernodes of FE meshes (the 3D benchmark slab's factor has 175
//! supernodes of 3 to 345 columns, median 15). This one walks each
//! supernode's columns once:
//!
//! - forward: w ← [x_s; 0], then for every column j: w_j ← w_j / L_jj and
//!   w_{j+1..} −= L_{j+1..,j} w_j (one contiguous update over the
//!   diagonal block and the rows below it), then x_s ← w_top and the rows
//!   of the pattern get x_p += w_bot (= −L_ps x_s);
//! - backward: w ← [x_s; x_p], then for every column j from the last:
//!   w_j ← (w_j − L_{j+1..,j} · w_{j+1..}) / L_jj, then x_s ← w_top.
//!
//! Both are bound by reading L (8 bytes per entry, once per pass): on the
//! benchmark slab's 5 MB factor the two passes take about as long as two
//! streaming reads of it, 17 % less than faer's solve (README, Speed). The
//! column updates and dot products run four columns at a time, so that
//! the work vector is read once per four columns of L. On x86-64 the
//! kernels run in a copy compiled with AVX2 and FMA where the CPU has them
//! ([`super::cpu`]).

use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;

/// Solves L Lᵀ x = b in place (`x` holds b on entry), with `l` the values
/// of a supernodal factor of `sym` and `x` in the factor's (permuted)
/// order. `work` is resized as needed.
pub(crate) fn llt_solve(
    sym: &SymbolicSupernodalCholesky<usize>,
    l: &[f64],
    x: &mut [f64],
    work: &mut Vec<f64>,
) {
    super::cpu::dispatch(
        #[inline(always)]
        || llt_solve_generic(sym, l, x, work),
    );
}

/// [`llt_solve`] compiled for the baseline target (no run-time dispatch).
#[cfg(test)]
pub(crate) fn llt_solve_portable(
    sym: &SymbolicSupernodalCholesky<usize>,
    l: &[f64],
    x: &mut [f64],
    work: &mut Vec<f64>,
) {
    llt_solve_generic(sym, l, x, work);
}

/// One supernode: first column, columns, pattern rows, and its values
/// (column-major, `ld` = columns + pattern rows).
struct Supernode<'a> {
    start: usize,
    ncols: usize,
    pattern: &'a [usize],
    values: &'a [f64],
}

#[inline(always)]
fn supernode<'a>(
    sym: &'a SymbolicSupernodalCholesky<usize>,
    l: &'a [f64],
    s: usize,
) -> Supernode<'a> {
    let start = sym.supernode_begin()[s];
    let ncols = sym.supernode_end()[s] - start;
    let rp = sym.col_ptr_for_row_idx();
    let vp = sym.col_ptr_for_val();
    let pattern = &sym.row_idx()[rp[s]..rp[s + 1]];
    let values = &l[vp[s]..vp[s + 1]];
    debug_assert_eq!(values.len(), (ncols + pattern.len()) * ncols);
    Supernode {
        start,
        ncols,
        pattern,
        values,
    }
}

#[inline(always)]
fn llt_solve_generic(
    sym: &SymbolicSupernodalCholesky<usize>,
    l: &[f64],
    x: &mut [f64],
    work: &mut Vec<f64>,
) {
    let ns = sym.n_supernodes();
    for s in 0..ns {
        let sn = supernode(sym, l, s);
        let (w, r) = (sn.ncols, sn.pattern.len());
        let ld = w + r;
        work.clear();
        work.extend_from_slice(&x[sn.start..sn.start + w]);
        work.resize(ld, 0.0);
        forward_block(sn.values, ld, w, work);
        x[sn.start..sn.start + w].copy_from_slice(&work[..w]);
        // work[w..] = −L_bot x_s
        for (&i, &v) in sn.pattern.iter().zip(&work[w..]) {
            x[i] += v;
        }
    }
    for s in (0..ns).rev() {
        let sn = supernode(sym, l, s);
        let (w, r) = (sn.ncols, sn.pattern.len());
        let ld = w + r;
        work.clear();
        work.extend_from_slice(&x[sn.start..sn.start + w]);
        work.extend(sn.pattern.iter().map(|&i| x[i]));
        backward_block(sn.values, ld, w, work);
        x[sn.start..sn.start + w].copy_from_slice(&work[..w]);
    }
}

/// Forward elimination with one supernode's `w` columns (module docs).
#[inline(always)]
fn forward_block(a: &[f64], ld: usize, w: usize, v: &mut [f64]) {
    let mut j = 0;
    while j + 4 <= w {
        let c0 = &a[j * ld..(j + 1) * ld];
        let c1 = &a[(j + 1) * ld..(j + 2) * ld];
        let c2 = &a[(j + 2) * ld..(j + 3) * ld];
        let c3 = &a[(j + 3) * ld..(j + 4) * ld];
        // the 4 × 4 diagonal block
        let x0 = v[j] / c0[j];
        let x1 = (v[j + 1] - c0[j + 1] * x0) / c1[j + 1];
        let x2 = (v[j + 2] - c0[j + 2] * x0 - c1[j + 2] * x1) / c2[j + 2];
        let x3 = (v[j + 3] - c0[j + 3] * x0 - c1[j + 3] * x1 - c2[j + 3] * x2) / c3[j + 3];
        v[j] = x0;
        v[j + 1] = x1;
        v[j + 2] = x2;
        v[j + 3] = x3;
        let k = j + 4;
        for ((((vi, a0), a1), a2), a3) in v[k..]
            .iter_mut()
            .zip(&c0[k..])
            .zip(&c1[k..])
            .zip(&c2[k..])
            .zip(&c3[k..])
        {
            *vi -= a0 * x0 + a1 * x1 + a2 * x2 + a3 * x3;
        }
        j += 4;
    }
    while j < w {
        let c = &a[j * ld..(j + 1) * ld];
        let xj = v[j] / c[j];
        v[j] = xj;
        for (vi, ai) in v[j + 1..].iter_mut().zip(&c[j + 1..]) {
            *vi -= ai * xj;
        }
        j += 1;
    }
}

/// Σ a_i b_i with eight partial sums (vectorizable).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let (ac, ar) = a.split_at(a.len() - a.len() % 8);
    let (bc, br) = b.split_at(ac.len());
    for (x, y) in ac.chunks_exact(8).zip(bc.chunks_exact(8)) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ar.iter().zip(br) {
        s += x * y;
    }
    s
}

/// The four dot products (a0 · v, a1 · v, a2 · v, a3 · v), four partial
/// sums each (vectorizable).
#[inline(always)]
fn dot4(a0: &[f64], a1: &[f64], a2: &[f64], a3: &[f64], v: &[f64]) -> [f64; 4] {
    let n = v.len();
    let m = n - n % 4;
    let mut acc = [[0.0; 4]; 4];
    for ((((x, y0), y1), y2), y3) in v[..m]
        .chunks_exact(4)
        .zip(a0[..m].chunks_exact(4))
        .zip(a1[..m].chunks_exact(4))
        .zip(a2[..m].chunks_exact(4))
        .zip(a3[..m].chunks_exact(4))
    {
        for l in 0..4 {
            acc[0][l] += y0[l] * x[l];
            acc[1][l] += y1[l] * x[l];
            acc[2][l] += y2[l] * x[l];
            acc[3][l] += y3[l] * x[l];
        }
    }
    let mut s = [0.0; 4];
    for (c, a) in acc.iter().enumerate() {
        s[c] = (a[0] + a[2]) + (a[1] + a[3]);
    }
    for i in m..n {
        s[0] += a0[i] * v[i];
        s[1] += a1[i] * v[i];
        s[2] += a2[i] * v[i];
        s[3] += a3[i] * v[i];
    }
    s
}

/// Back substitution with one supernode's `w` columns (module docs).
#[inline(always)]
fn backward_block(a: &[f64], ld: usize, w: usize, v: &mut [f64]) {
    let mut j = w;
    // the columns past a multiple of four first, one at a time
    while !j.is_multiple_of(4) {
        j -= 1;
        let c = &a[j * ld..(j + 1) * ld];
        v[j] = (v[j] - dot(&c[j + 1..], &v[j + 1..])) / c[j];
    }
    while j >= 4 {
        j -= 4;
        let c0 = &a[j * ld..(j + 1) * ld];
        let c1 = &a[(j + 1) * ld..(j + 2) * ld];
        let c2 = &a[(j + 2) * ld..(j + 3) * ld];
        let c3 = &a[(j + 3) * ld..(j + 4) * ld];
        // the rows below the 4 × 4 diagonal block: four dot products in
        // one pass over v, four lanes each
        let k = j + 4;
        let s = dot4(&c0[k..], &c1[k..], &c2[k..], &c3[k..], &v[k..]);
        let x3 = (v[j + 3] - s[3]) / c3[j + 3];
        let x2 = (v[j + 2] - s[2] - c2[j + 3] * x3) / c2[j + 2];
        let x1 = (v[j + 1] - s[1] - c1[j + 2] * x2 - c1[j + 3] * x3) / c1[j + 1];
        let x0 = (v[j] - s[0] - c0[j + 1] * x1 - c0[j + 2] * x2 - c0[j + 3] * x3) / c0[j];
        v[j] = x0;
        v[j + 1] = x1;
        v[j + 2] = x2;
        v[j + 3] = x3;
    }
}
