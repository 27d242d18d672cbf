//! The object's surface and its dents: boundary faces (3D) and edges (2D)
//! with outward normals, the best rigid fit of the deformed nodes to the
//! reference (Kabsch), and the dent depth `δ_P = −(x̃_P − X_P)·n_P` of a
//! surface node P after the rigid part of the motion is removed
//! (`x̃ = Rᵀ(x − c) + c₀`, the deformed node in the reference placement).

use crate::mesh::Mesh;
use nalgebra::{DMatrix, SVector};
use std::collections::HashMap;

/// Boundary facets (D node ids each) of a simplex mesh, oriented outwards:
/// 3D triangles counter-clockwise seen from outside, 2D edges with the
/// object on their left.
pub fn boundary_facets<const D: usize>(mesh: &Mesh<D>) -> Vec<[usize; D]> {
    let mut count: HashMap<Vec<usize>, (usize, [usize; D], usize)> = HashMap::new();
    for (e, el) in mesh.element_iter().enumerate() {
        for skip in 0..=D {
            let mut f = [0usize; D];
            let mut k = 0;
            for (i, &n) in el.iter().enumerate() {
                if i != skip {
                    f[k] = n;
                    k += 1;
                }
            }
            let mut key = f.to_vec();
            key.sort_unstable();
            let entry = count.entry(key).or_insert((0, f, el[skip]));
            entry.0 += 1;
            let _ = e;
        }
    }
    let mut out: Vec<[usize; D]> = count
        .into_values()
        .filter(|(c, _, _)| *c == 1)
        .map(|(_, mut f, opposite)| {
            let n = facet_normal(mesh, &f);
            let c = facet_centroid(mesh, &f);
            if n.dot(&(mesh.nodes[opposite] - c)) > 0.0 {
                f.swap(0, 1);
            }
            f
        })
        .collect();
    out.sort_unstable();
    out
}

fn facet_centroid<const D: usize>(mesh: &Mesh<D>, f: &[usize; D]) -> SVector<f64, D> {
    f.iter().map(|&n| mesh.nodes[n]).sum::<SVector<f64, D>>() / D as f64
}

/// Non-normalized normal of a facet (3D: (b − a) × (c − a); 2D: the edge
/// a → b turned clockwise, (dy, −dx)).
fn facet_normal<const D: usize>(mesh: &Mesh<D>, f: &[usize; D]) -> SVector<f64, D> {
    let mut n = SVector::<f64, D>::zeros();
    if D == 2 {
        let d = mesh.nodes[f[1]] - mesh.nodes[f[0]];
        n[0] = d[1];
        n[1] = -d[0];
    } else {
        let a = mesh.nodes[f[0]];
        let b = mesh.nodes[f[1]] - a;
        let c = mesh.nodes[f[2]] - a;
        n[0] = b[1] * c[2] - b[2] * c[1];
        n[1] = b[2] * c[0] - b[0] * c[2];
        n[2] = b[0] * c[1] - b[1] * c[0];
    }
    n
}

/// Outward unit normal per node (zero for interior nodes): the normalized
/// sum of the adjacent boundary facets' area-weighted normals.
pub fn node_normals<const D: usize>(mesh: &Mesh<D>, facets: &[[usize; D]]) -> Vec<SVector<f64, D>> {
    let mut n = vec![SVector::<f64, D>::zeros(); mesh.n_nodes()];
    for f in facets {
        let fnrm = facet_normal(mesh, f);
        for &i in f {
            n[i] += fnrm;
        }
    }
    for v in &mut n {
        let l = v.norm();
        if l > 0.0 {
            *v /= l;
        }
    }
    n
}

/// Kabsch: the rotation R and centroids (c₀ of `reference`, c of
/// `deformed`) that best map the reference onto the deformed nodes,
/// `x ≈ R (X − c₀) + c`, then the deformed nodes taken back:
/// `x̃ = Rᵀ (x − c) + c₀`.
pub fn remove_rigid_motion<const D: usize>(
    reference: &[SVector<f64, D>],
    deformed: &[SVector<f64, D>],
) -> Vec<SVector<f64, D>> {
    let n = reference.len().max(1) as f64;
    let c0 = reference.iter().sum::<SVector<f64, D>>() / n;
    let c = deformed.iter().sum::<SVector<f64, D>>() / n;
    let mut h = DMatrix::<f64>::zeros(D, D);
    for (x0, x) in reference.iter().zip(deformed) {
        let a = x0 - c0;
        let b = x - c;
        for i in 0..D {
            for j in 0..D {
                h[(i, j)] += a[i] * b[j];
            }
        }
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
        return deformed.to_vec();
    };
    let v = vt.transpose();
    let mut d = DMatrix::<f64>::identity(D, D);
    if (&v * u.transpose()).determinant() < 0.0 {
        d[(D - 1, D - 1)] = -1.0;
    }
    let r = &v * d * u.transpose(); // x - c ≈ R (X - c0)
    deformed
        .iter()
        .map(|x| {
            let b = x - c;
            let mut out = c0;
            for i in 0..D {
                for j in 0..D {
                    out[i] += r[(j, i)] * b[j];
                }
            }
            out
        })
        .collect()
}

/// Dent depth (m, positive inwards) of each node in `nodes` after the
/// rigid part of the motion is removed.
pub fn dents<const D: usize>(
    reference: &[SVector<f64, D>],
    deformed: &[SVector<f64, D>],
    normals: &[SVector<f64, D>],
    nodes: &[usize],
) -> Vec<f64> {
    let back = remove_rigid_motion(reference, deformed);
    nodes
        .iter()
        .map(|&i| -(back[i] - reference[i]).dot(&normals[i]))
        .collect()
}
