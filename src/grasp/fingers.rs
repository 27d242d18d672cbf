//! Finger collision shapes as instruments of the object's world, and the
//! two maps of the coupling: link pose → instrument pose, instrument
//! wrench → link wrench.
//!
//! **3D.** Each `<collision>` of a link is one [`Instrument3`] in its
//! collision frame C (`X_WC = X_WL X_LC`): a box is a box instrument
//! (exact), a sphere a ball instrument (inscribed UV sphere, 24 meridians),
//! cylinders and capsules the hull of their tessellation
//! ([`crate::hand::slice::shape_polyhedron`], 24 segments) and meshes the
//! convex hull the loader keeps — all convex, as instruments must be.
//!
//! **2D.** Each collision is cut by the object's plane at the initial hand
//! pose ([`slice_shape`]): the section, a convex polygon, is the
//! instrument, fixed to the link. Its 2D frame I has its origin at the
//! link origin projected into the plane and its angle θ measured from the
//! link-fixed vector `a_L = R_WL(0)ᵀ u`: `θ = atan2(v·R_WL a_L, u·R_WL a_L)`.
//! The section stays exact while the link moves *in* the plane (its plane
//! normal in the link frame and its distance from the plane unchanged, as
//! for fingers closing in their closing plane); a link whose section would
//! change (it tilts out of the plane or moves along its normal by more
//! than [`PLANE_TOLERANCE`]) stops the simulation with an error naming the
//! link — the world's instruments cannot change shape, and a silently wrong
//! section would give wrong forces. A collision the plane misses at t = 0
//! is not an instrument (it cannot touch the 2D object).
//!
//! **Forces.** The world reports, per instrument, the force `F` it exerts
//! on the object and the moment `M` about the instrument's reference point
//! `p_I`. The link gets `−F` and the torque about its origin `p_L`:
//! `τ_L = −(M + (p_I − p_L) × F)`. In 2D, `F` (in-plane) maps to the world
//! by the plane axes and `M_z` acts along the plane normal; the 2D model
//! carries the object's thickness, so its forces are already those on the
//! whole thickness (N).

use crate::contact::instrument::{Instrument, InstrumentPath, InstrumentShape, ShapeSpec};
use crate::contact::instrument3d::{
    Instrument3, InstrumentPath3, InstrumentShape3, ShapeSpec3, Waypoint3,
};
use crate::contact::motion::RigidPose;
use crate::hand::slice::shape_polyhedron;
use crate::hand::{slice_shape, CollisionShape, HandModel, SliceOptions, SlicePlane};
use nalgebra::{Isometry3, Matrix2, Point3, Vector2, Vector3};

use super::error::GraspError;

/// How far (m, rad) a 2D finger link may leave its initial relation to the
/// plane before its section counts as changed.
pub const PLANE_TOLERANCE: f64 = 1e-6;

/// One finger collision shape = one instrument.
#[derive(Debug, Clone)]
pub struct FingerShape {
    /// Model link index.
    pub link: usize,
    /// Collision frame in the link frame (3D).
    pub x_lc: Isometry3<f64>,
    /// 2D: the link-fixed vector that is the plane's u at t = 0.
    pub a_l: Vector3<f64>,
    /// 2D: the plane normal in the link frame at t = 0.
    pub n_l: Vector3<f64>,
    /// 2D: signed distance of the link origin from the plane at t = 0 (m).
    pub d0: f64,
}

fn instrument_name(model: &HandModel, link: usize, k: usize) -> String {
    let l = &model.links[link];
    match &l.collisions[k].name {
        Some(n) => format!("{}/{}", l.name, n),
        None => format!("{}/collision{}", l.name, k),
    }
}

/// The 3D instrument of collision `k` of `link`, at the pose `x_wl`.
pub fn instrument_3d(
    model: &HandModel,
    link: usize,
    k: usize,
    x_wl: &Isometry3<f64>,
) -> Result<(Instrument3, FingerShape), GraspError> {
    let c = &model.links[link].collisions[k];
    let name = instrument_name(model, link, k);
    let spec = match &c.shape {
        CollisionShape::Box { size } => ShapeSpec3 {
            shape: InstrumentShape3::Box,
            size: Some([size.x, size.y, size.z]),
            radius: None,
            points: None,
            segments: 24,
        },
        CollisionShape::Sphere { radius } => ShapeSpec3 {
            shape: InstrumentShape3::Ball,
            size: None,
            radius: Some(*radius),
            points: None,
            segments: 24,
        },
        other => {
            let (pts, _) = shape_polyhedron(other, 24);
            ShapeSpec3 {
                shape: InstrumentShape3::Hull,
                size: None,
                radius: None,
                points: Some(pts.iter().map(|p| [p.x, p.y, p.z]).collect()),
                segments: 24,
            }
        }
    };
    let x_wc = x_wl * c.x_lc;
    let r = x_wc.rotation.scaled_axis();
    let path = InstrumentPath3::new(
        &name,
        vec![Waypoint3 {
            t: 0.0,
            p: x_wc.translation.vector.into(),
            r: r.into(),
        }],
    )
    .map_err(|e| GraspError::Link {
        link: model.links[link].name.clone(),
        message: e.to_string(),
    })?;
    let inst = Instrument3::new(&name, spec, path, Some(true)).map_err(|e| GraspError::Link {
        link: model.links[link].name.clone(),
        message: format!("collision {k} ({}): {e}", c.shape.kind()),
    })?;
    Ok((
        inst,
        FingerShape {
            link,
            x_lc: c.x_lc,
            a_l: Vector3::zeros(),
            n_l: Vector3::zeros(),
            d0: 0.0,
        },
    ))
}

