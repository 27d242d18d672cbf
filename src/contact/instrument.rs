//! Rigid instruments (thesis 4.2): a convex shape moving on a scripted path.
//!
//! Every instrument is stored as a convex polygon in its local frame
//! (counter-clockwise vertices `q_k`, m, relative to its reference point).
//! Boxes and polygons are exact; balls and capsules are the inscribed regular
//! polygon of [`ShapeSpec::segments`] sides, so the signed-area test
//! (Eq. 4.3, on the fan triangulation of the polygon) and the boundary
//! projection (parry's `ConvexPolygon`) see exactly the same solid.
//!
//! The pose at time t is (p(t), θ(t)): a world point of the instrument is
//! x = p(t) + R(θ(t)) q. Paths are piecewise linear in (p, θ) between
//! waypoints (t_k, x_k, y_k, θ_k), constant before the first and after the
//! last; velocity segments are converted to waypoints.

use nalgebra::{Matrix2, Vector2};
use parry2d_f64::math::Vec2;
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::ConvexPolygon;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Errors in an instrument description.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum InstrumentError {
    #[error("instrument '{name}': field '{field}': {message}")]
    Field {
        name: String,
        field: String,
        message: String,
    },
}

fn ferr(name: &str, field: &str, message: String) -> InstrumentError {
    InstrumentError::Field {
        name: name.to_string(),
        field: field.to_string(),
        message,
    }
}

/// Kind of instrument shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InstrumentShape {
    /// Axis-aligned (in the local frame) `width × height` box centred on the
    /// reference point.
    Box,
    /// Disc of `radius` centred on the reference point.
    Ball,
    /// Stadium: segment of `length` along local x, centred, swept by `radius`.
    Capsule,
    /// Convex polygon `points` (local coordinates, either orientation).
    Polygon,
}

/// Shape of an instrument, as the library builds it (the file schema is
/// `crate::scene::config::InstrumentConfig`, whose geometry fields map one
/// to one onto these). Serialized as it is into the run descriptions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShapeSpec {
    /// Box, ball, capsule or polygon.
    pub shape: InstrumentShape,
    /// Box width (m), > 0.
    pub width: Option<f64>,
    /// Box height (m), > 0.
    pub height: Option<f64>,
    /// Ball / capsule radius (m), > 0.
    pub radius: Option<f64>,
    /// Capsule segment length (m), > 0.
    pub length: Option<f64>,
    /// Polygon vertices [[x, y], ...] (m, local frame), convex, ≥ 3,
    /// not self-intersecting, last point not repeated.
    pub points: Option<Vec<[f64; 2]>>,
    /// Sides of the polygon approximating a ball (or each half-disc of a
    /// capsule: segments/2), ≥ 8 ([`DEFAULT_SEGMENTS`] in the files).
    pub segments: usize,
}

/// Polygon sides of a ball or capsule when a file does not give them.
pub const DEFAULT_SEGMENTS: usize = 48;

/// One waypoint of a path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    /// Time (s).
    pub t: f64,
    /// Reference point (m).
    pub x: f64,
    pub y: f64,
    /// Rotation (rad, counter-clockwise).
    pub angle: f64,
}

/// `[instruments.path]`: either `waypoints` or `start` + `velocities`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSpec {
    /// [[t, x, y], ...] or [[t, x, y, angle], ...] (s, m, m, rad); times
    /// strictly increasing. One waypoint = a static instrument.
    #[serde(default)]
    pub waypoints: Option<Vec<Vec<f64>>>,
    /// Start pose [x, y] or [x, y, angle] (m, m, rad) at `t0`.
    #[serde(default)]
    pub start: Option<Vec<f64>>,
    /// Start time (s) of the velocity segments. Default 0.
    #[serde(default)]
    pub t0: f64,
    /// Velocity segments [[duration, vx, vy], ...] or
    /// [[duration, vx, vy, omega]] (s > 0, m/s, m/s, rad/s), in order.
    #[serde(default)]
    pub velocities: Option<Vec<Vec<f64>>>,
}

/// A piecewise-linear path of the instrument's pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InstrumentPath {
    pub waypoints: Vec<Waypoint>,
}

/// Pose and its rates at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub p: Vector2<f64>,
    pub angle: f64,
    /// ṗ (m/s) and θ̇ (rad/s).
    pub v: Vector2<f64>,
    pub omega: f64,
}

