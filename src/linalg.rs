//! Sparse linear algebra: triplet assembly, CSR mat-vec, and a sparse LU
//! factorization (faer) for the KKT systems of the constrained dynamics.

use faer::prelude::*;
use faer::sparse::{SparseColMat, Triplet};

/// Errors from sparse factorization.
#[derive(Debug, thiserror::Error)]
pub enum LinalgError {
    #[error("sparse matrix assembly failed: {0}")]
    Assembly(String),
    #[error("sparse LU factorization failed (singular system?): {0}")]
    Factorization(String),
}

/// A sparse matrix under assembly: duplicate entries are summed.
#[derive(Debug, Clone, Default)]
pub struct Triplets {
    pub n_rows: usize,
    pub n_cols: usize,
    pub entries: Vec<(usize, usize, f64)>,
}

impl Triplets {
    pub fn new(n_rows: usize, n_cols: usize) -> Self {
        Self {
            n_rows,
            n_cols,
            entries: Vec::new(),
        }
    }

    #[inline]
    pub fn push(&mut self, r: usize, c: usize, v: f64) {
        debug_assert!(r < self.n_rows && c < self.n_cols);
        self.entries.push((r, c, v));
    }

    /// Compressed-row form with duplicates summed and columns sorted.
    pub fn to_csr(&self) -> Csr {
        let mut counts = vec![0usize; self.n_rows + 1];
        for &(r, _, _) in &self.entries {
            counts[r + 1] += 1;
        }
        for i in 0..self.n_rows {
            counts[i + 1] += counts[i];
        }
        let mut cols = vec![0usize; self.entries.len()];
        let mut vals = vec![0.0; self.entries.len()];
        let mut next = counts.clone();
        for &(r, c, v) in &self.entries {
            cols[next[r]] = c;
            vals[next[r]] = v;
            next[r] += 1;
        }
        // sort each row and merge duplicates
        let mut row_ptr = vec![0usize; self.n_rows + 1];
        let mut out_cols = Vec::with_capacity(cols.len());
        let mut out_vals = Vec::with_capacity(vals.len());
        let mut buf: Vec<(usize, f64)> = Vec::new();
        for r in 0..self.n_rows {
            buf.clear();
            buf.extend((counts[r]..counts[r + 1]).map(|k| (cols[k], vals[k])));
            buf.sort_unstable_by_key(|&(c, _)| c);
            let mut last: Option<usize> = None;
            for &(c, v) in &buf {
                if last == Some(c) {
                    *out_vals.last_mut().unwrap() += v;
                } else {
                    out_cols.push(c);
                    out_vals.push(v);
                    last = Some(c);
                }
            }
            row_ptr[r + 1] = out_cols.len();
        }
        Csr {
            n_rows: self.n_rows,
            n_cols: self.n_cols,
            row_ptr,
            cols: out_cols,
            vals: out_vals,
        }
    }
}

/// Compressed sparse row matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Csr {
    pub n_rows: usize,
    pub n_cols: usize,
    pub row_ptr: Vec<usize>,
    pub cols: Vec<usize>,
    pub vals: Vec<f64>,
}

impl Csr {
    /// `y = A x`.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        for r in 0..self.n_rows {
            let mut s = 0.0;
            for k in self.row_ptr[r]..self.row_ptr[r + 1] {
                s += self.vals[k] * x[self.cols[k]];
            }
            y[r] = s;
        }
    }

    /// `y += alpha A x`.
    pub fn mul_vec_add(&self, alpha: f64, x: &[f64], y: &mut [f64]) {
        for r in 0..self.n_rows {
            let mut s = 0.0;
            for k in self.row_ptr[r]..self.row_ptr[r + 1] {
                s += self.vals[k] * x[self.cols[k]];
            }
            y[r] += alpha * s;
        }
    }

    /// Entry `(r, c)` (0 if not stored).
    pub fn get(&self, r: usize, c: usize) -> f64 {
        (self.row_ptr[r]..self.row_ptr[r + 1])
            .find(|&k| self.cols[k] == c)
            .map(|k| self.vals[k])
            .unwrap_or(0.0)
    }

    /// Appends `scale · self` (offset by `(r0, c0)`) to a triplet list.
    pub fn push_into(&self, t: &mut Triplets, r0: usize, c0: usize, scale: f64) {
        for r in 0..self.n_rows {
            for k in self.row_ptr[r]..self.row_ptr[r + 1] {
                t.push(r0 + r, c0 + self.cols[k], scale * self.vals[k]);
            }
        }
    }
}

/// A factorized sparse square matrix (LU with partial pivoting).
pub struct SparseLu {
    n: usize,
    lu: faer::sparse::linalg::solvers::Lu<usize, f64>,
}

impl std::fmt::Debug for SparseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SparseLu({}x{})", self.n, self.n)
    }
}

impl SparseLu {
    /// Factorizes the square matrix given by `t`.
    pub fn factor(t: &Triplets) -> Result<Self, LinalgError> {
        assert_eq!(t.n_rows, t.n_cols, "LU needs a square matrix");
        let trip: Vec<Triplet<usize, usize, f64>> = t
            .entries
            .iter()
            .map(|&(r, c, v)| Triplet::new(r, c, v))
            .collect();
        let mat = SparseColMat::<usize, f64>::try_new_from_triplets(t.n_rows, t.n_cols, &trip)
            .map_err(|e| LinalgError::Assembly(format!("{e:?}")))?;
        let lu = mat
            .sp_lu()
            .map_err(|e| LinalgError::Factorization(format!("{e:?}")))?;
        Ok(Self { n: t.n_rows, lu })
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// Solves `A x = b` in place (`b` becomes `x`).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        assert_eq!(b.len(), self.n);
        let col = faer::ColMut::from_slice_mut(b);
        self.lu.solve_in_place(col.as_mat_mut());
    }
}
