//! Narrow-area contact remeshing (thesis 4.2.2.1) and state transfer.
//!
//! Two modes ([`RemeshMode`]):
//!
//! * **Local** (default): each new boundary point p on boundary edge (a, b)
//!   of triangle (a, b, c) splits it into (a, p, c) and (p, b, c), with
//!   u_p = (1 − s) u_a + s u_b (same for v) and both halves inheriting the
//!   branch stresses. The displacement field and the stresses are unchanged
//!   as functions, so the state — forces and shape — is conserved exactly.
//! * **Global**: the whole object is meshed again (our MESH2D), below.
//!
//! In Global mode the object is remeshed in its reference configuration: the outer boundary
//! loop of the current mesh (all its boundary nodes, so every boundary node
//! survives) with the requested points inserted on their nearest boundary
//! edges, meshed again by constrained Delaunay refinement
//! ([`crate::mesh::polygon::mesh_polygon`], our MESH2D). The state moves to
//! the new mesh by
//!
//! * u, v at each new node X' by linear FE interpolation in the old element
//!   containing X' (reference configuration): u(X') = Σ_a N_a(X') u_a, which
//!   reproduces every linear field exactly and keeps old boundary nodes'
//!   values unchanged;
//! * branch stresses σ_i (and the region/material) of each new element from
//!   the old element containing its centroid (the stresses are piecewise
//!   constant, so a uniform stress field is transferred exactly).

use super::geometry::{boundary_loops, closest_on_segment, Locator};
use crate::fem::{FeModel, ModelError, State};
use crate::mesh::polygon::{mesh_polygon, Outline, PolygonMeshOptions};
use crate::mesh::MeshError;
use nalgebra::Vector2;

/// Remeshing mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RemeshMode {
    /// Split the boundary triangles at the new points (default; exact
    /// state conservation).
    #[default]
    Local,
    /// Mesh the whole outline again and interpolate the state.
    Global,
}

/// Options of the remesher.
#[derive(Debug, Clone, PartialEq)]
pub struct RemeshOptions {
    /// "local" (default) or "global".
    pub mode: RemeshMode,
    /// Largest triangle area (m²), > 0; None = the old mesh's mean element
    /// area. Default None.
    pub max_area: Option<f64>,
    /// Smallest angle (degrees), (0, 33]. Default 25.
    pub min_angle_deg: f64,
    /// A point closer than this fraction of the local edge length to an
    /// existing boundary vertex snaps to it, (0, 0.5). Default 0.05.
    pub snap: f64,
}

impl Default for RemeshOptions {
    fn default() -> Self {
        Self {
            mode: RemeshMode::Local,
            max_area: None,
            min_angle_deg: 25.0,
            snap: 0.05,
        }
    }
}

impl RemeshOptions {
    pub fn validate(&self) -> Result<(), RemeshError> {
        if let Some(a) = self.max_area {
            if !(a > 0.0 && a.is_finite()) {
                return Err(RemeshError::Option(format!(
                    "max_area must be > 0 m^2, got {a}"
                )));
            }
        }
        if !(self.min_angle_deg > 0.0 && self.min_angle_deg <= 33.0) {
            return Err(RemeshError::Option(format!(
                "min_angle_deg must be in (0, 33], got {}",
                self.min_angle_deg
            )));
        }
        if !(self.snap > 0.0 && self.snap < 0.5) {
            return Err(RemeshError::Option(format!(
                "snap must be in (0, 0.5), got {}",
                self.snap
            )));
        }
        Ok(())
    }
}

