//! Structured boxes split into tetrahedra.
//!
//! [`box_tets`] builds the 3D counterpart of
//! [`rectangle`](super::structured::rectangle): a `W × T × H` box of
//! `nx × ny × nz` hexahedral cells, each split into six tetrahedra (the
//! linear tetrahedra of thesis §3.1.3, Eqs. 3.29–3.38).

use super::{Mesh, MeshError};
use nalgebra::Vector3;

/// The six Kuhn (Freudenthal) tetrahedra of the unit cube, as corner codes
/// `bx + 2 by + 4 bz` (corner `(bx, by, bz)` ∈ {0, 1}³).
///
/// Tetrahedron σ (one per permutation σ of the axes) walks from corner 000
/// to corner 111 along the edges `e_σ1`, `e_σ2`, `e_σ3`:
/// `v0 = 0`, `v1 = e_σ1`, `v2 = e_σ1 + e_σ2`, `v3 = e_σ1 + e_σ2 + e_σ3`.
/// Its signed volume is `det[e_σ1, e_σ1 + e_σ2, e_σ1 + e_σ2 + e_σ3] / 6 =
/// sign(σ) / 6`, so for the odd permutations `v2` and `v3` are swapped here
/// to make all six positively oriented (thesis Eq. 3.32 sign convention).
const KUHN: [[usize; 4]; 6] = [
    // even permutations: (x, y, z), (y, z, x), (z, x, y)
    [0, 1, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    // odd permutations: (x, z, y), (y, x, z), (z, y, x), v2 <-> v3
    [0, 1, 7, 5],
    [0, 2, 7, 3],
    [0, 4, 7, 6],
];

/// Largest number of tetrahedra [`box_tets`] builds (10⁸, several GB of
/// connectivity and nodes).
pub const MAX_TETS: usize = 100_000_000;

/// A box `x ∈ [0, W]` (width), `y ∈ [0, T]` (thickness), `z ∈ [0, H]`
/// (height, z up as in ROS), origin at a corner, split into
/// `nx × ny × nz` hexahedral cells of size `W/nx × T/ny × H/nz`, each cut
/// into six tetrahedra.
///
/// **Split.** Every cell uses the same Kuhn/Freudenthal split along its main
/// diagonal (from its corner of smallest to its corner of largest
/// coordinates): one tetrahedron per ordering of the three axes, each of
/// volume `ΔxΔyΔz / 6`. Each square face of a cell is then cut along its
/// diagonal from its smallest to its largest corner, the same way from both
/// sides, so the mesh is conforming (neighbouring cells share whole
/// triangles). All tetrahedra are positively oriented (signed volume of
/// thesis Eq. 3.32 > 0).
///
/// **Node ids.** Node `(i, j, k)` (`i ∈ 0..=nx` along x, `j ∈ 0..=ny`
/// along y, `k ∈ 0..=nz` along z) is at `(W i/nx, T j/ny, H k/nz)` and has
/// id `i + (nx + 1) (j + (ny + 1) k)`: x fastest, then y, then z, so the
/// bottom layer `z = 0` holds ids `0 .. (nx+1)(ny+1)`.
///
/// **Element ids.** The six tetrahedra of cell `(i, j, k)` (`i < nx`, ...)
/// are elements `6 (i + nx (j + ny k)) + p`, `p ∈ 0..6`. All regions are 0.
///
/// **Node sets.** `bottom` (z = 0), `top` (z = H), `front` (y = 0), `back`
/// (y = T), `left` (x = 0), `right` (x = W), selected by index (not by a
/// coordinate tolerance); each set has `(na + 1)(nb + 1)` nodes for the two
/// cell counts `na`, `nb` of its face.
///
/// Sizes are in m and must be positive and finite; each division count must
/// be at least 1, and `6 nx ny nz` at most [`MAX_TETS`].
pub fn box_tets(
    width: f64,
    thickness: f64,
    height: f64,
    nx: usize,
    ny: usize,
    nz: usize,
) -> Result<Mesh<3>, MeshError> {
    for (name, v) in [
        ("width", width),
        ("thickness", thickness),
        ("height", height),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(MeshError::Invalid(format!(
                "box {name} must be positive and finite (m), got {v}"
            )));
        }
    }
    if nx == 0 || ny == 0 || nz == 0 {
        return Err(MeshError::Invalid(format!(
            "box divisions must be at least 1 x 1 x 1, got {nx} x {ny} x {nz}"
        )));
    }
    let too_big = || {
        MeshError::Invalid(format!(
            "box divisions {nx} x {ny} x {nz} give more than {MAX_TETS} tetrahedra"
        ))
    };
    let n_cells = nx
        .checked_mul(ny)
        .and_then(|v| v.checked_mul(nz))
        .filter(|&c| c <= MAX_TETS / 6)
        .ok_or_else(too_big)?;
    // n_cells <= MAX_TETS / 6 bounds nx, ny, nz, so these cannot overflow.
    let n_nodes = (nx + 1) * (ny + 1) * (nz + 1);
    let n_ids = 24 * n_cells;

    let id = |i: usize, j: usize, k: usize| i + (nx + 1) * (j + (ny + 1) * k);
    // Coordinate `l` of `n` divisions of `len`, exact at both ends.
    let coord = |len: f64, l: usize, n: usize| {
        if l == n {
            len
        } else {
            len * l as f64 / n as f64
        }
    };

    let mut nodes = Vec::with_capacity(n_nodes);
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                nodes.push(Vector3::new(
                    coord(width, i, nx),
                    coord(thickness, j, ny),
                    coord(height, k, nz),
                ));
            }
        }
    }

    let mut elements = Vec::with_capacity(n_ids);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let corner = |c: usize| id(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                for tet in &KUHN {
                    elements.extend(tet.iter().map(|&c| corner(c)));
                }
            }
        }
    }

    let mut mesh = Mesh::new(nodes, elements)?;
    let layer = |fixed: &dyn Fn(usize, usize) -> usize, na: usize, nb: usize| {
        let mut v = Vec::with_capacity((na + 1) * (nb + 1));
        for b in 0..=nb {
            for a in 0..=na {
                v.push(fixed(a, b));
            }
        }
        v
    };
    mesh.set_node_set("bottom", layer(&|i, j| id(i, j, 0), nx, ny));
    mesh.set_node_set("top", layer(&|i, j| id(i, j, nz), nx, ny));
    mesh.set_node_set("front", layer(&|i, k| id(i, 0, k), nx, nz));
    mesh.set_node_set("back", layer(&|i, k| id(i, ny, k), nx, nz));
    mesh.set_node_set("left", layer(&|j, k| id(0, j, k), ny, nz));
    mesh.set_node_set("right", layer(&|j, k| id(nx, j, k), ny, nz));
    Ok(mesh)
}
