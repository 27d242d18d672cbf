//! Polygon outlines meshed by constrained Delaunay triangulation (spade).
//!
//! An [`Outline`] is a simple closed polygon in the reference configuration
//! (m). [`mesh_polygon`] triangulates its interior with linear triangles (the
//! elements of thesis Sec. 3.2, shape functions Eq. 3.8) by a constrained
//! Delaunay triangulation of the outline followed by Ruppert/Chew Delaunay
//! refinement (spade's `ConstrainedDelaunayTriangulation::refine`), which
//! inserts Steiner points until every triangle has its smallest angle at
//! least [`PolygonMeshOptions::min_angle_deg`] and its area at most
//! [`PolygonMeshOptions::max_area`].
//!
//! The angle criterion is enforced through the circumradius-to-shortest-edge
//! ratio `R / l_min = 1 / (2 sin θ_min)`: a triangle is refined while
//! `R / l_min > 1 / (2 sin θ_limit)`.
//!
//! # Sharp input corners
//!
//! An input corner whose interior angle is smaller than the angle limit can
//! not be improved without moving the outline, and for input angles below
//! about 60° Ruppert's algorithm may cascade. spade detects the triangles whose
//! shortest edge joins two Steiner points on the two segments of the same
//! input corner and leaves them alone, and splits such segments at
//! power-of-two distances from the corner (no "runaway encroachment"). So
//! the refinement terminates; triangles in the neighbourhood of such a corner
//! may stay below the angle limit. As a hard stop, the number of Steiner
//! points is capped by [`PolygonMeshOptions::max_nodes`]: reaching the cap is
//! reported as an error instead of returning a half-refined mesh.

use super::{Mesh, MeshError};
use nalgebra::Vector2;
use spade::{
    AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation,
};
use std::collections::HashSet;

/// A simple closed polygon: the outline of a 2D object (m).
///
/// Edge `i` runs from `points[i]` to `points[(i + 1) % n]`; the closing point
/// is not repeated. Built by [`Outline::new`], the outline is validated
/// (no self-intersection) and counter-clockwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    /// Polygon vertices (m), counter-clockwise, last point not repeated.
    pub points: Vec<Vector2<f64>>,
}

/// Relative tolerance (times the bounding-box size) below which two
/// consecutive points count as repeated.
const REPEAT_TOL: f64 = 1e-12;
/// Relative tolerance (times the bounding-box size squared) below which the
/// enclosed area counts as zero.
const AREA_TOL: f64 = 1e-12;

fn fmt_pt(p: &Vector2<f64>) -> String {
    format!("({}, {})", p.x, p.y)
}

/// Sign of the orientation determinant `(b − a) × (c − a)`: `+1` for a
/// left turn, `−1` for a right turn, `0` when the floating-point result is
/// within its rounding error bound (treated as collinear, i.e. the test errs
/// towards reporting touching/overlapping edges).
fn orient(a: &Vector2<f64>, b: &Vector2<f64>, c: &Vector2<f64>) -> i8 {
    let l = (b.x - a.x) * (c.y - a.y);
    let r = (b.y - a.y) * (c.x - a.x);
    let det = l - r;
    let bound = 1e-15 * (l.abs() + r.abs());
    if det > bound {
        1
    } else if det < -bound {
        -1
    } else {
        0
    }
}