/// Errors of remeshing.
#[derive(Debug, thiserror::Error)]
pub enum RemeshError {
    #[error("remesh option: {0}")]
    Option(String),
    #[error("remesh: boundary: {0}")]
    Boundary(String),
    #[error("remesh: meshing: {0}")]
    Mesh(#[from] MeshError),
    #[error("remesh: model: {0}")]
    Model(#[from] ModelError),
    #[error("remesh: new node at ({0}, {1}) lies in no old element")]
    Outside(f64, f64),
}

/// Result of [`remesh_with_points`].
#[derive(Debug, Clone)]
pub struct Remeshed {
    pub model: FeModel<2>,
    pub state: State,
    /// New id of every old node that survives (the old boundary nodes).
    pub old_to_new: Vec<Option<usize>>,
    /// New node id of each requested point (after snapping).
    pub inserted: Vec<usize>,
}

/// Remeshes `model` with the reference points `points` (m) inserted on the
/// boundary and transfers `state` (module docs).
pub fn remesh_with_points(
    model: &FeModel<2>,
    state: &State,
    points: &[Vector2<f64>],
    opts: &RemeshOptions,
) -> Result<Remeshed, RemeshError> {
    opts.validate()?;
    if opts.mode == RemeshMode::Local {
        return split_boundary(model, state, points, opts);
    }
    let mesh = &model.mesh;
    let loops = boundary_loops(mesh).map_err(RemeshError::Boundary)?;
    let signed = |l: &Vec<usize>| -> f64 {
        let n = l.len();
        (0..n)
            .map(|i| {
                let a = mesh.nodes[l[i]];
                let b = mesh.nodes[l[(i + 1) % n]];
                a.x * b.y - b.x * a.y
            })
            .sum::<f64>()
            * 0.5
    };
    let outer = loops
        .iter()
        .max_by(|a, b| signed(a).total_cmp(&signed(b)))
        .ok_or_else(|| RemeshError::Boundary("no boundary".into()))?;
    if loops.len() > 1 {
        return Err(RemeshError::Boundary(format!(
            "{} boundary loops (holes or disconnected parts) are not supported",
            loops.len()
        )));
    }
    let n = outer.len();
    // per edge: inserted (parameter, point index)
    let mut on_edge: Vec<Vec<(f64, usize)>> = vec![Vec::new(); n];
    let mut snapped: Vec<Option<usize>> = vec![None; points.len()];
    for (pi, p) in points.iter().enumerate() {
        let mut best = (f64::INFINITY, 0usize, 0.0);
        for k in 0..n {
            let a = mesh.nodes[outer[k]];
            let b = mesh.nodes[outer[(k + 1) % n]];
            let (q, s) = closest_on_segment(p, &a, &b);
            let d = (q - p).norm();
            if d < best.0 {
                best = (d, k, s);
            }
        }
        let (_, k, s) = best;
        if s < opts.snap {
            snapped[pi] = Some(k);
        } else if s > 1.0 - opts.snap {
            snapped[pi] = Some((k + 1) % n);
        } else {
            on_edge[k].push((s, pi));
        }
    }
    let mut outline = Vec::new();
    let mut old_pos_in_outline = vec![0usize; n];
    let mut point_slot = vec![usize::MAX; points.len()];
    for k in 0..n {
        old_pos_in_outline[k] = outline.len();
        let a = mesh.nodes[outer[k]];
        let b = mesh.nodes[outer[(k + 1) % n]];
        outline.push(a);
        let mut e = std::mem::take(&mut on_edge[k]);
        e.sort_by(|x, y| x.0.total_cmp(&y.0));
        e.dedup_by(|x, y| (x.0 - y.0).abs() < opts.snap);
        for (s, pi) in e {
            point_slot[pi] = outline.len();
            outline.push(a + (b - a) * s);
        }
    }
    for (pi, sn) in snapped.iter().enumerate() {
        if let Some(k) = sn {
            point_slot[pi] = old_pos_in_outline[*k];
        }
    }
    // points deduplicated onto the same edge slot
    for pi in 0..points.len() {
        if point_slot[pi] == usize::MAX {
            // merged by dedup: take the nearest outline point
            let (i, _) = outline
                .iter()
                .enumerate()
                .map(|(i, q)| (i, (q - points[pi]).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, 0.0));
            point_slot[pi] = i;
        }
    }
    let mean_area = mesh.measure() / mesh.n_elements() as f64;
    let popts = PolygonMeshOptions {
        max_area: Some(opts.max_area.unwrap_or(mean_area * 1.5)),
        min_angle_deg: opts.min_angle_deg,
        max_edge: None,
        max_nodes: 1_000_000,
    };
    let out = Outline::new(outline.clone())?;
    if out.points[0] != outline[0] || out.points.get(1) != outline.get(1) {
        return Err(RemeshError::Boundary("boundary loop is clockwise".into()));
    }
    let mut new_mesh = mesh_polygon(&out, &popts)?;

    // transfer
    let loc = Locator::new(mesh, mesh.nodes.clone());
    let nn = new_mesh.n_nodes();
    let mut u = vec![0.0; nn * 2];
    let mut v = vec![0.0; nn * 2];
    for (i, x) in new_mesh.nodes.iter().enumerate() {
        let (e, w) = loc.locate(x).ok_or(RemeshError::Outside(x.x, x.y))?;
        let ids = mesh.element(e);
        for k in 0..2 {
            u[i * 2 + k] = (0..3).map(|a| w[a] * state.u[ids[a] * 2 + k]).sum();
            v[i * 2 + k] = (0..3).map(|a| w[a] * state.v[ids[a] * 2 + k]).sum();
        }
    }
    // old boundary nodes keep their exact values
    let mut old_to_new = vec![None; mesh.n_nodes()];
    for k in 0..n {
        let o = outer[k];
        let ni = old_pos_in_outline[k];
        old_to_new[o] = Some(ni);
        for c in 0..2 {
            u[ni * 2 + c] = state.u[o * 2 + c];
            v[ni * 2 + c] = state.v[o * 2 + c];
        }
    }
    let nv = FeModel::<2>::NV;
    let ne = new_mesh.n_elements();
    let mut branch = vec![0.0; ne * 2 * nv];
    let mut regions = vec![0usize; ne];
    for e in 0..ne {
        let ids = new_mesh.element(e);
        let c = (new_mesh.nodes[ids[0]] + new_mesh.nodes[ids[1]] + new_mesh.nodes[ids[2]]) / 3.0;
        let (oe, _) = loc.locate(&c).ok_or(RemeshError::Outside(c.x, c.y))?;
        regions[e] = mesh.regions[oe];
        branch[e * 2 * nv..(e + 1) * 2 * nv]
            .copy_from_slice(&state.branch[oe * 2 * nv..(oe + 1) * 2 * nv]);
    }
    new_mesh.regions = regions;
    for (name, ids) in &mesh.node_sets {
        if name == "boundary" || name == "bottom" || name == "top" {
            continue;
        }
        let mapped: Vec<usize> = ids.iter().filter_map(|&i| old_to_new[i]).collect();
        new_mesh.set_node_set(name, mapped);
    }
    let model2 = FeModel::new(
        new_mesh,
        model.materials.clone(),
        model.densities.clone(),
        model.options,
    )?;
    let state2 = State {
        t: state.t,
        u,
        v,
        branch,
        kappa: state.kappa,
    };
    let inserted = point_slot;
    Ok(Remeshed {
        model: model2,
        state: state2,
        old_to_new,
        inserted,
    })
}

/// Local mode: boundary edge splits (module docs).
fn split_boundary(
    model: &FeModel<2>,
    state: &State,
    points: &[Vector2<f64>],
    opts: &RemeshOptions,
) -> Result<Remeshed, RemeshError> {
    let mut mesh = model.mesh.clone();
    let mut st = state.clone();
    let nv = FeModel::<2>::NV;
    let mut inserted = Vec::with_capacity(points.len());
    for p in points {
        let edges = super::geometry::boundary_edges(&mesh);
        let mut best = (f64::INFINITY, 0usize, 0.0);
        for (k, &(a, b)) in edges.iter().enumerate() {
            let (q, s) = closest_on_segment(p, &mesh.nodes[a], &mesh.nodes[b]);
            let d = (q - p).norm();
            if d < best.0 {
                best = (d, k, s);
            }
        }
        let (_, k, s) = best;
        let (a, b) = *edges
            .get(k)
            .ok_or_else(|| RemeshError::Boundary("no boundary edge".into()))?;
        if s < opts.snap {
            inserted.push(a);
            continue;
        }
        if s > 1.0 - opts.snap {
            inserted.push(b);
            continue;
        }
        let e = (0..mesh.n_elements())
            .find(|&e| {
                let ids = mesh.element(e);
                (0..3).any(|i| ids[i] == a && ids[(i + 1) % 3] == b)
            })
            .ok_or_else(|| RemeshError::Boundary(format!("no element on edge {a}-{b}")))?;
        let ids = mesh.element(e).to_vec();
        let i = (0..3).find(|&i| ids[i] == a).unwrap_or(0);
        let c = ids[(i + 2) % 3];
        let pid = mesh.nodes.len();
        mesh.nodes
            .push(mesh.nodes[a] * (1.0 - s) + mesh.nodes[b] * s);
        for k in 0..2 {
            let ua = st.u[a * 2 + k] * (1.0 - s) + st.u[b * 2 + k] * s;
            let va = st.v[a * 2 + k] * (1.0 - s) + st.v[b * 2 + k] * s;
            st.u.push(0.0);
            st.v.push(0.0);
            st.u[pid * 2 + k] = ua;
            st.v[pid * 2 + k] = va;
        }
        mesh.elements[e * 3..e * 3 + 3].copy_from_slice(&[a, pid, c]);
        mesh.elements.extend_from_slice(&[pid, b, c]);
        let r = mesh.regions[e];
        mesh.regions.push(r);
        let br: Vec<f64> = st.branch[e * 2 * nv..(e + 1) * 2 * nv].to_vec();
        st.branch.extend_from_slice(&br);
        let names: Vec<String> = mesh
            .node_sets
            .iter()
            .filter(|(_, ids)| ids.binary_search(&a).is_ok() && ids.binary_search(&b).is_ok())
            .map(|(n, _)| n.clone())
            .collect();
        for n in names {
            let mut ids = mesh.node_set(&n).to_vec();
            ids.push(pid);
            mesh.set_node_set(&n, ids);
        }
        inserted.push(pid);
    }
    let n_old = model.mesh.n_nodes();
    let model2 = FeModel::new(
        mesh,
        model.materials.clone(),
        model.densities.clone(),
        model.options,
    )?;
    Ok(Remeshed {
        model: model2,
        state: st,
        old_to_new: (0..n_old).map(Some).collect(),
        inserted,
    })
}
