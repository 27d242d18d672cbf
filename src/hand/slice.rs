//! Cutting finger shapes by a plane, for 2D objects.
//!
//! A 2D object lies in a plane of the hand (the fingers' closing plane);
//! each finger collision shape, convex, meets that plane in a convex
//! polygon, which is the finger as the 2D object sees it. parry has no
//! plane cut, so: the shape as a convex polyhedron (box corners, the mesh
//! hull, cylinders and capsules tessellated with
//! [`SliceOptions::segments`] around their axis), every polyhedron edge
//! that crosses the plane gives a point `a + s (b − a)` with `s = d_a /
//! (d_a − d_b)` (`d` signed distances), vertices on the plane count as they
//! are, and the section is the 2D convex hull of those points in plane
//! coordinates. The section of a convex body is the hull of its edge
//! crossings, so this is exact for boxes and meshes; spheres are cut in
//! closed form (a circle of radius `sqrt(r² − d²)`, drawn with `segments`
//! vertices on it); tessellated cylinders and capsules are within a
//! relative `1 − cos(π / segments)` of the true section.
//!
//! Forces found on a polygon in the plane come back to the link as world
//! vectors through [`SlicePlane::vector_to_world`] and
//! [`SlicePlane::point_to_world`] (times the object's thickness, which the
//! 2D model carries).

use nalgebra::{Isometry3, Point2, Point3, Unit, Vector2, Vector3};

use super::model::CollisionShape;

/// A plane with an in-plane frame: origin, unit normal, and unit axes `u`,
/// `v = n × u` for plane coordinates `(u·(p − o), v·(p − o))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlicePlane {
    pub origin: Point3<f64>,
    pub normal: Unit<Vector3<f64>>,
    pub u: Unit<Vector3<f64>>,
    pub v: Unit<Vector3<f64>>,
}

impl SlicePlane {
    /// The plane through `origin` with normal `normal`; `u_hint` (projected
    /// into the plane) is the first in-plane axis. `None` if the normal is
    /// zero or `u_hint` is parallel to it.
    pub fn new(origin: Point3<f64>, normal: Vector3<f64>, u_hint: Vector3<f64>) -> Option<Self> {
        let n = Unit::try_new(normal, 1e-12)?;
        let u = Unit::try_new(u_hint - n.as_ref() * n.dot(&u_hint), 1e-9)?;
        let v = Unit::new_normalize(n.cross(&u));
        Some(SlicePlane {
            origin,
            normal: n,
            u,
            v,
        })
    }

    /// Signed distance of a point (positive on the normal's side).
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.normal.dot(&(p - self.origin))
    }

    /// Plane coordinates of a point (its projection).
    pub fn to_plane(&self, p: &Point3<f64>) -> Point2<f64> {
        let d = p - self.origin;
        Point2::new(self.u.dot(&d), self.v.dot(&d))
    }

    /// The world point of plane coordinates.
    pub fn point_to_world(&self, p: &Point2<f64>) -> Point3<f64> {
        self.origin + self.u.as_ref() * p.x + self.v.as_ref() * p.y
    }

    /// The world vector of an in-plane vector.
    pub fn vector_to_world(&self, w: &Vector2<f64>) -> Vector3<f64> {
        self.u.as_ref() * w.x + self.v.as_ref() * w.y
    }
}

/// Options of the cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceOptions {
    /// Vertices around a curved shape (sphere section, cylinder and capsule
    /// tessellation). Range 8..=4096; default 64 (relative error of
    /// cylinders 1 − cos(π/64) = 1.2e-3).
    pub segments: u32,
    /// Sections thinner than this (m) are "touching", not cut: `None`.
    /// Default 1e-9 m.
    pub min_width: f64,
}

impl Default for SliceOptions {
    fn default() -> Self {
        SliceOptions {
            segments: 64,
            min_width: 1e-9,
        }
    }
}

/// The shape as a convex polyhedron in its own frame (URDF conventions:
/// cylinders and capsules along z).
pub fn shape_polyhedron(
    shape: &CollisionShape,
    segments: u32,
) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    use parry3d_f64::shape::{Capsule, Cuboid, Cylinder};
    let from_parry = |(v, t): (Vec<parry3d_f64::math::Vector>, Vec<[u32; 3]>), y_to_z: bool| {
        let pts = v
            .iter()
            .map(|p| {
                if y_to_z {
                    // parry's axis is y; URDF's is z: (x, y, z) -> (x, -z, y)
                    Point3::new(p.x, -p.z, p.y)
                } else {
                    Point3::new(p.x, p.y, p.z)
                }
            })
            .collect();
        (pts, t)
    };
    let n = segments.max(8);
    match shape {
        CollisionShape::Box { size } => from_parry(
            Cuboid::new(parry3d_f64::math::Vector::new(
                size.x / 2.0,
                size.y / 2.0,
                size.z / 2.0,
            ))
            .to_trimesh(),
            false,
        ),
        CollisionShape::Cylinder { radius, length } => {
            from_parry(Cylinder::new(length / 2.0, *radius).to_trimesh(n), true)
        }
        CollisionShape::Capsule { radius, length } => from_parry(
            Capsule::new_y(length / 2.0, *radius).to_trimesh(n, n / 2),
            true,
        ),
        CollisionShape::Sphere { radius } => from_parry(
            parry3d_f64::shape::Ball::new(*radius).to_trimesh(n, n / 2),
            false,
        ),
        CollisionShape::Mesh {
            vertices,
            triangles,
            ..
        } => (vertices.clone(), triangles.clone()),
    }
}

