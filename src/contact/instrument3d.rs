//! Rigid convex instruments in 3D (thesis 4.2 extended to space).
//!
//! Every instrument is a convex polyhedron in its local frame: a box
//! (exact), a ball (the inscribed UV sphere of `segments` meridians and
//! `segments / 2` parallels, vertices on the sphere, poles on ±z), or the
//! convex hull of given points. The hull is computed by parry
//! (`parry3d_f64::transformation::try_convex_hull`), its triangles are
//! oriented outwards, and the solid is **tetrahedralized** as the fan
//! (c, a, b, d) of the hull triangles abd about the vertex centroid c.
//!
//! * Contact test (4.2.1.1, the 3D analogue of Eq. 4.3): a point P is inside
//!   when it lies in one of the fan tetrahedra ABCD, i.e. the four signed
//!   volumes V(PBCD), V(APCD), V(ABPD), V(ABCP) all have the sign of
//!   V(ABCD) ([`super::geometry3d::point_in_tetrahedron`]). parry's
//!   `contains_local_point` is used only as an independent check in tests.
//! * Broad phase: parry's world AABB of the `ConvexPolyhedron` at the pose.
//! * Boundary projection: exact nearest point over the hull triangles (the
//!   2D code found parry 0.31's projection of *inside* points unreliable;
//!   outside points are compared with parry's `project_local_point` in
//!   tests). The outward normal is the nearest triangle's.
//!
//! Pose: x = p(t) + R(t) q with R(t) = exp([r(t)]×), r the rotation vector
//! (axis × angle, rad). p and r are piecewise linear between waypoints
//! (t_k, p_k, r_k), constant outside. Point velocities/accelerations are
//! exact for translations; the rotational part is differentiated by central
//! differences of the analytic segment formula (δ = 1e-6 × segment length).

use super::geometry3d::{closest_on_triangle, point_in_tetrahedron};
use super::instrument::InstrumentError;
use nalgebra::{Rotation3, Vector3};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{ConvexPolyhedron, Shape};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

fn ferr(name: &str, field: &str, message: String) -> InstrumentError {
    InstrumentError::Field {
        name: name.to_string(),
        field: field.to_string(),
        message,
    }
}

fn pv(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

fn nv(v: PVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// Kind of 3D instrument shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InstrumentShape3 {
    /// Box of full extents `size = [a, b, c]` (m) centred on the reference point.
    Box,
    /// Ball of `radius` (m) centred on the reference point (inscribed UV sphere).
    Ball,
    /// Convex hull of `points` (m, local frame).
    Hull,
}

/// Shape of a 3D instrument (`[[instruments]]` fields).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec3 {
    /// "box", "ball" or "hull". Required.
    pub shape: InstrumentShape3,
    /// Box full extents [x, y, z] (m), each > 0.
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// Ball radius (m), > 0.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Hull points [[x, y, z], ...] (m, local frame), ≥ 4, not coplanar.
    #[serde(default)]
    pub points: Option<Vec<[f64; 3]>>,
    /// Ball meridians (even, ≥ 8; parallels = segments / 2). Default 24.
    #[serde(default = "default_segments")]
    pub segments: usize,
}

fn default_segments() -> usize {
    24
}

/// One 3D waypoint: time (s), reference point (m), rotation vector (rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Waypoint3 {
    pub t: f64,
    pub p: [f64; 3],
    pub r: [f64; 3],
}

/// `[instruments.path]` in 3D.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec3 {
    /// [[t, x, y, z], ...] or [[t, x, y, z, rx, ry, rz], ...] (s, m, rad);
    /// times strictly increasing. One waypoint = a static instrument.
    pub waypoints: Vec<Vec<f64>>,
}

/// Piecewise-linear path of (p, r).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InstrumentPath3 {
    pub waypoints: Vec<Waypoint3>,
}

/// Pose at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose3 {
    pub p: Vector3<f64>,
    pub rot: Rotation3<f64>,
    /// Rotation vector (rad).
    pub r: Vector3<f64>,
}

impl Pose3 {
    pub fn apply(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.p + self.rot * q
    }
    pub fn inverse_apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rot.inverse() * (x - self.p)
    }
}

impl InstrumentPath3 {
    /// A path from waypoints; times strictly increasing, values finite.
    pub fn new(name: &str, waypoints: Vec<Waypoint3>) -> Result<Self, InstrumentError> {
        super::instrument::check_waypoints(
            name,
            waypoints.iter().map(|w| {
                let all = std::iter::once(w.t).chain(w.p).chain(w.r);
                (w.t, all.into_iter().all(f64::is_finite))
            }),
        )?;
        Ok(Self { waypoints })
    }