impl Pose {
    pub fn rotation(&self) -> Matrix2<f64> {
        let (s, c) = self.angle.sin_cos();
        Matrix2::new(c, -s, s, c)
    }

    /// World position of local point q.
    pub fn apply(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.p + self.rotation() * q
    }

    /// Local coordinates of world point x.
    pub fn inverse_apply(&self, x: &Vector2<f64>) -> Vector2<f64> {
        self.rotation().transpose() * (x - self.p)
    }
}

/// Checks a path's waypoints, given as (time, all values finite): at least
/// one, finite, times strictly increasing. Errors name the waypoint.
pub(crate) fn check_waypoints(
    name: &str,
    waypoints: impl ExactSizeIterator<Item = (f64, bool)>,
) -> Result<(), InstrumentError> {
    if waypoints.len() == 0 {
        return Err(ferr(name, "path", "needs at least one waypoint".into()));
    }
    let mut previous: Option<f64> = None;
    for (i, (t, finite)) in waypoints.enumerate() {
        if !finite {
            return Err(ferr(
                name,
                &format!("path.waypoints[{i}]"),
                "values must be finite".into(),
            ));
        }
        if let Some(t0) = previous.filter(|&t0| t <= t0) {
            return Err(ferr(
                name,
                &format!("path.waypoints[{i}]"),
                format!(
                    "time {t} s is not after the previous waypoint's {t0} s (times must be strictly increasing)"
                ),
            ));
        }
        previous = Some(t);
    }
    Ok(())
}

impl InstrumentPath {
    /// A path from waypoints; times must be strictly increasing and finite.
    pub fn new(name: &str, waypoints: Vec<Waypoint>) -> Result<Self, InstrumentError> {
        check_waypoints(
            name,
            waypoints
                .iter()
                .map(|w| (w.t, [w.t, w.x, w.y, w.angle].iter().all(|v| v.is_finite()))),
        )?;
        Ok(Self { waypoints })
    }

    /// A static pose.
    pub fn fixed(x: f64, y: f64, angle: f64) -> Self {
        Self {
            waypoints: vec![Waypoint {
                t: 0.0,
                x,
                y,
                angle,
            }],
        }
    }

    /// Resolves a [`PathSpec`].
    pub fn from_spec(name: &str, s: &PathSpec) -> Result<Self, InstrumentError> {
        let pose3 = |v: &[f64], field: &str, off: usize| -> Result<[f64; 3], InstrumentError> {
            match v.len() - off {
                2 => Ok([v[off], v[off + 1], 0.0]),
                3 => Ok([v[off], v[off + 1], v[off + 2]]),
                _ => Err(ferr(
                    name,
                    field,
                    format!(
                        "expected {} or {} numbers, got {}",
                        off + 2,
                        off + 3,
                        v.len()
                    ),
                )),
            }
        };
        match (&s.waypoints, &s.start, &s.velocities) {
            (Some(w), None, None) => {
                let mut out = Vec::new();
                for (i, row) in w.iter().enumerate() {
                    let f = format!("path.waypoints[{i}]");
                    if row.is_empty() {
                        return Err(ferr(name, &f, "empty waypoint".into()));
                    }
                    let p = pose3(row, &f, 1)?;
                    out.push(Waypoint {
                        t: row[0],
                        x: p[0],
                        y: p[1],
                        angle: p[2],
                    });
                }
                InstrumentPath::new(name, out)
            }
            (None, Some(st), vel) => {
                let p = pose3(st, "path.start", 0)?;
                let mut out = vec![Waypoint {
                    t: s.t0,
                    x: p[0],
                    y: p[1],
                    angle: p[2],
                }];
                for (i, row) in vel.iter().flatten().enumerate() {
                    let f = format!("path.velocities[{i}]");
                    if row.is_empty() {
                        return Err(ferr(name, &f, "empty segment".into()));
                    }
                    let d = row[0];
                    if !(d > 0.0 && d.is_finite()) {
                        return Err(ferr(
                            name,
                            &f,
                            format!("duration must be > 0 s, got {d}"),
                        ));
                    }
                    let v = pose3(row, &f, 1)?;
                    let last = *out.last().unwrap_or(&out[0]);
                    out.push(Waypoint {
                        t: last.t + d,
                        x: last.x + v[0] * d,
                        y: last.y + v[1] * d,
                        angle: last.angle + v[2] * d,
                    });
                }
                InstrumentPath::new(name, out)
            }
            _ => Err(ferr(
                name,
                "path",
                "give either `waypoints = [[t, x, y(, angle)], ...]` or `start = [x, y(, angle)]` with optional `velocities = [[duration, vx, vy(, omega)], ...]`".into(),
            )),
        }
    }