/// The section of `shape` posed at `x_ws` (shape frame in the plane's
/// frame, usually the world) by `plane`: a counter-clockwise convex polygon
/// in plane coordinates, or `None` if the plane misses the shape or only
/// touches it.
pub fn slice_shape(
    shape: &CollisionShape,
    x_ws: &Isometry3<f64>,
    plane: &SlicePlane,
    options: &SliceOptions,
) -> Option<Vec<Point2<f64>>> {
    if let CollisionShape::Sphere { radius } = shape {
        let c = Point3::from(x_ws.translation.vector);
        let d = plane.distance(&c);
        if d.abs() >= *radius {
            return None;
        }
        let rho = (radius * radius - d * d).sqrt();
        if 2.0 * rho < options.min_width {
            return None;
        }
        let c2 = plane.to_plane(&c);
        let n = options.segments.max(8);
        return Some(
            (0..n)
                .map(|k| {
                    let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    c2 + Vector2::new(a.cos(), a.sin()) * rho
                })
                .collect(),
        );
    }
    let (verts, tris) = shape_polyhedron(shape, options.segments);
    let world: Vec<Point3<f64>> = verts.iter().map(|p| x_ws * p).collect();
    let dist: Vec<f64> = world.iter().map(|p| plane.distance(p)).collect();
    let scale = world
        .iter()
        .map(|p| (p - world[0]).norm())
        .fold(0.0, f64::max)
        .max(1e-30);
    let eps = 1e-12 * scale;
    let mut pts = Vec::new();
    for (i, p) in world.iter().enumerate() {
        if dist[i].abs() <= eps {
            pts.push(plane.to_plane(p));
        }
    }
    // Segments to cut: every vertex pair for small polyhedra (any chord of a
    // convex body lies in it, so this is exact whatever the triangulation),
    // the triangle edges for large ones.
    let n = world.len();
    let segments: Vec<(usize, usize)> = if n <= 300 {
        (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .collect()
    } else {
        tris.iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| (a as usize, b as usize))
            .collect()
    };
    {
        for (a, b) in segments {
            let (da, db) = (dist[a], dist[b]);
            if (da > eps && db < -eps) || (da < -eps && db > eps) {
                let s = da / (da - db);
                pts.push(plane.to_plane(&(world[a] + (world[b] - world[a]) * s)));
            }
        }
    }
    let hull = convex_hull_2d(&mut pts);
    if hull.len() < 3 || polygon_width(&hull) < options.min_width {
        return None;
    }
    Some(hull)
}

/// Counter-clockwise convex hull of `pts` (sorted in place), without
/// repeated or collinear vertices.
///
/// Andrew's monotone chain with the exact orientation sign (a point is
/// dropped when it is not strictly left of the chain), then a clean-up
/// pass that removes, one at a time, vertices lying within
/// `1e-10 · span` of the segment joining their neighbours, or on its
/// wrong side (rounding noise). A tolerance inside the chain itself would
/// be wrong: points on one polygon side, sorted by a coordinate that is
/// equal up to rounding, come in arbitrary order along that side, and a
/// tolerant test then drops a true corner as "collinear" with a point
/// lying beyond the previous one in the opposite direction.
pub fn convex_hull_2d(pts: &mut [Point2<f64>]) -> Vec<Point2<f64>> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    if pts.len() < 3 {
        return pts.to_vec();
    }
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let chain = |it: &mut dyn Iterator<Item = &Point2<f64>>| {
        let mut c: Vec<Point2<f64>> = Vec::new();
        for p in it {
            while c.len() >= 2 && cross(&c[c.len() - 2], &c[c.len() - 1], p) <= 0.0 {
                c.pop();
            }
            c.push(*p);
        }
        c.pop();
        c
    };
    let mut hull = chain(&mut pts.iter());
    hull.extend(chain(&mut pts.iter().rev()));
    let span = pts
        .iter()
        .map(|p| (p - pts[0]).norm())
        .fold(0.0, f64::max)
        .max(1e-300);
    let tol = 1e-10 * span;
    loop {
        let n = hull.len();
        if n < 3 {
            return hull;
        }
        let redundant = (0..n).find(|&i| {
            let (p, v, q) = (hull[(i + n - 1) % n], hull[i], hull[(i + 1) % n]);
            let e = q - p;
            let len = e.norm();
            (v - p).norm() <= tol || len <= tol || (v - p).perp(&e) / len <= tol
        });
        match redundant {
            Some(i) => {
                hull.remove(i);
            }
            None => return hull,
        }
    }
}

/// Signed area (m², positive counter-clockwise) of a polygon.
pub fn polygon_area(poly: &[Point2<f64>]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        / 2.0
}

/// The smallest width of a convex polygon (m): min over edges of the
/// largest distance of a vertex from the edge's line.
pub fn polygon_width(poly: &[Point2<f64>]) -> f64 {
    let n = poly.len();
    let mut w = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let e = b - a;
        let len = e.norm();
        if len == 0.0 {
            continue;
        }
        let far = poly
            .iter()
            .map(|p| ((p - a).perp(&e) / len).abs())
            .fold(0.0, f64::max);
        w = w.min(far);
    }
    w
}
