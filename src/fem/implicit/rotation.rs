//! Warm-started polar rotation for the co-rotational Newton iterations.
//!
//! [`crate::fem::polar_rotation`] computes R of F = R U from scratch
//! (Higham's scaled Newton iteration on F, whose number of iterations
//! grows with the strain). Inside a Newton loop each element's F changes
//! little between iterations and steps, so the rotation of the previous
//! iterate R₀ is an excellent start. R is the rotation for which RᵀF is
//! symmetric (positive definite): with M = R₀ᵀF and R = R₀ exp([ω]×),
//! linearizing skew(exp(−[ω]×) M) = 0 gives the Newton step
//!
//!   ω = 2 (tr M · I − M)⁻¹ axial(M),  axial(M) = ½ (M₂₁ − M₁₂, M₀₂ − M₂₀, M₁₀ − M₀₁),
//!
//! quadratically convergent in the rotation difference (one or two steps
//! from a warm start), independent of the strain. The result is accepted
//! only if RᵀF ends symmetric to round-off with a positive definite
//! symmetric part (the polar factor U), otherwise the from-scratch
//! routine is used, so both give the same R to round-off.

use crate::fem::polar_rotation;
use nalgebra::{Matrix3, SMatrix, Vector3};

/// Polar rotation of `f`, starting from `warm` (the previous rotation of
/// the element) when given; returns the rotation.
pub(crate) fn polar_rotation_from<const D: usize>(
    f: &SMatrix<f64, D, D>,
    warm: Option<&SMatrix<f64, D, D>>,
) -> SMatrix<f64, D, D> {
    if D != 3 {
        return polar_rotation(f);
    }
    let Some(w) = warm else {
        return polar_rotation(f);
    };
    let f3 = Matrix3::<f64>::from_fn(|i, j| f[(i, j)]);
    let mut r = Matrix3::<f64>::from_fn(|i, j| w[(i, j)]);
    let scale = f3.norm();
    if !(scale > 0.0 && scale.is_finite()) {
        return polar_rotation(f);
    }
    for _ in 0..6 {
        let m = r.transpose() * f3;
        let ax = 0.5
            * Vector3::new(
                m[(2, 1)] - m[(1, 2)],
                m[(0, 2)] - m[(2, 0)],
                m[(1, 0)] - m[(0, 1)],
            );
        if ax.norm() <= 1e-15 * scale {
            return accept(&r, &m, f);
        }
        let a = Matrix3::identity() * m.trace() - m;
        let Some(ai) = a.try_inverse() else { break };
        let omega = 2.0 * ai * ax;
        let th = omega.norm();
        if !th.is_finite() || th > 0.5 {
            break;
        }
        r *= rodrigues(&omega, th);
        if th <= 1e-9 {
            // quadratic convergence: the error left is O(θ²) ≤ 1e-18
            let m = r.transpose() * f3;
            return accept(&r, &m, f);
        }
    }
    polar_rotation(f)
}

/// exp([ω]×) with θ = |ω| (Rodrigues' formula).
fn rodrigues(omega: &Vector3<f64>, th: f64) -> Matrix3<f64> {
    let k = Matrix3::new(
        0.0, -omega[2], omega[1], omega[2], 0.0, -omega[0], -omega[1], omega[0], 0.0,
    );
    let (a, b) = if th < 1e-4 {
        let t2 = th * th;
        (
            1.0 - t2 / 6.0 + t2 * t2 / 120.0,
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
        )
    } else {
        (th.sin() / th, (1.0 - th.cos()) / (th * th))
    };
    Matrix3::identity() + k * a + k * k * b
}

/// Re-orthonormalizes `r` (one Newton–Schulz step, R(3I − RᵀR)/2, which
/// removes the round-off drift of repeated products) and accepts it if
/// U = RᵀF is positive definite, else falls back to the from-scratch
/// rotation.
fn accept<const D: usize>(
    r: &Matrix3<f64>,
    m: &Matrix3<f64>,
    f: &SMatrix<f64, D, D>,
) -> SMatrix<f64, D, D> {
    let s = 0.5 * (m + m.transpose());
    let d1 = s[(0, 0)];
    let d2 = s[(0, 0)] * s[(1, 1)] - s[(0, 1)] * s[(1, 0)];
    let d3 = s.determinant();
    if !(d1 > 0.0 && d2 > 0.0 && d3 > 0.0) {
        return polar_rotation(f);
    }
    let r = 0.5 * r * (Matrix3::identity() * 3.0 - r.transpose() * r);
    SMatrix::<f64, D, D>::from_fn(|i, j| r[(i, j)])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// From a nearby and from a distant warm start, the result equals the
    /// from-scratch polar rotation to round-off.
    #[test]
    fn warm_start_gives_the_polar_rotation() {
        let rot = |w: Vector3<f64>| rodrigues(&w, w.norm());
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
            let r = polar_rotation_from(&f, Some(&warm));
            assert!((r - scratch).norm() < 1e-13, "{}", (r - scratch).norm());
            assert!((r - r_true).norm() < 1e-12);
        }
    }
}
