//! Planar geometry for contact: the signed area of thesis Eq. 4.3, the
//! point-in-triangle criterion of 4.2.1.1, mesh boundary loops and point
//! location in a triangle mesh (for remeshing transfer).

use crate::mesh::Mesh;
use nalgebra::Vector2;
use std::collections::HashMap;

/// Signed area of triangle P_i P_j P_k (Eq. 4.3):
/// Δ = ½ [x_i, x_j, x_k] · [y_j − y_k, y_k − y_i, y_i − y_j]ᵀ,
/// positive for a counter-clockwise loop.
pub fn signed_area(pi: &Vector2<f64>, pj: &Vector2<f64>, pk: &Vector2<f64>) -> f64 {
    0.5 * (pi.x * (pj.y - pk.y) + pj.x * (pk.y - pi.y) + pk.x * (pi.y - pj.y))
}

/// 4.2.1.1: P is on or inside the counter-clockwise triangle ABC when
/// Δ(PAB) ≥ 0, Δ(PBC) ≥ 0 and Δ(PCA) ≥ 0 (each compared with −`tol`, m²).
pub fn point_in_triangle(
    p: &Vector2<f64>,
    a: &Vector2<f64>,
    b: &Vector2<f64>,
    c: &Vector2<f64>,
    tol: f64,
) -> bool {
    signed_area(p, a, b) >= -tol && signed_area(p, b, c) >= -tol && signed_area(p, c, a) >= -tol
}

/// Barycentric coordinates of p in triangle abc.
pub fn barycentric(
    p: &Vector2<f64>,
    a: &Vector2<f64>,
    b: &Vector2<f64>,
    c: &Vector2<f64>,
) -> [f64; 3] {
    let area = signed_area(a, b, c);
    [
        signed_area(p, b, c) / area,
        signed_area(a, p, c) / area,
        signed_area(a, b, p) / area,
    ]
}

