//! Voigt notation, generic over dimension, with engineering shear strains.
//!
//! 2D: (xx, yy, xy); 3D: (xx, yy, zz, yz, zx, xy) as in thesis Eq. 3.29.

use nalgebra::SMatrix;

/// Number of Voigt components: 3 in 2D, 6 in 3D.
pub const fn voigt_len(dim: usize) -> usize {
    dim * (dim + 1) / 2
}

/// Index pairs of the Voigt components.
#[inline]
pub fn voigt_pairs(dim: usize) -> &'static [(usize, usize)] {
    match dim {
        2 => &[(0, 0), (1, 1), (0, 1)],
        3 => &[(0, 0), (1, 1), (2, 2), (1, 2), (2, 0), (0, 1)],
        _ => panic!("dimension {dim} is not supported (2 or 3)"),
    }
}

/// Strain Voigt vector (engineering shear 2ε_ij) of a symmetric or
/// non-symmetric tensor `e` (its symmetric part is used).
#[inline]
pub fn strain_to_voigt<const D: usize>(e: &SMatrix<f64, D, D>, out: &mut [f64]) {
    for (k, &(i, j)) in voigt_pairs(D).iter().enumerate() {
        out[k] = if i == j {
            e[(i, i)]
        } else {
            e[(i, j)] + e[(j, i)]
        };
    }
}

/// Symmetric stress tensor from a stress Voigt vector.
#[inline]
pub fn stress_from_voigt<const D: usize>(s: &[f64]) -> SMatrix<f64, D, D> {
    let mut t = SMatrix::<f64, D, D>::zeros();
    for (k, &(i, j)) in voigt_pairs(D).iter().enumerate() {
        t[(i, j)] = s[k];
        t[(j, i)] = s[k];
    }
    t
}
