//! Mesh collision geometry: binary and ASCII STL (stl_io) and Wavefront OBJ
//! (tobj), extension matched case-insensitively, scaled per axis by the
//! URDF `scale`, and replaced by its convex hull (parry3d-f64
//! `try_convex_hull`): the contact engine's instruments are convex.
//!
//! A non-convex mesh (a finger with a hook) is thereby filled in; a convex
//! decomposition is not done — model such a finger with several
//! `<collision>` elements.

use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::error::HandError;

/// Mesh vertex positions (m, before scale) of an STL or OBJ file.
pub fn read_mesh_points(path: &Path, link: &str) -> Result<Vec<Point3<f64>>, HandError> {
    let bad = |what: String| HandError::BadMesh {
        mesh: path.to_path_buf(),
        link: link.into(),
        what,
    };
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "stl" => {
            let mut f = std::fs::File::open(path).map_err(|e| bad(format!("cannot open: {e}")))?;
            let mesh = stl_io::read_stl(&mut f)
                .map_err(|e| bad(format!("not a readable STL (binary or ASCII): {e}")))?;
            Ok(mesh
                .vertices
                .iter()
                .map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64))
                .collect())
        }
        "obj" => {
            let (models, _materials) = tobj::load_obj(path, &tobj::LoadOptions::default())
                .map_err(|e| bad(format!("not a readable OBJ: {e}")))?;
            let mut pts = Vec::new();
            for m in &models {
                for c in m.mesh.positions.chunks_exact(3) {
                    pts.push(Point3::new(c[0] as f64, c[1] as f64, c[2] as f64));
                }
            }
            Ok(pts)
        }
        other => Err(bad(format!(
            "unsupported mesh format \".{other}\" (expected .stl or .obj, any case)"
        ))),
    }
}

/// The convex hull of a mesh file scaled by `scale`: vertices and outward
/// triangles.
#[allow(clippy::type_complexity)]
pub fn load_convex_mesh(
    path: &Path,
    scale: &Vector3<f64>,
    link: &str,
) -> Result<(Vec<Point3<f64>>, Vec<[u32; 3]>), HandError> {
    let pts = read_mesh_points(path, link)?;
    let scaled: Vec<Point3<f64>> = pts
        .iter()
        .map(|p| Point3::from(p.coords.component_mul(scale)))
        .collect();
    convex_hull(&scaled).map_err(|what| HandError::BadMesh {
        mesh: path.to_path_buf(),
        link: link.into(),
        what,
    })
}

/// Convex hull of points (parry), rejecting empty and flat point sets.
#[allow(clippy::type_complexity)]
pub fn convex_hull(pts: &[Point3<f64>]) -> Result<(Vec<Point3<f64>>, Vec<[u32; 3]>), String> {
    if pts.len() < 4 {
        return Err(format!(
            "{} vertices: a solid needs at least 4 that are not in one plane",
            pts.len()
        ));
    }
    if pts.iter().any(|p| !p.coords.iter().all(|c| c.is_finite())) {
        return Err("a vertex coordinate is not finite".into());
    }
    let pp: Vec<parry3d_f64::math::Vector> = pts
        .iter()
        .map(|p| parry3d_f64::math::Vector::new(p.x, p.y, p.z))
        .collect();
    let (hv, hf) = parry3d_f64::transformation::try_convex_hull(&pp)
        .map_err(|e| format!("convex hull failed: {e:?}"))?;
    if hv.len() < 4 || hf.len() < 4 {
        return Err("the vertices lie in one plane (no volume)".into());
    }
    Ok((hv.iter().map(|v| Point3::new(v.x, v.y, v.z)).collect(), hf))
}
