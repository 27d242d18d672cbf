//! Push–hold–release trials (thesis 5.1, 6.1–6.2): configuration, the
//! protocol driver, and output files.

pub mod config;
pub mod output;
pub mod protocol;
pub mod study;

pub use config::{load_trial, ResolvedTrial, TrialConfig, TrialError};
pub use protocol::{run_protocol, ProtocolResult, ProtocolSpec, PushMode};
pub mod plots;

/// Meshes a polygon object with constrained Delaunay refinement
/// ([`crate::mesh::polygon`]); default maximum triangle area = area / 64,
/// minimum angle 25°.
pub(crate) fn polygon_mesh(trial: &ResolvedTrial) -> Result<crate::mesh::Mesh<2>, String> {
    use crate::mesh::polygon::{mesh_polygon, Outline, PolygonMeshOptions};
    let o = &trial.config.object;
    let pts = o.outline.as_deref().unwrap_or(&[]);
    let outline = Outline::from_points(pts).map_err(|e| format!("object.outline: {e}"))?;
    let mut opts = PolygonMeshOptions {
        max_area: Some(o.max_area.unwrap_or(outline.area() / 64.0)),
        ..PolygonMeshOptions::default()
    };
    if let Some(a) = o.min_angle {
        opts.min_angle_deg = a;
    }
    opts.validate()
        .map_err(|e| format!("object.max_area/min_angle: {e}"))?;
    mesh_polygon(&outline, &opts).map_err(|e| e.to_string())
}

/// Reads the mesh of a `shape = "mesh"` object: rheograsp's `mesh.json`
/// format or a Gmsh MSH 4.1 file.
pub(crate) fn file_mesh(trial: &ResolvedTrial) -> Result<crate::mesh::Mesh<2>, String> {
    let rel = trial.config.object.mesh_file.clone().unwrap_or_default();
    load_mesh_file(&trial.base.join(&rel))
}

/// Reads a 2D mesh file: rheograsp's `mesh.json` (`nodes`, `elements`,
/// optional `bottom`/`top`/`top_all`; bottom/top default to the nodes at the
/// lowest/highest y) or a Gmsh MSH 4.1 file (`.msh`; physical groups named
/// `bottom`/`top` if present, else the same lowest/highest-y fallback).
pub fn load_mesh_file(path: &std::path::Path) -> Result<crate::mesh::Mesh<2>, String> {
    let path = path.to_path_buf();
    let name = path.display().to_string();
    if path.extension().is_some_and(|e| e == "msh") {
        let (mut mesh, _) = crate::mesh::gmsh::load_msh2(&path).map_err(|e| e.to_string())?;
        // no physical groups "bottom"/"top": the nodes at the lowest/highest y
        let (lo, hi) = mesh.bounding_box();
        let tol = 1e-9 * (hi - lo).norm();
        if mesh.node_set("bottom").is_empty() {
            let b = mesh.nodes_where(1, lo[1], tol);
            mesh.set_node_set("bottom", b);
        }
        if mesh.node_set("top").is_empty() {
            let t = mesh.nodes_where(1, hi[1], tol);
            mesh.set_node_set("top", t);
        }
        return Ok(mesh);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{name}: cannot read: {e}"))?;
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct MeshJson {
        nodes: Vec<[f64; 2]>,
        elements: Vec<[usize; 3]>,
        #[serde(default)]
        bottom: Option<Vec<usize>>,
        #[serde(default)]
        top: Option<Vec<usize>>,
        #[serde(default)]
        top_all: Option<Vec<usize>>,
    }
    let m: MeshJson = serde_json::from_str(&text).map_err(|e| format!("{name}: {e}"))?;
    let nodes = m
        .nodes
        .iter()
        .map(|p| nalgebra::Vector2::new(p[0], p[1]))
        .collect();
    let elements = m.elements.iter().flatten().copied().collect();
    let mut mesh = crate::mesh::Mesh::new(nodes, elements).map_err(|e| format!("{name}: {e}"))?;
    let (lo, hi) = mesh.bounding_box();
    let tol = 1e-9 * (hi - lo).norm();
    let bottom = m.bottom.unwrap_or_else(|| mesh.nodes_where(1, lo[1], tol));
    let top = m
        .top_all
        .or(m.top)
        .unwrap_or_else(|| mesh.nodes_where(1, hi[1], tol));
    mesh.set_node_set("bottom", bottom);
    mesh.set_node_set("top", top);
    mesh.validate().map_err(|e| format!("{name}: {e}"))?;
    Ok(mesh)
}