    /// From `[[t, x, y, z(, rx, ry, rz)], ...]`.
    pub fn from_spec(name: &str, s: &PathSpec3) -> Result<Self, InstrumentError> {
        let mut out = Vec::new();
        for (i, row) in s.waypoints.iter().enumerate() {
            let f = format!("path.waypoints[{i}]");
            let r = match row.len() {
                4 => [0.0; 3],
                7 => [row[4], row[5], row[6]],
                n => {
                    return Err(ferr(
                        name,
                        &f,
                        format!("expected [t, x, y, z] or [t, x, y, z, rx, ry, rz] (s, m, rad), got {n} values"),
                    ))
                }
            };
            out.push(Waypoint3 {
                t: row[0],
                p: [row[1], row[2], row[3]],
                r,
            });
        }
        Self::new(name, out)
    }

    /// (p, r) on segment k at parameter time t (analytic, not clamped).
    fn seg(&self, k: usize, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (a, b) = (&self.waypoints[k], &self.waypoints[k + 1]);
        let s = (t - a.t) / (b.t - a.t);
        let pa = Vector3::from(a.p);
        let pb = Vector3::from(b.p);
        let ra = Vector3::from(a.r);
        let rb = Vector3::from(b.r);
        (pa + (pb - pa) * s, ra + (rb - ra) * s)
    }

    /// Segment containing t (the following one at a waypoint), None outside.
    fn segment(&self, t: f64) -> Option<usize> {
        let w = &self.waypoints;
        if w.len() == 1 || t < w[0].t || t >= w[w.len() - 1].t {
            return None;
        }
        Some(w.partition_point(|a| a.t <= t).max(1) - 1)
    }

    pub fn pose(&self, t: f64) -> Pose3 {
        let w = &self.waypoints;
        let (p, r) = match self.segment(t) {
            Some(k) => self.seg(k, t),
            None => {
                let a = if t <= w[0].t { &w[0] } else { &w[w.len() - 1] };
                (Vector3::from(a.p), Vector3::from(a.r))
            }
        };
        Pose3 {
            p,
            rot: Rotation3::new(r),
            r,
        }
    }

    /// World position, velocity, acceleration of local point q at t.
    pub fn point_motion(&self, q: &Vector3<f64>, t: f64) -> [Vector3<f64>; 3] {
        let pose = self.pose(t);
        let x = pose.apply(q);
        let Some(k) = self.segment(t) else {
            return [x, Vector3::zeros(), Vector3::zeros()];
        };
        let (a, b) = (&self.waypoints[k], &self.waypoints[k + 1]);
        let d = b.t - a.t;
        let v_lin = (Vector3::from(b.p) - Vector3::from(a.p)) / d;
        if a.r == b.r {
            return [x, v_lin, Vector3::zeros()];
        }
        let dl = 1e-6 * d;
        let rq = |tt: f64| Rotation3::new(self.seg(k, tt).1) * q;
        let (m, c, pl) = (rq(t - dl), rq(t), rq(t + dl));
        [
            x,
            v_lin + (pl - m) / (2.0 * dl),
            (pl - 2.0 * c + m) / (dl * dl),
        ]
    }

    pub fn kinks(&self) -> Vec<f64> {
        self.waypoints.iter().map(|w| w.t).collect()
    }

    pub fn is_static(&self) -> bool {
        self.waypoints
            .windows(2)
            .all(|w| w[0].p == w[1].p && w[0].r == w[1].r)
    }
}

/// A rigid convex 3D instrument on a path.
#[derive(Clone)]
pub struct Instrument3 {
    pub name: String,
    pub spec: ShapeSpec3,
    /// Hull vertices (local, m).
    pub vertices: Vec<Vector3<f64>>,
    /// Hull triangles, outward (counter-clockwise seen from outside).
    pub faces: Vec<[usize; 3]>,
    /// Outward unit normals of `faces`.
    pub normals: Vec<Vector3<f64>>,
    /// Fan centre (vertex centroid, local).
    pub center: Vector3<f64>,
    pub path: Arc<InstrumentPath3>,
    /// Whether losing all contacts with it may switch κ (Eq. 4.5). Default:
    /// true for moving instruments.
    pub drives_kappa: bool,
    /// Largest |vertex| (m).
    /// Its contact law (scene field `friction`); `None` = the world's
    /// default. Set with [`Self::with_contact_law`].
    pub contact_law: Option<crate::contact::law::ContactLaw>,
    pub radius: f64,
    shape: ConvexPolyhedron,
}

impl std::fmt::Debug for Instrument3 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instrument3")
            .field("name", &self.name)
            .field("vertices", &self.vertices.len())
            .field("path", &self.path)
            .finish()
    }
}

