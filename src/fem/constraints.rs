//! Linear constraints A u = b(t) on nodal displacements, enforced with
//! Lagrange multipliers (thesis Eqs. 3.27, 3.28): fixed nodes, prescribed
//! (pushed) nodes, contact nodes, layer interfaces.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// A prescribed scalar target b(t) with its first two derivatives.
#[derive(Clone)]
pub struct Trajectory(Arc<dyn Fn(f64) -> [f64; 3] + Send + Sync>);

impl std::fmt::Debug for Trajectory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [b, db, _] = (self.0)(0.0);
        write!(f, "Trajectory(b(0) = {b}, b'(0) = {db})")
    }
}

impl Trajectory {
    /// Any target function returning (b, ḃ, b̈) at time t.
    pub fn new(f: impl Fn(f64) -> [f64; 3] + Send + Sync + 'static) -> Self {
        Self(Arc::new(f))
    }

    /// b(t) = b0.
    pub fn constant(b0: f64) -> Self {
        Self::new(move |_| [b0, 0.0, 0.0])
    }

    /// b(t) = b0 + rate · (clamp(t, t0, t1) − t0): a ramp from t0 to t1,
    /// constant outside (ḃ = rate on (t0, t1), b̈ = 0 except at the kinks).
    pub fn ramp_hold(b0: f64, rate: f64, t0: f64, t1: f64) -> Self {
        Self::new(move |t| {
            let tc = t.clamp(t0, t1);
            let db = if t > t0 && t < t1 { rate } else { 0.0 };
            [b0 + rate * (tc - t0), db, 0.0]
        })
    }

    #[inline]
    pub fn eval(&self, t: f64) -> [f64; 3] {
        (self.0)(t)
    }
}

/// One constraint row Σ_k coef_k u_{dof_k} = b(t).
#[derive(Debug, Clone)]
pub struct ConstraintRow {
    pub terms: Vec<(usize, f64)>,
    pub target: Trajectory,
    /// Index into [`ConstraintSet::groups`] for reaction reporting.
    pub group: usize,
}

static NEXT_PATTERN: AtomicU64 = AtomicU64::new(1);

/// A set of constraint rows, grouped (e.g. "bottom", "pusher") for reporting
/// reaction forces. `pattern_id` changes whenever rows are added or removed,
/// so solvers can cache factorizations per pattern.
#[derive(Debug, Clone)]
pub struct ConstraintSet {
    pub rows: Vec<ConstraintRow>,
    pub groups: Vec<String>,
    pattern_id: u64,
}

impl Default for ConstraintSet {
    fn default() -> Self {
        Self::new()
    }
}

impl ConstraintSet {
    pub fn new() -> Self {
        Self {
            rows: Vec::new(),
            groups: Vec::new(),
            pattern_id: NEXT_PATTERN.fetch_add(1, Ordering::Relaxed),
        }
    }

    /// Identifier of the current sparsity pattern (rows and coefficients).
    pub fn pattern_id(&self) -> u64 {
        self.pattern_id
    }

    fn touch(&mut self) {
        self.pattern_id = NEXT_PATTERN.fetch_add(1, Ordering::Relaxed);
    }

    /// Index of group `name`, created if new.
    pub fn group(&mut self, name: &str) -> usize {
        if let Some(i) = self.groups.iter().position(|g| g == name) {
            return i;
        }
        self.groups.push(name.to_string());
        self.groups.len() - 1
    }

    /// Adds a row.
    pub fn push(&mut self, terms: Vec<(usize, f64)>, target: Trajectory, group: usize) {
        self.rows.push(ConstraintRow {
            terms,
            target,
            group,
        });
        self.touch();
    }

    /// Fixes `dof` to the trajectory.
    pub fn prescribe(&mut self, dof: usize, target: Trajectory, group: usize) {
        self.push(vec![(dof, 1.0)], target, group);
    }

    /// Replaces the target of row `row` (the sparsity pattern, and with it
    /// `pattern_id`, is unchanged: cached factorizations stay valid).
    pub fn set_target(&mut self, row: usize, target: Trajectory) {
        self.rows[row].target = target;
    }

    /// Removes every row of a group.
    pub fn remove_group(&mut self, group: usize) {
        self.rows.retain(|r| r.group != group);
        self.touch();
    }

    /// Removes the rows for which `f` is true.
    pub fn retain(&mut self, f: impl FnMut(&ConstraintRow) -> bool) {
        self.rows.retain(f);
        self.touch();
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Constraint residual A u − b(t) per row.
    pub fn residual(&self, u: &[f64], t: f64) -> Vec<f64> {
        self.rows
            .iter()
            .map(|r| r.terms.iter().map(|&(d, c)| c * u[d]).sum::<f64>() - r.target.eval(t)[0])
            .collect()
    }

    /// Total force (N) that each group's constraints apply to the object,
    /// per component: Σ_rows ℓ_r Σ_k coef_k e_{comp(dof_k)}.
    pub fn group_forces(&self, dim: usize, multipliers: &[f64]) -> Vec<Vec<f64>> {
        let mut out = vec![vec![0.0; dim]; self.groups.len()];
        for (r, &l) in self.rows.iter().zip(multipliers) {
            for &(d, c) in &r.terms {
                out[r.group][d % dim] += l * c;
            }
        }
        out
    }
}