    /// Pose at time t (linear interpolation, constant outside the waypoints;
    /// the rate is the one of the segment containing t, 0 outside; at a
    /// waypoint the rate of the following segment).
    pub fn pose(&self, t: f64) -> Pose {
        let w = &self.waypoints;
        let at = |a: &Waypoint| Pose {
            p: Vector2::new(a.x, a.y),
            angle: a.angle,
            v: Vector2::zeros(),
            omega: 0.0,
        };
        if w.len() == 1 || t <= w[0].t {
            return at(&w[0]);
        }
        let last = &w[w.len() - 1];
        if t >= last.t {
            return at(last);
        }
        let k = w.partition_point(|a| a.t <= t).max(1) - 1;
        let (a, b) = (&w[k], &w[k + 1]);
        let d = b.t - a.t;
        let s = (t - a.t) / d;
        Pose {
            p: Vector2::new(a.x + s * (b.x - a.x), a.y + s * (b.y - a.y)),
            angle: a.angle + s * (b.angle - a.angle),
            v: Vector2::new((b.x - a.x) / d, (b.y - a.y) / d),
            omega: (b.angle - a.angle) / d,
        }
    }

    /// Times where the velocity changes (the waypoint times).
    pub fn kinks(&self) -> Vec<f64> {
        self.waypoints.iter().map(|w| w.t).collect()
    }

    pub fn is_static(&self) -> bool {
        self.waypoints
            .windows(2)
            .all(|p| p[0].x == p[1].x && p[0].y == p[1].y && p[0].angle == p[1].angle)
    }
}

/// A rigid instrument: convex polygon (local frame) on a path.
#[derive(Clone)]
pub struct Instrument {
    pub name: String,
    pub spec: ShapeSpec,
    /// Local vertices, counter-clockwise (m).
    pub vertices: Vec<Vector2<f64>>,
    pub path: Arc<InstrumentPath>,
    /// Whether losing all contacts with this instrument may switch κ
    /// (Eq. 4.5). Default: true for moving instruments, false for static ones.
    pub drives_kappa: bool,
    /// Narrow-area contact (4.2.2): remesh the object at onset so that the
    /// instrument's contact corners become nodes.
    /// Its contact law (scene field `friction`); `None` = the world's
    /// default. Set with [`Self::with_contact_law`].
    pub contact_law: Option<crate::contact::law::ContactLaw>,
    pub remesh: bool,
    shape: ConvexPolygon,
    /// Radius of the local vertices about the reference point (m).
    pub radius: f64,
}

impl std::fmt::Debug for Instrument {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Instrument")
            .field("name", &self.name)
            .field("vertices", &self.vertices)
            .field("path", &self.path)
            .finish()
    }
}

fn cross(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Local convex polygon of a shape spec (counter-clockwise).
pub fn shape_polygon(name: &str, s: &ShapeSpec) -> Result<Vec<Vector2<f64>>, InstrumentError> {
    let pos = |field: &str, v: Option<f64>| -> Result<f64, InstrumentError> {
        match v {
            Some(x) if x > 0.0 && x.is_finite() => Ok(x),
            Some(x) => Err(ferr(name, field, format!("must be > 0 m, got {x}"))),
            None => Err(ferr(
                name,
                field,
                format!("required for shape = {:?} (m)", s.shape),
            )),
        }
    };
    let n = s.segments;
    if n < 8 {
        return Err(ferr(name, "segments", format!("must be >= 8, got {n}")));
    }
    let pts: Vec<Vector2<f64>> = match s.shape {
        InstrumentShape::Box => {
            let w = pos("width", s.width)? / 2.0;
            let h = pos("height", s.height)? / 2.0;
            vec![
                Vector2::new(-w, -h),
                Vector2::new(w, -h),
                Vector2::new(w, h),
                Vector2::new(-w, h),
            ]
        }
        InstrumentShape::Ball => {
            let r = pos("radius", s.radius)?;
            (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    Vector2::new(r * a.cos(), r * a.sin())
                })
                .collect()
        }
        InstrumentShape::Capsule => {
            let r = pos("radius", s.radius)?;
            let l = pos("length", s.length)? / 2.0;
            let m = n / 2;
            let mut v = Vec::new();
            for k in 0..=m {
                let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / m as f64;
                v.push(Vector2::new(l + r * a.cos(), r * a.sin()));
            }
            for k in 0..=m {
                let a = std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / m as f64;
                v.push(Vector2::new(-l + r * a.cos(), r * a.sin()));
            }
            v
        }
        InstrumentShape::Polygon => {
            let p = s.points.as_ref().ok_or_else(|| {
                ferr(
                    name,
                    "points",
                    "required for shape = \"polygon\" ([[x, y], ...] m)".into(),
                )
            })?;
            let outline = crate::mesh::polygon::Outline::from_points(p)
                .map_err(|e| ferr(name, "points", e.to_string()))?;
            let v = outline.points;
            let k = v.len();
            for i in 0..k {
                let a = v[i];
                let b = v[(i + 1) % k];
                let c = v[(i + 2) % k];
                if cross(&(b - a), &(c - b)) < 0.0 {
                    return Err(ferr(
                        name,
                        "points",
                        format!(
                            "the outline is not convex at vertex {} ({}, {}); instruments must be convex (split a concave tool into several instruments)",
                            (i + 1) % k,
                            b.x,
                            b.y
                        ),
                    ));
                }
            }
            v
        }
    };
    Ok(pts)
}