/// Points of a shape spec (local frame) before the hull.
pub fn shape_points(name: &str, s: &ShapeSpec3) -> Result<Vec<Vector3<f64>>, InstrumentError> {
    let pos = |field: &str, x: f64| -> Result<f64, InstrumentError> {
        if x > 0.0 && x.is_finite() {
            Ok(x)
        } else {
            Err(ferr(name, field, format!("must be > 0 m, got {x}")))
        }
    };
    match s.shape {
        InstrumentShape3::Box => {
            let sz = s.size.ok_or_else(|| {
                ferr(
                    name,
                    "size",
                    "required for shape = \"box\" ([x, y, z] m)".into(),
                )
            })?;
            let h = [
                pos("size[0]", sz[0])? / 2.0,
                pos("size[1]", sz[1])? / 2.0,
                pos("size[2]", sz[2])? / 2.0,
            ];
            Ok((0..8)
                .map(|c| {
                    Vector3::new(
                        if c & 1 == 0 { -h[0] } else { h[0] },
                        if c & 2 == 0 { -h[1] } else { h[1] },
                        if c & 4 == 0 { -h[2] } else { h[2] },
                    )
                })
                .collect())
        }
        InstrumentShape3::Ball => {
            let r = pos(
                "radius",
                s.radius.ok_or_else(|| {
                    ferr(name, "radius", "required for shape = \"ball\" (m)".into())
                })?,
            )?;
            let n = s.segments;
            if n < 8 || !n.is_multiple_of(2) {
                return Err(ferr(
                    name,
                    "segments",
                    format!("must be even and >= 8, got {n}"),
                ));
            }
            let m = n / 2;
            let mut v = vec![Vector3::new(0.0, 0.0, -r), Vector3::new(0.0, 0.0, r)];
            for i in 1..m {
                let th = std::f64::consts::PI * i as f64 / m as f64;
                for j in 0..n {
                    let ph = std::f64::consts::TAU * j as f64 / n as f64;
                    v.push(Vector3::new(
                        r * th.sin() * ph.cos(),
                        r * th.sin() * ph.sin(),
                        -r * th.cos(),
                    ));
                }
            }
            Ok(v)
        }
        InstrumentShape3::Hull => {
            let p = s.points.as_ref().ok_or_else(|| {
                ferr(
                    name,
                    "points",
                    "required for shape = \"hull\" ([[x, y, z], ...] m)".into(),
                )
            })?;
            if p.len() < 4 {
                return Err(ferr(
                    name,
                    "points",
                    format!("need >= 4 points, got {}", p.len()),
                ));
            }
            if !p.iter().flatten().all(|x| x.is_finite()) {
                return Err(ferr(name, "points", "values must be finite".into()));
            }
            Ok(p.iter().map(|q| Vector3::from(*q)).collect())
        }
    }
}

impl Instrument3 {
    pub fn new(
        name: &str,
        spec: ShapeSpec3,
        path: InstrumentPath3,
        drives_kappa: Option<bool>,
    ) -> Result<Self, InstrumentError> {
        if name.is_empty() {
            return Err(ferr(name, "name", "must not be empty".into()));
        }
        let pts = shape_points(name, &spec)?;
        let ppts: Vec<PVec> = pts.iter().map(pv).collect();
        let (hv, hf) = parry3d_f64::transformation::try_convex_hull(&ppts)
            .map_err(|e| ferr(name, "shape", format!("convex hull failed: {e:?}")))?;
        let vertices: Vec<Vector3<f64>> = hv.iter().map(|p| nv(*p)).collect();
        if vertices.len() < 4 || hf.len() < 4 {
            return Err(ferr(name, "shape", "degenerate (flat) shape".into()));
        }
        let center = vertices.iter().sum::<Vector3<f64>>() / vertices.len() as f64;
        let mut faces = Vec::with_capacity(hf.len());
        let mut normals = Vec::with_capacity(hf.len());
        for f in &hf {
            let [a, b, c] = [f[0] as usize, f[1] as usize, f[2] as usize];
            let n = (vertices[b] - vertices[a]).cross(&(vertices[c] - vertices[a]));
            if n.norm() == 0.0 {
                continue;
            }
            let n = n.normalize();
            if n.dot(&(vertices[a] - center)) >= 0.0 {
                faces.push([a, b, c]);
                normals.push(n);
            } else {
                faces.push([a, c, b]);
                normals.push(-n);
            }
        }
        let shape = ConvexPolyhedron::from_convex_hull(&ppts)
            .ok_or_else(|| ferr(name, "shape", "degenerate (flat) shape".into()))?;
        let radius = vertices.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let is_static = path.is_static();
        Ok(Self {
            name: name.to_string(),
            spec,
            vertices,
            faces,
            normals,
            center,
            path: Arc::new(path),
            drives_kappa: drives_kappa.unwrap_or(!is_static),
            radius,
            shape,
            contact_law: None,
        })
    }