/// `p` inside the axis-aligned box of segment `a b` (used for collinear `p`).
fn in_box(a: &Vector2<f64>, b: &Vector2<f64>, p: &Vector2<f64>) -> bool {
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

/// Closed segments `p1 p2` and `q1 q2` share at least one point.
fn segments_intersect(
    p1: &Vector2<f64>,
    p2: &Vector2<f64>,
    q1: &Vector2<f64>,
    q2: &Vector2<f64>,
) -> bool {
    let d1 = orient(q1, q2, p1);
    let d2 = orient(q1, q2, p2);
    let d3 = orient(p1, p2, q1);
    let d4 = orient(p1, p2, q2);
    if d1 * d2 < 0 && d3 * d4 < 0 {
        return true;
    }
    (d1 == 0 && in_box(q1, q2, p1))
        || (d2 == 0 && in_box(q1, q2, p2))
        || (d3 == 0 && in_box(p1, p2, q1))
        || (d4 == 0 && in_box(p1, p2, q2))
}

/// Shoelace formula `A = ½ Σ (x_i y_{i+1} − x_{i+1} y_i)`, positive when
/// counter-clockwise. Coordinates are taken relative to the first point to
/// limit cancellation.
fn signed_area(points: &[Vector2<f64>]) -> f64 {
    let n = points.len();
    if n == 0 {
        return 0.0;
    }
    let o = points[0];
    let mut s = 0.0;
    for i in 0..n {
        let a = points[i] - o;
        let b = points[(i + 1) % n] - o;
        s += a.x * b.y - b.x * a.y;
    }
    0.5 * s
}

/// Larger side of the bounding box of `points` (m).
fn bbox_size(points: &[Vector2<f64>]) -> f64 {
    let (lo, hi) = bbox(points);
    (hi.x - lo.x).max(hi.y - lo.y)
}

fn bbox(points: &[Vector2<f64>]) -> (Vector2<f64>, Vector2<f64>) {
    let mut lo = Vector2::repeat(f64::INFINITY);
    let mut hi = Vector2::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (lo, hi)
}

impl Outline {
    /// Validates a closed polygon and orients it counter-clockwise.
    ///
    /// `points` (m) are the vertices in order, the closing point not repeated.
    /// Rejected (with [`MeshError::Invalid`] naming the offending point or
    /// edges):
    /// - fewer than 3 points, non-finite coordinates;
    /// - repeated consecutive points (distance ≤ 1e-12 · bounding-box size,
    ///   including last vs. first);
    /// - zero area (all points within 1e-12 · size of one line, or
    ///   |shoelace area| ≤ 1e-12 · size²);
    /// - self-intersection: two non-adjacent edges sharing any point, or two
    ///   adjacent edges overlapping along a line (collinear overlaps count).
    ///   Edge `i` is `points[i] → points[(i+1) % n]`, numbered in the input
    ///   order. The sweep over x-sorted edges is O(n²) in the worst case.
    ///
    /// A clockwise input is reversed as `[p0, p_{n−1}, …, p1]` (the first
    /// point is kept first).
    pub fn new(points: Vec<Vector2<f64>>) -> Result<Outline, MeshError> {
        let n = points.len();
        if n < 3 {
            return Err(MeshError::Invalid(format!(
                "outline has {n} points, at least 3 expected for a closed polygon"
            )));
        }
        for (i, p) in points.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(MeshError::Invalid(format!(
                    "outline point {i} = {} is not finite",
                    fmt_pt(p)
                )));
            }
        }
        let size = bbox_size(&points);
        for i in 0..n {
            let j = (i + 1) % n;
            if (points[i] - points[j]).norm() <= REPEAT_TOL * size {
                return Err(MeshError::Invalid(format!(
                    "outline points {i} = {} and {j} = {} are repeated (consecutive points must differ by more than 1e-12 x the outline size {size:e} m; do not repeat the first point at the end)",
                    fmt_pt(&points[i]),
                    fmt_pt(&points[j])
                )));
            }
        }
        // all points on one line: zero area (reported as such rather than
        // as overlapping edges)
        let far = (1..n)
            .max_by(|&a, &b| {
                (points[a] - points[0])
                    .norm()
                    .total_cmp(&(points[b] - points[0]).norm())
            })
            .unwrap_or(1);
        let axis = points[far] - points[0];
        let width = points
            .iter()
            .map(|p| (axis.x * (p - points[0]).y - axis.y * (p - points[0]).x).abs() / axis.norm())
            .fold(0.0, f64::max);
        if width <= REPEAT_TOL * size {
            return Err(MeshError::Invalid(format!(
                "outline of {n} points encloses zero area (all points on one line); a closed polygon with non-zero area is expected"
            )));
        }
        if let Some((i, j)) = find_self_intersection(&points) {
            let e = |k: usize| {
                format!(
                    "edge {k} {} -> {}",
                    fmt_pt(&points[k]),
                    fmt_pt(&points[(k + 1) % n])
                )
            };
            return Err(MeshError::Invalid(format!(
                "outline is self-intersecting: {} and {} intersect (edge k joins points k and k+1)",
                e(i),
                e(j)
            )));
        }
        let area = signed_area(&points);
        if area.abs() <= AREA_TOL * size * size || area.is_nan() {
            return Err(MeshError::Invalid(format!(
                "outline of {n} points encloses zero area ({area:e} m^2); a closed polygon with non-zero area is expected"
            )));
        }
        let mut points = points;
        if area < 0.0 {
            points[1..].reverse();
        }
        Ok(Outline { points })
    }

    /// Same as [`Outline::new`] from `[x, y]` pairs (m).
    pub fn from_points(points: &[[f64; 2]]) -> Result<Outline, MeshError> {
        Outline::new(points.iter().map(|p| Vector2::new(p[0], p[1])).collect())
    }

    /// Rectangle `width × height` (m, both > 0 and finite) with its
    /// bottom-left corner at the origin: (0,0), (w,0), (w,h), (0,h).
    pub fn rectangle(width: f64, height: f64) -> Result<Outline, MeshError> {
        if !(width > 0.0 && height > 0.0 && width.is_finite() && height.is_finite()) {
            return Err(MeshError::Invalid(format!(
                "rectangle size must be positive and finite, got {width} x {height} m"
            )));
        }
        Outline::new(vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(width, 0.0),
            Vector2::new(width, height),
            Vector2::new(0.0, height),
        ])
    }

    /// Regular polygon inscribed in the circle of `radius` (m, > 0) about
    /// `center` (m): `n_segments` (≥ 3) vertices
    /// `c + r (cos 2πk/n, sin 2πk/n)`, `k = 0 … n−1`.
    ///
    /// Its area `(n/2) r² sin(2π/n) = π r² (1 − (2π²/3) n⁻² + O(n⁻⁴))`
    /// converges to `π r²` at second order in the segment length.
    pub fn circle(
        center: Vector2<f64>,
        radius: f64,
        n_segments: usize,
    ) -> Result<Outline, MeshError> {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(MeshError::Invalid(format!(
                "circle radius must be positive and finite, got {radius} m"
            )));
        }
        if n_segments < 3 {
            return Err(MeshError::Invalid(format!(
                "circle needs at least 3 segments, got {n_segments}"
            )));
        }
        let pts = (0..n_segments)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / n_segments as f64;
                center + radius * Vector2::new(t.cos(), t.sin())
            })
            .collect();
        Outline::new(pts)
    }

    /// Semicircle of `radius` (m, > 0) with its flat side on `y = 0` from
    /// `(0, 0)` to `(2r, 0)`, centre `(r, 0)`, dome up (the semicircular
    /// object of thesis Fig. 4.5). The arc is `n_segments` (≥ 2) chords with
    /// vertices `(r + r cos πk/n, r sin πk/n)`, `k = 0 … n`; the points are
    /// `(0,0)`, `(2r,0)`, then the arc counter-clockwise up to just before
    /// `(0,0)`. The ends are exactly on `y = 0`.
    pub fn semicircle(radius: f64, n_segments: usize) -> Result<Outline, MeshError> {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(MeshError::Invalid(format!(
                "semicircle radius must be positive and finite, got {radius} m"
            )));
        }
        if n_segments < 2 {
            return Err(MeshError::Invalid(format!(
                "semicircle needs at least 2 arc segments, got {n_segments}"
            )));
        }
        let mut pts = vec![Vector2::new(0.0, 0.0), Vector2::new(2.0 * radius, 0.0)];
        for k in 1..n_segments {
            let t = std::f64::consts::PI * k as f64 / n_segments as f64;
            pts.push(Vector2::new(radius + radius * t.cos(), radius * t.sin()));
        }
        Outline::new(pts)
    }

    /// Number of vertices (= number of edges).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Always false for a validated outline (kept for API symmetry).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Enclosed area (m²) by the shoelace formula
    /// `A = ½ Σ (x_i y_{i+1} − x_{i+1} y_i)`; positive for a validated
    /// (counter-clockwise) outline.
    pub fn area(&self) -> f64 {
        signed_area(&self.points)
    }

    /// Perimeter (m).
    pub fn perimeter(&self) -> f64 {
        let n = self.points.len();
        (0..n)
            .map(|i| (self.points[(i + 1) % n] - self.points[i]).norm())
            .sum()
    }

    /// Bounding box (min, max) of the vertices (m).
    pub fn bounding_box(&self) -> (Vector2<f64>, Vector2<f64>) {
        bbox(&self.points)
    }

    /// Whether `p` (m) lies inside the polygon or on its outline.
    ///
    /// A point within `1e-12 ·` size of an edge counts as inside; otherwise
    /// the crossing-number (even–odd) rule decides.
    pub fn contains(&self, p: &Vector2<f64>) -> bool {
        let n = self.points.len();
        let tol = 1e-12 * bbox_size(&self.points);
        if self.distance_to_boundary(p) <= tol {
            return true;
        }
        let mut inside = false;
        for i in 0..n {
            let a = self.points[i];
            let b = self.points[(i + 1) % n];
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Euclidean distance (m) from `p` to the nearest point of the outline.
    pub fn distance_to_boundary(&self, p: &Vector2<f64>) -> f64 {
        let n = self.points.len();
        (0..n)
            .map(|i| point_segment_distance(p, &self.points[i], &self.points[(i + 1) % n]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Interior angle (rad, in (0, 2π)) at vertex `i` of the
    /// counter-clockwise outline; angles > π are reflex corners.
    pub fn interior_angle(&self, i: usize) -> f64 {
        let n = self.points.len();
        let p = self.points[i % n];
        let prev = self.points[(i + n - 1) % n] - p;
        let next = self.points[(i + 1) % n] - p;
        // angle from `next` counter-clockwise to `prev`
        let a = (next.x * prev.y - next.y * prev.x).atan2(next.dot(&prev));
        if a <= 0.0 {
            a + std::f64::consts::TAU
        } else {
            a
        }
    }
}

fn point_segment_distance(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + t * ab)).norm()
}

/// First pair `(i, j)`, `i < j`, of intersecting edges, if any.
///
/// Non-adjacent edges may not share any point; adjacent edges (sharing a
/// vertex) may not overlap along a line. Edges are visited in order of their
/// smallest x so only pairs with overlapping x-ranges are tested.
fn find_self_intersection(points: &[Vector2<f64>]) -> Option<(usize, usize)> {
    let n = points.len();
    let seg = |k: usize| (points[k], points[(k + 1) % n]);
    let xmin = |k: usize| points[k].x.min(points[(k + 1) % n].x);
    let xmax = |k: usize| points[k].x.max(points[(k + 1) % n].x);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| xmin(a).total_cmp(&xmin(b)));
    let mut found: Option<(usize, usize)> = None;
    for (oi, &i) in order.iter().enumerate() {
        let xi = xmax(i);
        for &j in &order[oi + 1..] {
            if xmin(j) > xi {
                break;
            }
            let (a, b) = (i.min(j), i.max(j));
            let hit = if b == a + 1 || (a == 0 && b == n - 1) {
                // adjacent: shared vertex s, the other ends u (of one edge)
                // and w (of the other); overlap iff collinear and folding back
                let (u, s, w) = if b == a + 1 {
                    (points[a], points[b], points[(b + 1) % n])
                } else {
                    (points[n - 1], points[0], points[1])
                };
                orient(&u, &s, &w) == 0 && (u - s).dot(&(w - s)) > 0.0
            } else {
                let (p1, p2) = seg(a);
                let (q1, q2) = seg(b);
                segments_intersect(&p1, &p2, &q1, &q2)
            };
            if hit && found.is_none_or(|f| (a, b) < f) {
                found = Some((a, b));
            }
        }
    }
    found
}

/// Options of [`mesh_polygon`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PolygonMeshOptions {
    /// Largest allowed triangle area (m²), `> 0` and finite; `None` (default)
    /// = no area limit (triangles are then only as small as the angle limit
    /// and the outline's features require).
    pub max_area: Option<f64>,
    /// Smallest allowed triangle angle (degrees), range `(0, 33]`, default
    /// 25. Above 30° the refinement may need many more points; triangles at
    /// input corners sharper than this limit may stay below it (module docs).
    pub min_angle_deg: f64,
    /// Longest boundary segment (m), `> 0` and finite; if given, outline
    /// edges longer than this are split into `ceil(L / max_edge)` equal parts
    /// before triangulation (interior edges are not bounded by it). `None`
    /// (default) = no pre-splitting.
    pub max_edge: Option<f64>,
    /// Cap on the number of mesh nodes (outline + Steiner points), `≥ 3`,
    /// default 1 000 000. Refinement that would exceed it is an error; this
    /// also guarantees termination.
    pub max_nodes: usize,
}

