//! Warm-started polar rotation for the co-rotational Newton iterations.
//!
//! [`crate::fem::polar_rotation`] computes R of F = R U from scratch
//! (Higham's scaled Newton iteration on F, whose number of iterations
//! grows with the strain). Inside a Newton loop each element's F changes
//! little between iterations and steps, so the rotation of the previous
//! iterate R₀ is an excellent start. R is the rotation for which RᵀF is
//! symmetric (positive definite): with M = R₀ᵀF and R = R₀ Q(ω),
//! linearizing skew(Q(ω)ᵀ M) = 0 gives the Newton step
//!
//!   ω = 2 (tr M · I − M)⁻¹ axial(M),  axial(M) = ½ (M₂₁ − M₁₂, M₀₂ − M₂₀, M₁₀ − M₀₁),
//!
//! quadratically convergent in the rotation difference, independent of the
//! strain. Q(ω) is the Cayley rotation
//! `(I − W)⁻¹(I + W) = I + 2/(1 + |w|²) (W + W²)`, `W = [w]×`, `w = ω/2`:
//! exactly orthogonal, equal to exp([ω]×) to O(|ω|³) (so the iteration
//! stays quadratic) and free of trigonometric functions. A step of size
//! |ω| ≤ [`ACCEPT_STEP`] leaves an error of O(|ω|²) ≤ 1e-14, so it is the
//! last one: from a warm start most calls take one step. The result is
//! accepted only if RᵀF has a positive definite symmetric part (the polar
//! factor U), otherwise the from-scratch routine is used, so both give the
//! same R to 1e-13.

use crate::fem::polar_rotation;
use nalgebra::{Matrix3, SMatrix, Vector3};

/// Largest Newton step |ω| (rad) after which the iteration stops: the
/// error left is O(|ω|²).
const ACCEPT_STEP: f64 = 1e-7;

/// Polar rotation R of `f`, starting from `warm` (the previous rotation of
/// the element) when given; returns R and M = RᵀF. With `orthonormalize`
/// a warm-started R is also re-orthonormalized (one Newton–Schulz step,
/// R(3I − RᵀR)/2), which removes the round-off drift of repeated products;
/// once per time step is enough (the Cayley factors are orthogonal to
/// round-off).
#[inline]
pub(crate) fn polar_rotation_from<const D: usize>(
    f: &SMatrix<f64, D, D>,
    warm: Option<&SMatrix<f64, D, D>>,
    orthonormalize: bool,
) -> (SMatrix<f64, D, D>, SMatrix<f64, D, D>) {
    if D == 3 {
        if let Some(w) = warm {
            let f3 = Matrix3::<f64>::from_fn(|i, j| f[(i, j)]);
            let mut r = Matrix3::<f64>::from_fn(|i, j| w[(i, j)]);
            let mut m = Matrix3::zeros();
            if warm_polar(&f3, &mut r, &mut m) {
                if orthonormalize {
                    let rtr = r.tr_mul(&r);
                    r = r * 1.5 - (r * rtr) * 0.5;
                }
                return (
                    SMatrix::<f64, D, D>::from_fn(|i, j| r[(i, j)]),
                    SMatrix::<f64, D, D>::from_fn(|i, j| m[(i, j)]),
                );
            }
        }
    }
    let r = polar_rotation(f);
    (r, r.transpose() * f)
}

/// The warm-started iteration (module docs) on `r`; on success `r` is the
/// rotation and `m` = RᵀF, on failure (no convergence in 6 steps, a step
/// over 0.5 rad, a U that is not positive definite) false.
#[inline]
fn warm_polar(f: &Matrix3<f64>, r: &mut Matrix3<f64>, m: &mut Matrix3<f64>) -> bool {
    let scale2 = f.norm_squared();
    if !(scale2 > 0.0 && scale2.is_finite()) {
        return false;
    }
    *m = r.transpose() * f;
    for _ in 0..6 {
        let ax = 0.5
            * Vector3::new(
                m[(2, 1)] - m[(1, 2)],
                m[(0, 2)] - m[(2, 0)],
                m[(1, 0)] - m[(0, 1)],
            );
        if ax.norm_squared() <= 1e-30 * scale2 {
            return accept(m);
        }
        let Some(omega) = newton_step(m, &ax) else {
            return false;
        };
        let th2 = omega.norm_squared();
        if th2.is_nan() || th2 > 0.25 {
            return false;
        }
        *r *= cayley(&omega);
        *m = r.transpose() * f;
        if th2 <= ACCEPT_STEP * ACCEPT_STEP {
            return accept(m);
        }
    }
    false
}

/// ω = 2 A⁻¹ axial(M) with A = tr M · I − M (module docs), by the
/// adjugate; `None` if A is singular.
#[inline]
fn newton_step(m: &Matrix3<f64>, ax: &Vector3<f64>) -> Option<Vector3<f64>> {
    let t = m.trace();
    let a = |i: usize, j: usize| if i == j { t - m[(i, i)] } else { -m[(i, j)] };
    let c00 = a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1);
    let c01 = a(1, 2) * a(2, 0) - a(1, 0) * a(2, 2);
    let c02 = a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0);
    let det = a(0, 0) * c00 + a(0, 1) * c01 + a(0, 2) * c02;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    // adj(A) = cofactor matrixᵀ
    let c10 = a(0, 2) * a(2, 1) - a(0, 1) * a(2, 2);
    let c11 = a(0, 0) * a(2, 2) - a(0, 2) * a(2, 0);
    let c12 = a(0, 1) * a(2, 0) - a(0, 0) * a(2, 1);
    let c20 = a(0, 1) * a(1, 2) - a(0, 2) * a(1, 1);
    let c21 = a(0, 2) * a(1, 0) - a(0, 0) * a(1, 2);
    let c22 = a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0);
    let k = 2.0 / det;
    Some(Vector3::new(
        k * (c00 * ax[0] + c10 * ax[1] + c20 * ax[2]),
        k * (c01 * ax[0] + c11 * ax[1] + c21 * ax[2]),
        k * (c02 * ax[0] + c12 * ax[1] + c22 * ax[2]),
    ))
}

