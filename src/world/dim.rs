//! What differs between 2D and 3D for the world, behind one trait: the
//! instrument type and the narrow-area remeshing (2D only).

use crate::contact::instrument::Instrument;
use crate::contact::instrument3d::Instrument3;
use crate::contact::remesh::{remesh_with_points, RemeshError, RemeshOptions};
use crate::contact::shape::ContactShape;
use crate::fem::{FeModel, State};
use nalgebra::{SVector, Vector2};

/// The dimension D as a type (`Dim<2>`, `Dim<3>`).
pub struct Dim<const D: usize>;

/// The result of inserting an instrument's vertices into the object mesh.
pub struct RemeshOutcome<const D: usize> {
    pub model: FeModel<D>,
    pub state: State,
    /// New id of every old node that survives.
    pub old_to_new: Vec<Option<usize>>,
    /// (new node id, instrument vertex index) of each inserted point.
    pub inserted: Vec<(usize, usize)>,
    /// Number of instrument vertices found inside the object.
    pub points: usize,
    /// Wall time of the remesh and state transfer alone (s): the part
    /// after the instrument vertices are located in the deformed mesh.
    pub remesh_time: f64,
}

/// Dimension-specific parts of a [`super::World`].
pub trait DimOps<const D: usize> {
    /// The rigid instrument type.
    type Instrument: ContactShape<D>;

    /// Narrow-area contact (4.2.2): the instrument vertices `world_vertices`
    /// that lie inside the deformed object (node positions `pos`) are mapped
    /// back to the reference configuration and inserted as boundary nodes;
    /// the state is transferred. Ok(None) if no vertex lies inside.
    fn remesh(
        model: &FeModel<D>,
        state: &State,
        pos: &[SVector<f64, D>],
        world_vertices: &[SVector<f64, D>],
        opts: &RemeshOptions,
    ) -> Result<Option<RemeshOutcome<D>>, RemeshError>;

    /// Outward normal at vertex k of the instrument's local vertices.
    fn vertex_normal(vertices: &[SVector<f64, D>], k: usize) -> SVector<f64, D>;
}

impl DimOps<2> for Dim<2> {
    type Instrument = Instrument;

    fn remesh(
        model: &FeModel<2>,
        state: &State,
        pos: &[Vector2<f64>],
        world_vertices: &[Vector2<f64>],
        opts: &RemeshOptions,
    ) -> Result<Option<RemeshOutcome<2>>, RemeshError> {
        let loc = crate::contact::geometry::Locator::new(&model.mesh, pos.to_vec());
        let mut refs = Vec::new();
        let mut verts = Vec::new();
        for (k, x) in world_vertices.iter().enumerate() {
            if let Some((e, w)) = loc.locate(x) {
                if w.iter().all(|&wi| wi >= -1e-9) {
                    let ids = model.mesh.element(e);
                    let xr = model.mesh.nodes[ids[0]] * w[0]
                        + model.mesh.nodes[ids[1]] * w[1]
                        + model.mesh.nodes[ids[2]] * w[2];
                    refs.push(xr);
                    verts.push(k);
                }
            }
        }
        if refs.is_empty() {
            return Ok(None);
        }
        let started = std::time::Instant::now();
        let r = remesh_with_points(model, state, &refs, opts)?;
        let remesh_time = started.elapsed().as_secs_f64();
        Ok(Some(RemeshOutcome {
            remesh_time,
            inserted: r.inserted.iter().copied().zip(verts).collect(),
            points: refs.len(),
            model: r.model,
            state: r.state,
            old_to_new: r.old_to_new,
        }))
    }

    /// The normalized sum of the adjacent edges' outward normals.
    fn vertex_normal(v: &[Vector2<f64>], k: usize) -> Vector2<f64> {
        let n = v.len();
        let e1 = v[k] - v[(k + n - 1) % n];
        let e2 = v[(k + 1) % n] - v[k];
        let n1 = Vector2::new(e1.y, -e1.x).normalize();
        let n2 = Vector2::new(e2.y, -e2.x).normalize();
        (n1 + n2).normalize()
    }
}

impl DimOps<3> for Dim<3> {
    type Instrument = Instrument3;

    /// Remeshing is 2D only: never remeshes (3D scene files have no
    /// `remesh` field).
    fn remesh(
        _model: &FeModel<3>,
        _state: &State,
        _pos: &[SVector<f64, 3>],
        _world_vertices: &[SVector<f64, 3>],
        _opts: &RemeshOptions,
    ) -> Result<Option<RemeshOutcome<3>>, RemeshError> {
        Ok(None)
    }

    fn vertex_normal(v: &[SVector<f64, 3>], k: usize) -> SVector<f64, 3> {
        v[k].normalize()
    }
}
