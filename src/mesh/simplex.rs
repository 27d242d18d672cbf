//! Geometry of one linear simplex, generic over dimension.

use nalgebra::{SMatrix, SVector};

/// Signed area (2D) or volume (3D) of the simplex with vertices `x`
/// (`D + 1` of them): `det[x1 - x0, …, xD - x0] / D!`.
///
/// In 2D this is the thesis's signed area `Δ` (below Eq. 3.8), positive for
/// counter-clockwise vertices; in 3D the signed volume of Eqs. 3.32–3.33.
pub fn signed_measure<const D: usize>(x: &[SVector<f64, D>]) -> f64 {
    assert_eq!(x.len(), D + 1, "a {D}-simplex has {} vertices", D + 1);
    let mut j = SMatrix::<f64, D, D>::zeros();
    for k in 0..D {
        j.set_column(k, &(x[k + 1] - x[0]));
    }
    let fact: f64 = (1..=D).map(|i| i as f64).product();
    det(&j) / fact
}

/// Determinant of a 2×2 or 3×3 matrix (the only simplex dimensions used).
pub fn det<const D: usize>(j: &SMatrix<f64, D, D>) -> f64 {
    match D {
        1 => j[(0, 0)],
        2 => j[(0, 0)] * j[(1, 1)] - j[(0, 1)] * j[(1, 0)],
        3 => {
            j[(0, 0)] * (j[(1, 1)] * j[(2, 2)] - j[(1, 2)] * j[(2, 1)])
                - j[(0, 1)] * (j[(1, 0)] * j[(2, 2)] - j[(1, 2)] * j[(2, 0)])
                + j[(0, 2)] * (j[(1, 0)] * j[(2, 1)] - j[(1, 1)] * j[(2, 0)])
        }
        _ => panic!("simplex dimension {D} is not supported (2 or 3)"),
    }
}

/// Inverse of a 2×2 or 3×3 matrix by the adjugate; `None` when singular.
pub fn inverse<const D: usize>(j: &SMatrix<f64, D, D>) -> Option<SMatrix<f64, D, D>> {
    let d = det(j);
    if d == 0.0 || !d.is_finite() {
        return None;
    }
    let mut inv = SMatrix::<f64, D, D>::zeros();
    match D {
        1 => inv[(0, 0)] = 1.0 / d,
        2 => {
            inv[(0, 0)] = j[(1, 1)] / d;
            inv[(0, 1)] = -j[(0, 1)] / d;
            inv[(1, 0)] = -j[(1, 0)] / d;
            inv[(1, 1)] = j[(0, 0)] / d;
        }
        3 => {
            for r in 0..3 {
                for c in 0..3 {
                    // cofactor of (c, r) gives adjugate entry (r, c)
                    let (r1, r2) = ((c + 1) % 3, (c + 2) % 3);
                    let (c1, c2) = ((r + 1) % 3, (r + 2) % 3);
                    inv[(r, c)] = (j[(r1, c1)] * j[(r2, c2)] - j[(r1, c2)] * j[(r2, c1)]) / d;
                }
            }
        }
        _ => panic!("simplex dimension {D} is not supported (2 or 3)"),
    }
    Some(inv)
}

/// Gradients of the barycentric shape functions and the measure of a simplex.
#[derive(Debug, Clone, Copy)]
pub struct SimplexGeometry<const D: usize> {
    /// Signed area/volume (m² or m³).
    pub measure: f64,
    /// `grads[a]` = ∇N_a (1/m), for the `D + 1` vertices; only the first
    /// `D + 1` entries are meaningful (arrays are sized 4 to cover 3D).
    pub grads: [SVector<f64, D>; 4],
}

/// Shape-function gradients of a linear simplex (thesis Eq. 3.8 in 2D).
///
/// With `J = [x1 - x0, …, xD - x0]`, the barycentric coordinates are
/// `ξ = J⁻¹ (x − x0)`, so `∇N_{k+1}` is row `k` of `J⁻¹` and
/// `∇N_0 = −Σ_k ∇N_{k+1}`. Returns `None` for a singular simplex.
pub fn simplex_gradients<const D: usize>(x: &[SVector<f64, D>]) -> Option<SimplexGeometry<D>> {
    assert_eq!(x.len(), D + 1);
    let mut j = SMatrix::<f64, D, D>::zeros();
    for k in 0..D {
        j.set_column(k, &(x[k + 1] - x[0]));
    }
    let fact: f64 = (1..=D).map(|i| i as f64).product();
    let det = det(&j);
    let inv = inverse(&j)?;
    let mut grads = [SVector::<f64, D>::zeros(); 4];
    let mut sum = SVector::<f64, D>::zeros();
    for k in 0..D {
        let g: SVector<f64, D> = inv.row(k).transpose();
        grads[k + 1] = g;
        sum += g;
    }
    grads[0] = -sum;
    Some(SimplexGeometry {
        measure: det / fact,
        grads,
    })
}
