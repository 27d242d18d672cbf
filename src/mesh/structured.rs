//! Structured meshes: rectangles split into triangles.

use super::{Mesh, MeshError};
use nalgebra::Vector2;

/// How each rectangular cell is split into two triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DiagonalPattern {
    /// Every cell split along the diagonal from its bottom-left to top-right corner.
    Right,
    /// Every cell split along the diagonal from its bottom-right to top-left corner.
    Left,
    /// Left half as `Right`, right half mirrored (as `Left`): the mesh is
    /// symmetric about the vertical centre line (default).
    #[default]
    Symmetric,
}

/// A `W × H` rectangle with origin at its bottom-left corner, y up, divided
/// into `nx × ny` cells, each split into two triangles.
///
/// Node `(i, j)` (column `i` of `0..=nx`, row `j` of `0..=ny`) has id
/// `j (nx + 1) + i`. Node sets: `bottom` (y = 0), `top` (y = H), `left`,
/// `right`.
pub fn rectangle(
    width: f64,
    height: f64,
    nx: usize,
    ny: usize,
    pattern: DiagonalPattern,
) -> Result<Mesh<2>, MeshError> {
    if !(width > 0.0 && height > 0.0 && width.is_finite() && height.is_finite()) {
        return Err(MeshError::Invalid(format!(
            "rectangle size must be positive and finite, got {width} x {height} m"
        )));
    }
    if nx == 0 || ny == 0 {
        return Err(MeshError::Invalid(format!(
            "rectangle divisions must be at least 1 x 1, got {nx} x {ny}"
        )));
    }
    let id = |i: usize, j: usize| j * (nx + 1) + i;
    let mut nodes = Vec::with_capacity((nx + 1) * (ny + 1));
    for j in 0..=ny {
        for i in 0..=nx {
            nodes.push(Vector2::new(
                width * i as f64 / nx as f64,
                height * j as f64 / ny as f64,
            ));
        }
    }
    let mut elements = Vec::with_capacity(6 * nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            let right = match pattern {
                DiagonalPattern::Right => true,
                DiagonalPattern::Left => false,
                DiagonalPattern::Symmetric => 2 * i < nx,
            };
            if right {
                elements.extend_from_slice(&[a, b, c, a, c, d]);
            } else {
                elements.extend_from_slice(&[a, b, d, b, c, d]);
            }
        }
    }
    let mut mesh = Mesh::new(nodes, elements)?;
    mesh.set_node_set("bottom", (0..=nx).map(|i| id(i, 0)).collect());
    mesh.set_node_set("top", (0..=nx).map(|i| id(i, ny)).collect());
    mesh.set_node_set("left", (0..=ny).map(|j| id(0, j)).collect());
    mesh.set_node_set("right", (0..=ny).map(|j| id(nx, j)).collect());
    Ok(mesh)
}