impl Default for PolygonMeshOptions {
    fn default() -> Self {
        Self {
            max_area: None,
            min_angle_deg: 25.0,
            max_edge: None,
            max_nodes: 1_000_000,
        }
    }
}

impl PolygonMeshOptions {
    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), MeshError> {
        if let Some(a) = self.max_area {
            if !(a > 0.0 && a.is_finite()) {
                return Err(MeshError::Invalid(format!(
                    "polygon mesh option max_area = {a} m^2: expected a positive finite area or none"
                )));
            }
        }
        let t = self.min_angle_deg;
        if !(t > 0.0 && t <= 33.0) {
            return Err(MeshError::Invalid(format!(
                "polygon mesh option min_angle_deg = {t}: expected a value in (0, 33] degrees"
            )));
        }
        if let Some(h) = self.max_edge {
            if !(h > 0.0 && h.is_finite()) {
                return Err(MeshError::Invalid(format!(
                    "polygon mesh option max_edge = {h} m: expected a positive finite length or none"
                )));
            }
        }
        if self.max_nodes < 3 {
            return Err(MeshError::Invalid(format!(
                "polygon mesh option max_nodes = {}: expected at least 3",
                self.max_nodes
            )));
        }
        Ok(())
    }
}

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

/// Outline vertices with edges longer than `max_edge` split evenly.
fn boundary_points(
    outline: &Outline,
    max_edge: Option<f64>,
    max_nodes: usize,
) -> Result<Vec<Vector2<f64>>, MeshError> {
    let pts = &outline.points;
    let n = pts.len();
    let Some(h) = max_edge else {
        return Ok(pts.clone());
    };
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let a = pts[i];
        let b = pts[(i + 1) % n];
        out.push(a);
        let k = ((b - a).norm() / h).ceil();
        let k = if k > max_nodes as f64 {
            max_nodes + 1
        } else if k > 1.0 {
            k as usize
        } else {
            1
        };
        if out.len() + k > max_nodes {
            return Err(MeshError::Invalid(format!(
                "splitting the outline edges by max_edge = {h:e} m gives more than max_nodes = {max_nodes} boundary points"
            )));
        }
        for s in 1..k {
            let t = s as f64 / k as f64;
            out.push(a + (b - a) * t);
        }
    }
    Ok(out)
}

