//! Spatial geometry for 3D contact: the signed volume (3D counterpart of
//! thesis Eq. 4.3), the point-in-tetrahedron criterion of 4.2.1.1 in 3D and
//! the closest point on a triangle.

use crate::mesh::signed_measure;
use nalgebra::Vector3;

/// Signed volume of tetrahedron ABCD,
/// V = (1/6) det[B − A, C − A, D − A] (Eq. 4.3 with one dimension more;
/// positive when D lies on the side of ABC towards which (B−A)×(C−A) points).
pub fn signed_volume(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
    d: &Vector3<f64>,
) -> f64 {
    signed_measure::<3>(&[*a, *b, *c, *d])
}

/// 4.2.1.1 in 3D: P is on or inside tetrahedron ABCD when the four signed
/// volumes obtained by replacing one vertex by P,
/// V(PBCD), V(APCD), V(ABPD), V(ABCP),
/// all have the sign of V(ABCD) (each compared with −`tol` after
/// multiplication by sign V(ABCD), m³). A degenerate tetrahedron
/// (V(ABCD) = 0) contains nothing.
pub fn point_in_tetrahedron(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
    d: &Vector3<f64>,
    tol: f64,
) -> bool {
    let v = signed_volume(a, b, c, d);
    if v == 0.0 {
        return false;
    }
    let s = v.signum();
    s * signed_volume(p, b, c, d) >= -tol
        && s * signed_volume(a, p, c, d) >= -tol
        && s * signed_volume(a, b, p, d) >= -tol
        && s * signed_volume(a, b, c, p) >= -tol
}

/// Closest point to p on triangle abc (Ericson, *Real-Time Collision
/// Detection*, 5.1.5: Voronoi regions of vertices, edges, face).
pub fn closest_on_triangle(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
) -> Vector3<f64> {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}