    /// The same instrument with its own contact law (e.g. Coulomb μ).
    pub fn with_contact_law(mut self, law: crate::contact::law::ContactLaw) -> Self {
        self.contact_law = Some(law);
        self
    }

    pub fn pose(&self, t: f64) -> Pose3 {
        self.path.pose(t)
    }

    /// Signed-volume test (local point q) over the fan tetrahedra
    /// (centre, a, b, c) of the hull triangles; `tol` in m³.
    pub fn contains_local(&self, q: &Vector3<f64>, tol: f64) -> bool {
        if (q - self.center).norm() > 2.0 * self.radius * (1.0 + 1e-9) {
            return false;
        }
        let v = &self.vertices;
        self.faces
            .iter()
            .any(|f| point_in_tetrahedron(q, &self.center, &v[f[0]], &v[f[1]], &v[f[2]], tol))
    }

    /// Signed-volume test of world point x at time t.
    pub fn contains(&self, x: &Vector3<f64>, t: f64) -> bool {
        self.contains_local(&self.pose(t).inverse_apply(x), 0.0)
    }

    /// parry's exact inside test (for cross-checks).
    pub fn contains_local_parry(&self, q: &Vector3<f64>) -> bool {
        self.shape.contains_local_point(pv(q))
    }

    /// parry's projection onto the boundary (solid = false).
    pub fn project_local_parry(&self, q: &Vector3<f64>) -> Vector3<f64> {
        nv(self.shape.project_local_point(pv(q), false).point)
    }

    /// Nearest boundary point (local) and the outward normal of its triangle.
    pub fn project_local(&self, q: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let v = &self.vertices;
        let mut best = (f64::INFINITY, *q, Vector3::z());
        for (f, n) in self.faces.iter().zip(&self.normals) {
            let p = closest_on_triangle(q, &v[f[0]], &v[f[1]], &v[f[2]]);
            let d = (p - q).norm_squared();
            if d < best.0 {
                best = (d, p, *n);
            }
        }
        (best.1, best.2)
    }

    /// Where the local segment q_prev → q_now enters the polyhedron
    /// (Cyrus–Beck over the face planes), with the entry face's outward
    /// normal; None if q_prev is not outside or the segment misses it.
    pub fn entry_point(
        &self,
        q_prev: &Vector3<f64>,
        q_now: &Vector3<f64>,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let d = q_now - q_prev;
        let (mut s_in, mut s_out) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut normal = None;
        let mut outside = false;
        for (f, n) in self.faces.iter().zip(&self.normals) {
            let f0 = n.dot(&(q_prev - self.vertices[f[0]]));
            let dd = n.dot(&d);
            if f0 > 0.0 {
                outside = true;
            }
            if dd.abs() < 1e-300 {
                if f0 > 0.0 {
                    return None;
                }
                continue;
            }
            let sk = -f0 / dd;
            if dd < 0.0 {
                if sk > s_in {
                    s_in = sk;
                    normal = Some(*n);
                }
            } else if sk < s_out {
                s_out = sk;
            }
        }
        if !outside || s_in > s_out || !(0.0..=1.0 + 1e-12).contains(&s_in) {
            return None;
        }
        normal.map(|n| (q_prev + d * s_in.clamp(0.0, 1.0), n))
    }

    /// Broad phase (parry): world AABB (min, max) at time t.
    pub fn aabb(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let pose = self.pose(t);
        self.aabb_at(&pose.p, &pose.r)
    }

    /// World AABB (min, max) at position p (m) and rotation vector r (rad).
    pub fn aabb_at(&self, p: &Vector3<f64>, r: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let iso = parry3d_f64::math::Pose::new(pv(p), pv(r));
        let bb = self.shape.compute_aabb(&iso);
        (nv(bb.mins), nv(bb.maxs))
    }

    /// Depth (m) of world point x inside at t (distance to the boundary), else 0.
    pub fn depth(&self, x: &Vector3<f64>, t: f64) -> f64 {
        let q = self.pose(t).inverse_apply(x);
        if !self.contains_local(&q, 0.0) {
            return 0.0;
        }
        (self.project_local(&q).0 - q).norm()
    }

    pub fn point_motion(&self, q: &Vector3<f64>, t: f64) -> [Vector3<f64>; 3] {
        self.path.point_motion(q, t)
    }

    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "name": self.name,
            "shape": self.spec,
            "hull_vertices": self.vertices.len(),
            "hull_faces": self.faces.len(),
            "path": self.path.waypoints,
            "drives_kappa": self.drives_kappa,
            "static": self.path.is_static(),
        })
    }
}