impl Instrument {
    pub fn new(
        name: &str,
        spec: ShapeSpec,
        path: InstrumentPath,
        drives_kappa: Option<bool>,
        remesh: bool,
    ) -> Result<Self, InstrumentError> {
        if name.is_empty() {
            return Err(ferr(name, "name", "must not be empty".into()));
        }
        let vertices = shape_polygon(name, &spec)?;
        let shape = ConvexPolygon::from_convex_polyline_unmodified(
            vertices.iter().map(|p| Vec2::new(p.x, p.y)).collect(),
        )
        .ok_or_else(|| ferr(name, "shape", "degenerate polygon".into()))?;
        let radius = vertices.iter().map(|v| v.norm()).fold(0.0, f64::max);
        let is_static = path.is_static();
        Ok(Self {
            name: name.to_string(),
            spec,
            vertices,
            path: Arc::new(path),
            drives_kappa: drives_kappa.unwrap_or(!is_static),
            remesh,
            shape,
            radius,
            contact_law: None,
        })
    }

    /// The same instrument with its own contact law (e.g. Coulomb μ).
    pub fn with_contact_law(mut self, law: crate::contact::law::ContactLaw) -> Self {
        self.contact_law = Some(law);
        self
    }

    pub fn pose(&self, t: f64) -> Pose {
        self.path.pose(t)
    }

    /// World vertices at time t.
    pub fn world_vertices(&self, t: f64) -> Vec<Vector2<f64>> {
        let pose = self.pose(t);
        self.vertices.iter().map(|q| pose.apply(q)).collect()
    }

    /// Thesis Eq. 4.3 contact test in the local frame: the local point lies
    /// in (or on) one of the fan triangles (q_0, q_k, q_{k+1}), i.e. the
    /// signed areas of P q_0 q_k, P q_k q_{k+1}, P q_{k+1} q_0 are all ≥ −tol.
    pub fn contains_local(&self, q: &Vector2<f64>, tol_area: f64) -> bool {
        let v = &self.vertices;
        (1..v.len() - 1)
            .any(|k| super::geometry::point_in_triangle(q, &v[0], &v[k], &v[k + 1], tol_area))
    }

    /// Signed-area test of world point x at time t, with a bounding-circle
    /// broad phase.
    pub fn contains(&self, x: &Vector2<f64>, t: f64) -> bool {
        let pose = self.pose(t);
        let q = pose.inverse_apply(x);
        if q.norm() > self.radius * (1.0 + 1e-9) {
            return false;
        }
        self.contains_local(&q, 0.0)
    }

    /// Closest boundary point (local) to local point q, and the outward
    /// unit normal there (local): the nearest point over the polygon edges
    /// (exact; at a vertex the normal is the normalized sum of the two edge
    /// normals). [`Instrument::project_local_parry`] gives parry's projection,
    /// which agrees for points off the boundary but whose GJK iteration
    /// degenerates for points exactly on it, hence this exact version.
    pub fn project_local(&self, q: &Vector2<f64>) -> (Vector2<f64>, Vector2<f64>) {
        let v = &self.vertices;
        let n = v.len();
        let mut best = (f64::INFINITY, Vector2::zeros(), Vector2::zeros());
        for k in 0..n {
            let a = v[k];
            let b = v[(k + 1) % n];
            let (p, s) = super::geometry::closest_on_segment(q, &a, &b);
            let d = (p - q).norm();
            if d < best.0 - 1e-15 * self.radius {
                let e = b - a;
                let en = Vector2::new(e.y, -e.x).normalize();
                let normal = if s <= 0.0 {
                    let e0 = a - v[(k + n - 1) % n];
                    (Vector2::new(e0.y, -e0.x).normalize() + en).normalize()
                } else if s >= 1.0 {
                    let e2 = v[(k + 2) % n] - b;
                    (Vector2::new(e2.y, -e2.x).normalize() + en).normalize()
                } else {
                    en
                };
                best = (d, p, normal);
            }
        }
        (best.1, best.2)
    }