/// Boundary edges (a, b) of a triangle mesh, oriented with the interior on
/// the left (elements are counter-clockwise).
pub fn boundary_edges(mesh: &Mesh<2>) -> Vec<(usize, usize)> {
    let mut count: HashMap<(usize, usize), usize> = HashMap::new();
    for e in mesh.element_iter() {
        for k in 0..3 {
            let (a, b) = (e[k], e[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let mut out = Vec::new();
    for e in mesh.element_iter() {
        for k in 0..3 {
            let (a, b) = (e[k], e[(k + 1) % 3]);
            if count[&(a.min(b), a.max(b))] == 1 {
                out.push((a, b));
            }
        }
    }
    out
}

/// Boundary node ids (sorted).
pub fn boundary_nodes(mesh: &Mesh<2>) -> Vec<usize> {
    let mut v: Vec<usize> = boundary_edges(mesh)
        .into_iter()
        .flat_map(|(a, b)| [a, b])
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The boundary loops of a mesh as node-id cycles (counter-clockwise for
/// the outer loop). Errors if a boundary node has more than one outgoing
/// boundary edge (pinched boundary).
pub fn boundary_loops(mesh: &Mesh<2>) -> Result<Vec<Vec<usize>>, String> {
    let edges = boundary_edges(mesh);
    let mut next: HashMap<usize, usize> = HashMap::new();
    for &(a, b) in &edges {
        if next.insert(a, b).is_some() {
            return Err(format!("boundary node {a} has two outgoing boundary edges"));
        }
    }
    let mut seen: HashMap<usize, bool> = HashMap::new();
    let mut loops = Vec::new();
    let mut starts: Vec<usize> = next.keys().copied().collect();
    starts.sort_unstable();
    for s in starts {
        if seen.contains_key(&s) {
            continue;
        }
        let mut cyc = vec![s];
        seen.insert(s, true);
        let mut cur = next[&s];
        while cur != s {
            if seen.insert(cur, true).is_some() {
                return Err("inconsistent boundary".into());
            }
            cyc.push(cur);
            cur = *next.get(&cur).ok_or("open boundary")?;
        }
        loops.push(cyc);
    }
    Ok(loops)
}

/// Uniform-grid locator of the elements of a mesh in a given configuration
/// (node positions `pos`), for "which element contains point p" queries.
pub struct Locator<'a> {
    mesh: &'a Mesh<2>,
    pos: Vec<Vector2<f64>>,
    lo: Vector2<f64>,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<usize>>,
}

impl<'a> Locator<'a> {
    /// Builds the grid (about one element per cell).
    pub fn new(mesh: &'a Mesh<2>, pos: Vec<Vector2<f64>>) -> Self {
        let mut lo = Vector2::repeat(f64::INFINITY);
        let mut hi = Vector2::repeat(f64::NEG_INFINITY);
        for p in &pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let ne = mesh.n_elements().max(1);
        let size = (hi - lo).max().max(1e-300);
        let area = ((hi.x - lo.x) * (hi.y - lo.y)).max(size * size * 1e-6);
        let cell = (area / ne as f64).sqrt().max(size * 1e-6);
        let nx = (((hi.x - lo.x) / cell).ceil() as usize).clamp(1, 4096);
        let ny = (((hi.y - lo.y) / cell).ceil() as usize).clamp(1, 4096);
        let cell_x = |x: f64| (((x - lo.x) / cell).floor().max(0.0) as usize).min(nx - 1);
        let cell_y = |y: f64| (((y - lo.y) / cell).floor().max(0.0) as usize).min(ny - 1);
        let mut cells = vec![Vec::new(); nx * ny];
        for (e, ids) in mesh.element_iter().enumerate() {
            let mut a = Vector2::repeat(f64::INFINITY);
            let mut b = Vector2::repeat(f64::NEG_INFINITY);
            for &i in ids {
                a = a.inf(&pos[i]);
                b = b.sup(&pos[i]);
            }
            for j in cell_y(a.y)..=cell_y(b.y) {
                for i in cell_x(a.x)..=cell_x(b.x) {
                    cells[j * nx + i].push(e);
                }
            }
        }
        Self {
            mesh,
            pos,
            lo,
            cell,
            nx,
            ny,
            cells,
        }
    }

    /// The element containing p and p's barycentric coordinates in it. A
    /// point outside every element (up to rounding) gets the element whose
    /// smallest barycentric coordinate is largest among the nearby ones
    /// (clamped extrapolation); None only if no element is near.
    pub fn locate(&self, p: &Vector2<f64>) -> Option<(usize, [f64; 3])> {
        let fx = ((p.x - self.lo.x) / self.cell).floor();
        let fy = ((p.y - self.lo.y) / self.cell).floor();
        let mut best: Option<(usize, [f64; 3], f64)> = None;
        for ring in 0..3i64 {
            for dj in -ring..=ring {
                for di in -ring..=ring {
                    if dj.abs() != ring && di.abs() != ring {
                        continue;
                    }
                    let i = fx as i64 + di;
                    let j = fy as i64 + dj;
                    if i < 0 || j < 0 || i >= self.nx as i64 || j >= self.ny as i64 {
                        continue;
                    }
                    for &e in &self.cells[j as usize * self.nx + i as usize] {
                        let ids = self.mesh.element(e);
                        let w =
                            barycentric(p, &self.pos[ids[0]], &self.pos[ids[1]], &self.pos[ids[2]]);
                        let m = w[0].min(w[1]).min(w[2]);
                        if m >= -1e-12 {
                            return Some((e, w));
                        }
                        if best.is_none_or(|b| m > b.2) {
                            best = Some((e, w, m));
                        }
                    }
                }
            }
            if best.is_some() && ring >= 1 {
                break;
            }
        }
        best.map(|(e, w, _)| (e, w))
    }
}

/// Closest point to p on segment ab and its parameter s ∈ [0, 1].
pub fn closest_on_segment(
    p: &Vector2<f64>,
    a: &Vector2<f64>,
    b: &Vector2<f64>,
) -> (Vector2<f64>, f64) {
    let d = b - a;
    let l2 = d.norm_squared();
    let s = if l2 > 0.0 {
        ((p - a).dot(&d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + d * s, s)
}