/// The 2D instrument of collision `k` of `link` at the pose `x_wl`: its
/// section by `plane`, or `None` if the plane misses it.
pub fn instrument_2d(
    model: &HandModel,
    link: usize,
    k: usize,
    x_wl: &Isometry3<f64>,
    plane: &SlicePlane,
) -> Result<Option<(Instrument, FingerShape)>, GraspError> {
    let c = &model.links[link].collisions[k];
    let name = instrument_name(model, link, k);
    let x_wc = x_wl * c.x_lc;
    let Some(section) = slice_shape(&c.shape, &x_wc, plane, &SliceOptions::default()) else {
        return Ok(None);
    };
    let o = plane.to_plane(&Point3::from(x_wl.translation.vector));
    let pts: Vec<[f64; 2]> = dedup_ring(&section)
        .iter()
        .map(|p| [p.x - o.x, p.y - o.y])
        .collect();
    if pts.len() < 3 {
        return Ok(None);
    }
    let spec = ShapeSpec {
        shape: InstrumentShape::Polygon,
        width: None,
        height: None,
        radius: None,
        length: None,
        points: Some(pts),
        segments: crate::contact::instrument::DEFAULT_SEGMENTS,
    };
    let inst = Instrument::new(
        &name,
        spec,
        InstrumentPath::fixed(o.x, o.y, 0.0),
        Some(true),
        false,
    )
    .map_err(|e| GraspError::Link {
        link: model.links[link].name.clone(),
        message: format!("section of collision {k} ({}): {e}", c.shape.kind()),
    })?;
    let r_lw = x_wl.rotation.inverse();
    Ok(Some((
        inst,
        FingerShape {
            link,
            x_lc: c.x_lc,
            a_l: r_lw * plane.u.into_inner(),
            n_l: r_lw * plane.normal.into_inner(),
            d0: plane.distance(&Point3::from(x_wl.translation.vector)),
        },
    )))
}

/// Drops vertices closer than 1e-9 m to their predecessor (a hull may
/// repeat near-coincident crossings).
fn dedup_ring(p: &[nalgebra::Point2<f64>]) -> Vec<nalgebra::Point2<f64>> {
    let mut out: Vec<nalgebra::Point2<f64>> = Vec::with_capacity(p.len());
    for q in p {
        if out.last().is_none_or(|l| (q - l).norm() > 1e-9) {
            out.push(*q);
        }
    }
    while out.len() > 1 && (out[0] - out[out.len() - 1]).norm() <= 1e-9 {
        out.pop();
    }
    out
}

/// The 3D instrument pose of `f` for link pose `x_wl`, link origin
/// velocity `v_l` and angular velocity `w_l`.
pub fn pose_3d(
    f: &FingerShape,
    x_wl: &Isometry3<f64>,
    v_l: &Vector3<f64>,
    w_l: &Vector3<f64>,
) -> RigidPose<3> {
    let x_wc = x_wl * f.x_lc;
    let p = x_wc.translation.vector;
    RigidPose {
        p_WI: p,
        R_WI: *x_wc.rotation.to_rotation_matrix().matrix(),
        rot: x_wc.rotation.scaled_axis(),
        v_WI: v_l + w_l.cross(&(p - x_wl.translation.vector)),
        w_WI: *w_l,
    }
}

/// The 2D instrument pose of `f`, or the out-of-plane error.
pub fn pose_2d(
    f: &FingerShape,
    link_name: &str,
    plane: &SlicePlane,
    x_wl: &Isometry3<f64>,
    v_l: &Vector3<f64>,
    w_l: &Vector3<f64>,
) -> Result<RigidPose<2>, GraspError> {
    let origin = Point3::from(x_wl.translation.vector);
    let d = plane.distance(&origin);
    let n_now = x_wl.rotation * f.n_l;
    let tilt = n_now.cross(&plane.normal).norm();
    if (d - f.d0).abs() > PLANE_TOLERANCE || tilt > PLANE_TOLERANCE {
        return Err(GraspError::Link {
            link: link_name.to_string(),
            message: format!(
                "left its place relative to the 2D object's plane (moved {:.3e} m along the normal, tilted {:.3e} rad): its section would change; keep 2D fingers moving in the plane or use a 3D object",
                d - f.d0,
                tilt.asin()
            ),
        });
    }
    let a = x_wl.rotation * f.a_l;
    let theta = plane.v.dot(&a).atan2(plane.u.dot(&a));
    let o = plane.to_plane(&origin);
    let (s, c) = theta.sin_cos();
    Ok(RigidPose {
        p_WI: Vector2::new(o.x, o.y),
        R_WI: Matrix2::new(c, -s, s, c),
        rot: Vector3::new(0.0, 0.0, theta),
        v_WI: Vector2::new(plane.u.dot(v_l), plane.v.dot(v_l)),
        w_WI: Vector3::new(0.0, 0.0, plane.normal.dot(w_l)),
    })
}

/// Force on the object (world) and its moment about the world origin, of
/// a 3D instrument wrench (`force`, `moment` about `p_i`).
pub fn world_wrench_3d(
    force: &Vector3<f64>,
    moment: &Vector3<f64>,
    p_i: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    (*force, moment + p_i.cross(force))
}

/// The same for a 2D instrument wrench in the plane.
pub fn world_wrench_2d(
    plane: &SlicePlane,
    force: &Vector2<f64>,
    moment_z: f64,
    p_i: &Vector2<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let f = plane.vector_to_world(force);
    let p = plane.point_to_world(&nalgebra::Point2::new(p_i.x, p_i.y));
    (f, plane.normal.into_inner() * moment_z + p.coords.cross(&f))
}