    /// Where the local segment q_prev → q_now (a node's motion relative to
    /// the instrument over one step) enters the polygon, with the outward
    /// normal of the entry edge (Cyrus–Beck clipping). None if q_prev is
    /// already inside or the segment misses the polygon.
    pub fn entry_point(
        &self,
        q_prev: &Vector2<f64>,
        q_now: &Vector2<f64>,
    ) -> Option<(Vector2<f64>, Vector2<f64>)> {
        let v = &self.vertices;
        let n = v.len();
        let d = q_now - q_prev;
        let mut s_in = f64::NEG_INFINITY;
        let mut s_out = f64::INFINITY;
        let mut edge = None;
        let mut outside = false;
        for k in 0..n {
            let e = v[(k + 1) % n] - v[k];
            let nk = Vector2::new(e.y, -e.x).normalize();
            let f0 = nk.dot(&(q_prev - v[k]));
            let dd = nk.dot(&d);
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
                    edge = Some(nk);
                }
            } else if sk < s_out {
                s_out = sk;
            }
        }
        if !outside || s_in > s_out || !(0.0..=1.0 + 1e-12).contains(&s_in) {
            return None;
        }
        edge.map(|nk| (q_prev + d * s_in.clamp(0.0, 1.0), nk))
    }

    /// parry's projection of local point q onto the boundary (solid = false).
    /// For points inside, parry 0.31 does not return the nearest boundary
    /// point (seen in tests), so [`Instrument::project_local`] is used.
    pub fn project_local_parry(&self, q: &Vector2<f64>) -> Vector2<f64> {
        let p = self.shape.project_local_point(Vec2::new(q.x, q.y), false);
        Vector2::new(p.point.x, p.point.y)
    }

    /// Broad phase (parry): the world AABB of the instrument at time t,
    /// (min, max).
    pub fn aabb(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        let pose = self.pose(t);
        self.aabb_at(&pose.p, pose.angle)
    }

    /// World AABB (min, max) at position p (m) and angle θ (rad).
    pub fn aabb_at(&self, p: &Vector2<f64>, angle: f64) -> (Vector2<f64>, Vector2<f64>) {
        use parry2d_f64::shape::Shape;
        let iso = parry2d_f64::math::Pose::new(Vec2::new(p.x, p.y), angle);
        let bb = self.shape.compute_aabb(&iso);
        (
            Vector2::new(bb.mins.x, bb.mins.y),
            Vector2::new(bb.maxs.x, bb.maxs.y),
        )
    }

    /// Penetration depth (m) of world point x at time t: distance to the
    /// boundary if inside, else 0.
    pub fn depth(&self, x: &Vector2<f64>, t: f64) -> f64 {
        if !self.contains(x, t) {
            return 0.0;
        }
        let q = self.pose(t).inverse_apply(x);
        let (pb, _) = self.project_local(&q);
        (pb - q).norm()
    }

    /// World position, velocity and acceleration of the local point q at t
    /// (rigid motion: ẋ = ṗ + θ̇ R' q, ẍ = −θ̇² R q on each linear piece).
    pub fn point_motion(&self, q: &Vector2<f64>, t: f64) -> [Vector2<f64>; 3] {
        let pose = self.pose(t);
        let rq = pose.rotation() * q;
        let perp = Vector2::new(-rq.y, rq.x);
        [
            pose.p + rq,
            pose.v + pose.omega * perp,
            -pose.omega * pose.omega * rq,
        ]
    }

    /// Description for summary.json.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "name": self.name,
            "shape": self.spec,
            "vertices_local": self.vertices.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>(),
            "path": self.path.waypoints,
            "drives_kappa": self.drives_kappa,
            "remesh": self.remesh,
            "static": self.path.is_static(),
        })
    }
}