/// Triangulates the interior of `outline` (m) into quality triangles.
///
/// Steps: re-validate the outline (its field is public); split long boundary
/// edges (`max_edge`); constrained Delaunay triangulation of the outline
/// (spade); Delaunay refinement with the angle limit
/// `R / l_min ≤ 1 / (2 sin θ_min)` and the area limit, outer faces excluded;
/// faces still above `max_area` (possible in rare configurations) get their
/// centroid inserted and are refined again. Only the triangles inside the
/// outline are kept, each counter-clockwise (positive signed area, thesis
/// `Δ` of Eq. 3.8), and the result is checked by [`Mesh::new`].
///
/// Node ids: the (possibly subdivided) outline points come first, in outline
/// order, followed by the Steiner points. Node sets: `boundary` (all nodes on
/// the outline), `bottom` / `top` (nodes with `y` within `1e-9 ·` outline
/// size of the minimum / maximum `y` of the outline).
///
/// The triangulation covers the outline exactly: Steiner points on boundary
/// edges are convex combinations of the edge ends, so the meshed area equals
/// the shoelace area up to rounding.
pub fn mesh_polygon(outline: &Outline, opts: &PolygonMeshOptions) -> Result<Mesh<2>, MeshError> {
    opts.validate()?;
    let outline = Outline::new(outline.points.clone())?;
    let area = outline.area();
    let size = bbox_size(&outline.points);

    let bpts = boundary_points(&outline, opts.max_edge, opts.max_nodes)?;
    let m = bpts.len();
    if m > opts.max_nodes {
        return Err(MeshError::Invalid(format!(
            "outline has {m} points, more than max_nodes = {}",
            opts.max_nodes
        )));
    }
    if let Some(amax) = opts.max_area {
        // an equilateral-ish mesh of triangles of area ≤ amax has about
        // A / (2 amax) or more vertices
        let expected = area / (2.0 * amax);
        if expected > opts.max_nodes as f64 {
            return Err(MeshError::Invalid(format!(
                "max_area = {amax:e} m^2 on an outline of area {area:e} m^2 needs at least ~{expected:.0} nodes, more than max_nodes = {}",
                opts.max_nodes
            )));
        }
    }

    let vertices: Vec<Point2<f64>> = bpts.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let edges: Vec<[usize; 2]> = (0..m).map(|i| [i, (i + 1) % m]).collect();
    let mut conflicts = Vec::new();
    let mut cdt = Cdt::try_bulk_load_cdt(vertices, edges, |e| conflicts.push(e)).map_err(|e| {
        MeshError::Invalid(format!(
            "outline coordinates not accepted by the triangulator ({e:?}); coordinates must be 0 or of magnitude in [1e-32, 1e32] m"
        ))
    })?;
    if !conflicts.is_empty() || cdt.num_vertices() != m {
        return Err(MeshError::Invalid(format!(
            "outline boundary edges {conflicts:?} conflict in the triangulator ({} of {m} boundary points kept); the outline is nearly self-touching",
            cdt.num_vertices()
        )));
    }

    let excluded = refine(&mut cdt, opts, m)?;

    // Collect inner triangles; compact the node numbering to used vertices.
    let mut new_id = vec![usize::MAX; cdt.num_vertices()];
    let mut nodes: Vec<Vector2<f64>> = Vec::with_capacity(cdt.num_vertices());
    // outline points first (all of them are used by some inner triangle)
    let mut tris: Vec<[usize; 3]> = Vec::new();
    for face in cdt.inner_faces() {
        if excluded.contains(&face.fix()) {
            continue;
        }
        let v = face.vertices();
        tris.push([v[0].fix().index(), v[1].fix().index(), v[2].fix().index()]);
    }
    let mut used = vec![false; cdt.num_vertices()];
    for t in &tris {
        for &v in t {
            used[v] = true;
        }
    }
    for (i, v) in cdt.vertices().enumerate() {
        debug_assert_eq!(v.fix().index(), i);
        if used[i] {
            new_id[i] = nodes.len();
            let p = v.position();
            nodes.push(Vector2::new(p.x, p.y));
        }
    }
    if used[..m].iter().any(|u| !u) {
        return Err(MeshError::Invalid(
            "triangulation lost an outline point (internal error in polygon meshing)".into(),
        ));
    }
    let elements: Vec<usize> = tris.iter().flat_map(|t| t.map(|v| new_id[v])).collect();

    let mut boundary = Vec::new();
    for e in cdt.undirected_edges() {
        if e.is_constraint_edge() {
            for v in e.vertices() {
                boundary.push(new_id[v.fix().index()]);
            }
        }
    }
    let mut mesh = Mesh::new(nodes, elements)?;
    let (lo, hi) = outline.bounding_box();
    let tol = 1e-9 * size;
    mesh.set_node_set("boundary", boundary);
    mesh.set_node_set("bottom", mesh.nodes_where(1, lo.y, tol));
    mesh.set_node_set("top", mesh.nodes_where(1, hi.y, tol));
    Ok(mesh)
}