/// The Cayley rotation Q(ω) = I + 2/(1 + |w|²) (W + W²), W = [w]×,
/// w = ω/2; with W² = w wᵀ − |w|² I,
/// Q = (1 − c|w|²) I + c w wᵀ + c W, c = 2/(1 + |w|²).
#[inline]
fn cayley(omega: &Vector3<f64>) -> Matrix3<f64> {
    let w = 0.5 * omega;
    let w2 = w.norm_squared();
    let c = 2.0 / (1.0 + w2);
    let d = 1.0 - c * w2;
    let (x, y, z) = (c * w[0], c * w[1], c * w[2]);
    Matrix3::new(
        d + x * w[0],
        x * w[1] - z,
        x * w[2] + y,
        y * w[0] + z,
        d + y * w[1],
        y * w[2] - x,
        z * w[0] - y,
        z * w[1] + x,
        d + z * w[2],
    )
}

/// True if U = sym(M) is positive definite (leading minors).
#[inline]
fn accept(m: &Matrix3<f64>) -> bool {
    let s01 = 0.5 * (m[(0, 1)] + m[(1, 0)]);
    let s02 = 0.5 * (m[(0, 2)] + m[(2, 0)]);
    let s12 = 0.5 * (m[(1, 2)] + m[(2, 1)]);
    let (s00, s11, s22) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
    let d2 = s00 * s11 - s01 * s01;
    let d3 = s00 * (s11 * s22 - s12 * s12) - s01 * (s01 * s22 - s12 * s02)
        + s02 * (s01 * s12 - s11 * s02);
    s00 > 0.0 && d2 > 0.0 && d3 > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// From a nearby and from a distant warm start, the result equals the
    /// from-scratch polar rotation to round-off.
    #[test]
    fn warm_start_gives_the_polar_rotation() {
        let rot = |w: Vector3<f64>| nalgebra::Rotation3::new(w).into_inner();
        let u = Matrix3::new(1.12, 0.05, -0.03, 0.05, 0.93, 0.04, -0.03, 0.04, 1.05);
        for (axis, near) in [
            (
                Vector3::new(0.3, -0.2, 0.4),
                Vector3::new(1e-3, 2e-3, -1e-3),
            ),
            (Vector3::new(-1.0, 0.5, 0.2), Vector3::new(0.1, -0.05, 0.08)),
        ] {
            let r_true = rot(axis);
            let f = r_true * u;
            let scratch = polar_rotation(&f);
            let warm = r_true * rot(near);
            let (r, m) = polar_rotation_from(&f, Some(&warm), true);
            assert!((r - scratch).norm() < 1e-13, "{}", (r - scratch).norm());
            assert!((m - r.transpose() * f).norm() < 1e-14);
            assert!((r - r_true).norm() < 1e-12);
        }
    }

    /// The Cayley factor is a rotation and agrees with exp([ω]×) to O(|ω|³).
    #[test]
    fn cayley_is_a_rotation_close_to_the_exponential() {
        for w in [
            Vector3::new(0.3, -0.1, 0.2),
            Vector3::new(1e-3, 2e-3, -4e-3),
            Vector3::new(0.0, 0.0, 1e-6),
        ] {
            let q = cayley(&w);
            assert!((q.transpose() * q - Matrix3::identity()).norm() < 1e-15);
            assert!((q.determinant() - 1.0).abs() < 1e-15);
            let e = nalgebra::Rotation3::new(w).into_inner();
            let th = w.norm();
            assert!(
                (q - e).norm() <= 0.2 * th * th * th + 1e-16,
                "{}",
                (q - e).norm()
            );
        }
    }

    /// A slowly rotating and stretching F followed over 20 000 calls, each
    /// warm-started from the last result and re-orthonormalized only every
    /// third call (as in a time step of two Newton iterations): R stays
    /// orthogonal and equal to the from-scratch rotation, and a singular A
    /// or a far start falls back to it.
    #[test]
    fn a_long_warm_started_sequence_keeps_the_polar_rotation() {
        let mut r = Matrix3::identity();
        let mut worst = 0.0f64;
        for k in 0..20_000 {
            let t = k as f64 * 1e-4;
            let rot = nalgebra::Rotation3::new(Vector3::new(0.7 * t, -0.4 * t, 1.1 * t));
            let u = Matrix3::new(
                1.0 + 0.1 * t,
                0.02 * t,
                0.0,
                0.02 * t,
                1.0 - 0.05 * t,
                0.01,
                0.0,
                0.01,
                0.97,
            );
            let f = rot.into_inner() * u;
            let (next, m) = polar_rotation_from(&f, Some(&r), k % 3 == 2);
            r = next;
            worst = worst.max((r - polar_rotation(&f)).norm());
            assert!((m - r.transpose() * f).norm() < 1e-13);
        }
        assert!(worst < 1e-13, "largest difference {worst}");
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
        // a start half a turn away is not taken
        let f = Matrix3::new(1.1, 0.0, 0.0, 0.0, 0.9, 0.0, 0.0, 0.0, 1.0);
        let flipped = nalgebra::Rotation3::new(Vector3::new(0.0, 0.0, 3.0)).into_inner();
        let (r, _) = polar_rotation_from(&f, Some(&flipped), false);
        assert!((r - Matrix3::identity()).norm() < 1e-14);
    }
}