/// Runs spade's refinement (plus centroid insertion for faces left above
/// `max_area`) and returns the faces outside the outline.
fn refine(
    cdt: &mut Cdt,
    opts: &PolygonMeshOptions,
    m: usize,
) -> Result<HashSet<spade::handles::FixedFaceHandle<spade::handles::InnerTag>>, MeshError> {
    const ROUNDS: usize = 8;
    for round in 0..ROUNDS {
        let n0 = cdt.num_vertices();
        let budget = opts.max_nodes.saturating_sub(n0);
        let mut params = RefinementParameters::<f64>::new()
            .with_angle_limit(AngleLimit::from_deg(opts.min_angle_deg))
            .exclude_outer_faces(true)
            .with_max_additional_vertices(budget);
        if let Some(a) = opts.max_area {
            params = params.with_max_allowed_area(a);
        }
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| cdt.refine(params)))
            .map_err(|_| {
                MeshError::Invalid(format!(
                    "Delaunay refinement of the {m}-point outline failed (loss of floating-point precision); try a larger max_area or a smaller min_angle_deg"
                ))
            })?;
        if !result.refinement_complete {
            return Err(MeshError::Invalid(format!(
                "Delaunay refinement reached max_nodes = {} before meeting min_angle_deg = {} and max_area = {:?} m^2; raise max_nodes, raise max_area or lower min_angle_deg",
                opts.max_nodes, opts.min_angle_deg, opts.max_area
            )));
        }
        let excluded: HashSet<_> = result.excluded_faces.into_iter().collect();
        let Some(amax) = opts.max_area else {
            return Ok(excluded);
        };
        let big: Vec<Point2<f64>> = cdt
            .inner_faces()
            .filter(|f| !excluded.contains(&f.fix()) && f.area() > amax)
            .map(|f| {
                let [a, b, c] = f.positions();
                Point2::new((a.x + b.x + c.x) / 3.0, (a.y + b.y + c.y) / 3.0)
            })
            .collect();
        if big.is_empty() {
            return Ok(excluded);
        }
        if round + 1 == ROUNDS || cdt.num_vertices() + big.len() > opts.max_nodes {
            break;
        }
        for p in big {
            cdt.insert(p).map_err(|e| {
                MeshError::Invalid(format!("could not insert a refinement point: {e:?}"))
            })?;
        }
    }
    Err(MeshError::Invalid(format!(
        "Delaunay refinement could not bring every triangle below max_area = {:?} m^2 within max_nodes = {}",
        opts.max_area, opts.max_nodes
    )))
}
