//! Integration tests of `mesh::polygon`: outline validation and quality
//! meshing of closed polygons (constrained Delaunay + refinement).

use nalgebra::Vector2;
use rheograsp::mesh::polygon::{mesh_polygon, Outline, PolygonMeshOptions};
use rheograsp::mesh::{Mesh, MeshError};
use std::collections::HashMap;
use std::f64::consts::PI;

type V = Vector2<f64>;

fn v(x: f64, y: f64) -> V {
    V::new(x, y)
}

/// Independent shoelace area of a closed polygon (signed, CCW positive).
fn shoelace(p: &[V]) -> f64 {
    let n = p.len();
    0.5 * (0..n)
        .map(|i| p[i].x * p[(i + 1) % n].y - p[(i + 1) % n].x * p[i].y)
        .sum::<f64>()
}

fn tri_area(x: &[V]) -> f64 {
    0.5 * ((x[1] - x[0]).x * (x[2] - x[0]).y - (x[1] - x[0]).y * (x[2] - x[0]).x)
}

/// Interior angles (degrees) at the three vertices.
fn tri_angles(x: &[V]) -> [f64; 3] {
    let mut a = [0.0; 3];
    for i in 0..3 {
        a[i] = (x[(i + 1) % 3] - x[i])
            .angle(&(x[(i + 2) % 3] - x[i]))
            .to_degrees();
    }
    a
}

fn dist_seg(p: &V, a: &V, b: &V) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + t * ab)).norm()
}

/// Interior angle (degrees) of a CCW polygon at vertex i, by the turn angle.
fn corner_angle_deg(p: &[V], i: usize) -> f64 {
    let n = p.len();
    let d_in = p[i] - p[(i + n - 1) % n];
    let d_out = p[(i + 1) % n] - p[i];
    let turn = (d_in.x * d_out.y - d_in.y * d_out.x).atan2(d_in.dot(&d_out));
    180.0 - turn.to_degrees()
}

/// Edges used by exactly one triangle, as (a, b) in the triangle's CCW order.
fn mesh_boundary_edges(mesh: &Mesh<2>) -> Vec<(usize, usize)> {
    let mut count: HashMap<(usize, usize), usize> = HashMap::new();
    let mut directed = Vec::new();
    for t in mesh.element_iter() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_default() += 1;
            directed.push((a, b));
        }
    }
    for (&e, &c) in &count {
        assert!(c <= 2, "edge {e:?} used by {c} triangles");
    }
    directed
        .into_iter()
        .filter(|&(a, b)| count[&(a.min(b), a.max(b))] == 1)
        .collect()
}

/// All quality and conformity invariants of a mesh of `outline`.
fn check_mesh(outline: &Outline, opts: &PolygonMeshOptions, mesh: &Mesh<2>) {
    let pts = &outline.points;
    let n = pts.len();
    let (lo, hi) = (
        pts.iter().fold(v(f64::MAX, f64::MAX), |a, p| a.inf(p)),
        pts.iter().fold(v(f64::MIN, f64::MIN), |a, p| a.sup(p)),
    );
    let size = (hi - lo).max();
    let a_ref = shoelace(pts);
    assert!(a_ref > 0.0, "outline must be CCW after Outline::new");

    // 1. area and orientation
    let mut sum = 0.0;
    for e in 0..mesh.n_elements() {
        let x = mesh.element_positions(e);
        let a = tri_area(&x);
        assert!(a > 0.0, "triangle {e} not CCW: area {a:e}");
        sum += a;
        if let Some(amax) = opts.max_area {
            assert!(
                a <= amax * (1.0 + 1e-12),
                "triangle {e} area {a:e} > max_area {amax:e}"
            );
        }
    }
    assert!(
        ((sum - a_ref) / a_ref).abs() < 1e-12,
        "meshed area {sum:e} vs shoelace {a_ref:e}"
    );

    // 2. minimum angle, except at input corners sharper than the limit:
    // triangles touching such a corner, or whose shortest edge joins the two
    // outline edges meeting there.
    let lim = opts.min_angle_deg;
    let tol = 1e-10 * size;
    let sharp: Vec<usize> = (0..n).filter(|&i| corner_angle_deg(pts, i) < lim).collect();
    for e in 0..mesh.n_elements() {
        let x = mesh.element_positions(e);
        let ang = tri_angles(&x);
        let (k, amin) = ang
            .iter()
            .copied()
            .enumerate()
            .fold((0, f64::MAX), |b, (i, a)| if a < b.1 { (i, a) } else { b });
        if amin >= lim - 1e-9 {
            continue;
        }
        let (p, q) = (x[(k + 1) % 3], x[(k + 2) % 3]);
        let excused = sharp.iter().any(|&c| {
            let touches = x.iter().any(|y| (y - pts[c]).norm() <= tol);
            let prev = pts[(c + n - 1) % n];
            let next = pts[(c + 1) % n];
            let on_prev = |y: &V| dist_seg(y, &prev, &pts[c]) <= tol;
            let on_next = |y: &V| dist_seg(y, &pts[c], &next) <= tol;
            touches || (on_prev(&p) && on_next(&q)) || (on_next(&p) && on_prev(&q))
        });
        assert!(
            excused,
            "triangle {e} {x:?} has minimum angle {amin:.3} deg < {lim} deg away from sharp corners"
        );
    }

    // 3. mesh boundary = outline (subdivided): every boundary edge lies on one
    // outline edge, traversed in the outline's direction, and per outline
    // edge the pieces add up to its length.
    let bedges = mesh_boundary_edges(mesh);
    let mut covered = vec![0.0; n];
    for &(a, b) in &bedges {
        let (pa, pb) = (mesh.nodes[a], mesh.nodes[b]);
        let host = (0..n).find(|&i| {
            let (s, t) = (pts[i], pts[(i + 1) % n]);
            dist_seg(&pa, &s, &t) <= tol
                && dist_seg(&pb, &s, &t) <= tol
                && (pb - pa).dot(&(t - s)) > 0.0
        });
        let i =
            host.unwrap_or_else(|| panic!("boundary edge {pa:?} -> {pb:?} is not on the outline"));
        covered[i] += (pb - pa).norm();
        if let Some(h) = opts.max_edge {
            assert!(
                (pb - pa).norm() <= h * (1.0 + 1e-12),
                "boundary edge longer than max_edge"
            );
        }
    }
    for i in 0..n {
        let len = (pts[(i + 1) % n] - pts[i]).norm();
        assert!(
            (covered[i] - len).abs() <= 1e-12 * len,
            "outline edge {i}: covered {:e} of {len:e} m",
            covered[i]
        );
    }

    // 4. node sets
    let mut bnodes: Vec<usize> = bedges.iter().flat_map(|&(a, b)| [a, b]).collect();
    bnodes.sort_unstable();
    bnodes.dedup();
    assert_eq!(mesh.node_set("boundary"), bnodes.as_slice());
    for (i, p) in mesh.nodes.iter().enumerate() {
        let d = (0..n)
            .map(|k| dist_seg(p, &pts[k], &pts[(k + 1) % n]))
            .fold(f64::MAX, f64::min);
        assert_eq!(
            d <= tol,
            bnodes.binary_search(&i).is_ok(),
            "node {i} {p:?}: distance to outline {d:e} vs boundary set membership"
        );
    }
    let want_bottom: Vec<usize> = (0..mesh.n_nodes())
        .filter(|&i| (mesh.nodes[i].y - lo.y).abs() <= 1e-9 * size)
        .collect();
    let want_top: Vec<usize> = (0..mesh.n_nodes())
        .filter(|&i| (mesh.nodes[i].y - hi.y).abs() <= 1e-9 * size)
        .collect();
    assert_eq!(mesh.node_set("bottom"), want_bottom.as_slice());
    assert_eq!(mesh.node_set("top"), want_top.as_slice());
    assert!(!want_bottom.is_empty() && !want_top.is_empty());

    // 5. every triangle inside the outline
    for e in 0..mesh.n_elements() {
        let x = mesh.element_positions(e);
        let c = (x[0] + x[1] + x[2]) / 3.0;
        assert!(outline.contains(&c), "triangle {e} centroid {c:?} outside");
    }
}

fn opts(min_angle_deg: f64, max_area: Option<f64>) -> PolygonMeshOptions {
    PolygonMeshOptions {
        min_angle_deg,
        max_area,
        ..Default::default()
    }
}

fn l_shape() -> Outline {
    // 2 x 2 square minus its top-right 1 x 1 quarter (0.1 m units below)
    Outline::from_points(&[
        [0.0, 0.0],
        [0.2, 0.0],
        [0.2, 0.1],
        [0.1, 0.1],
        [0.1, 0.2],
        [0.0, 0.2],
    ])
    .unwrap()
}

#[test]
fn rectangle_area_angles_boundary() {
    let (w, h) = (0.04, 0.02);
    let o = Outline::rectangle(w, h).unwrap();
    assert!((o.area() - w * h).abs() < 1e-15);
    for (lim, amax) in [
        (20.0, Some(2e-5)),
        (25.0, Some(1e-5)),
        (30.0, None),
        (33.0, Some(4e-6)),
    ] {
        let op = opts(lim, amax);
        let m = mesh_polygon(&o, &op).unwrap();
        check_mesh(&o, &op, &m);
        assert!(((m.measure() - w * h) / (w * h)).abs() < 1e-12);
        if let Some(a) = amax {
            assert!(
                m.n_elements() as f64 >= w * h / a,
                "too few triangles for max_area"
            );
        }
    }
}

#[test]
fn max_area_controls_size() {
    let o = Outline::rectangle(1.0, 1.0).unwrap();
    let coarse = mesh_polygon(&o, &opts(25.0, Some(0.01))).unwrap();
    let fine = mesh_polygon(&o, &opts(25.0, Some(0.0025))).unwrap();
    check_mesh(&o, &opts(25.0, Some(0.01)), &coarse);
    check_mesh(&o, &opts(25.0, Some(0.0025)), &fine);
    assert!(coarse.n_elements() >= 100);
    assert!(fine.n_elements() >= 400);
    assert!(fine.n_elements() > 3 * coarse.n_elements());
}

#[test]
fn l_shape_nonconvex_inside_only() {
    let o = l_shape();
    let exact = 0.2 * 0.2 - 0.1 * 0.1;
    assert!((o.area() - exact).abs() < 1e-15);
    for op in [
        opts(25.0, None),
        opts(30.0, Some(2e-4)),
        opts(33.0, Some(5e-5)),
    ] {
        let m = mesh_polygon(&o, &op).unwrap();
        check_mesh(&o, &op, &m);
        assert!(((m.measure() - exact) / exact).abs() < 1e-12);
        for e in 0..m.n_elements() {
            let x = m.element_positions(e);
            let c = (x[0] + x[1] + x[2]) / 3.0;
            // closed-form membership of the L, independent of `contains`
            let in_l = (c.x > 0.0 && c.x < 0.2 && c.y > 0.0 && c.y < 0.1)
                || (c.x > 0.0 && c.x < 0.1 && c.y > 0.0 && c.y < 0.2);
            assert!(in_l, "centroid {c:?} outside the L");
            assert!(o.contains(&c));
        }
    }
    // a triangulation of the convex hull would contain the missing quarter
    assert!(!o.contains(&v(0.15, 0.15)));
}

#[test]
fn semicircle_geometry_and_mesh() {
    let (r, n) = (0.03, 32);
    let o = Outline::semicircle(r, n).unwrap();
    assert_eq!(o.points.len(), n + 1);
    assert_eq!(o.points[0], v(0.0, 0.0));
    assert_eq!(o.points[1], v(2.0 * r, 0.0));
    for p in &o.points {
        assert!(((p - v(r, 0.0)).norm() - r).abs() < 1e-15 || p.y == 0.0);
        assert!(p.y >= 0.0);
    }
    // n chord triangles from the centre, each of angle pi/n
    let exact = 0.5 * n as f64 * r * r * (PI / n as f64).sin();
    assert!(((o.area() - exact) / exact).abs() < 1e-13);
    let op = PolygonMeshOptions {
        max_area: Some(4e-6),
        min_angle_deg: 28.0,
        max_edge: Some(0.004),
        ..Default::default()
    };
    let m = mesh_polygon(&o, &op).unwrap();
    check_mesh(&o, &op, &m);
    // flat side: bottom nodes are exactly the nodes on y = 0, spanning [0, 2r]
    let bottom = m.node_set("bottom");
    assert!(bottom.iter().all(|&i| m.nodes[i].y == 0.0));
    // 2r / max_edge = 15 pieces at least, so 16 nodes at least
    assert!(bottom.len() >= 16);
    // top: the apex (r, r) for even n
    let top = m.node_set("top");
    assert_eq!(top.len(), 1);
    assert!((m.nodes[top[0]] - v(r, r)).norm() < 1e-15);
}

#[test]
fn circle_area_converges_second_order() {
    let (c, r) = (v(0.01, -0.02), 0.05);
    let ns = [16usize, 32, 64, 128];
    let mut errs = Vec::new();
    for &n in &ns {
        let o = Outline::circle(c, r, n).unwrap();
        let op = opts(25.0, Some(r * r / 20.0));
        let m = mesh_polygon(&o, &op).unwrap();
        check_mesh(&o, &op, &m);
        let polygon = 0.5 * n as f64 * r * r * (2.0 * PI / n as f64).sin();
        assert!(((m.measure() - polygon) / polygon).abs() < 1e-12);
        errs.push(PI * r * r - m.measure());
    }
    for k in 1..errs.len() {
        assert!(errs[k] > 0.0);
        let order = (errs[k - 1] / errs[k]).log2();
        assert!(
            (order - 2.0).abs() < 0.02,
            "observed order {order} between n = {} and {}",
            ns[k - 1],
            ns[k]
        );
    }
}

#[test]
fn sharp_corners_terminate() {
    // thin wedges: corner angles far below the angle limit
    for deg in [20.0f64, 10.0, 3.0, 1.0] {
        let t = deg.to_radians();
        let o = Outline::new(vec![
            v(0.0, 0.0),
            v(0.1, 0.0),
            v(0.1 * t.cos(), 0.1 * t.sin()),
        ])
        .unwrap();
        for op in [opts(30.0, None), opts(25.0, Some(1e-5))] {
            let m = mesh_polygon(&o, &op).unwrap();
            check_mesh(&o, &op, &m);
        }
    }
    // a star with sharp tips and reflex inner corners
    let pts: Vec<V> = (0..10)
        .map(|k| {
            let rr = if k % 2 == 0 { 1.0 } else { 0.3 };
            let t = PI * k as f64 / 5.0;
            v(rr * t.cos(), rr * t.sin())
        })
        .collect();
    let o = Outline::new(pts).unwrap();
    let op = opts(30.0, Some(0.005));
    let m = mesh_polygon(&o, &op).unwrap();
    check_mesh(&o, &op, &m);
}

#[test]
fn max_edge_splits_boundary() {
    let o = Outline::rectangle(0.07, 0.01).unwrap();
    let op = PolygonMeshOptions {
        max_edge: Some(0.01),
        ..Default::default()
    };
    let m = mesh_polygon(&o, &op).unwrap();
    check_mesh(&o, &op, &m);
    // the bottom edge of 0.07 m needs at least 7 pieces
    assert!(m.node_set("bottom").len() >= 8);
    // a slanted outline: pre-split points are not exactly on the line
    let o = Outline::from_points(&[[0.0, 0.0], [0.3, 0.1], [0.13, 0.37]]).unwrap();
    let op = PolygonMeshOptions {
        max_edge: Some(0.013),
        max_area: Some(2e-4),
        ..Default::default()
    };
    let m = mesh_polygon(&o, &op).unwrap();
    check_mesh(&o, &op, &m);
}

#[test]
fn clockwise_input_is_reversed() {
    let cw = vec![v(0.0, 0.0), v(0.0, 1.0), v(2.0, 1.0), v(2.0, 0.0)];
    assert!(shoelace(&cw) < 0.0);
    let o = Outline::new(cw.clone()).unwrap();
    assert_eq!(o.points[0], cw[0]);
    assert!((o.area() - 2.0).abs() < 1e-15);
    assert!((shoelace(&o.points) - 2.0).abs() < 1e-15);
    let mut same: Vec<V> = o.points.clone();
    same.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let mut orig = cw;
    orig.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    assert_eq!(same, orig);
}

fn invalid_msg(r: Result<Outline, MeshError>) -> String {
    match r {
        Err(MeshError::Invalid(s)) => s,
        other => panic!("expected MeshError::Invalid, got {other:?}"),
    }
}

#[test]
fn bow_tie_rejected_with_edges_named() {
    // edges 0: (0,0)->(1,1) and 2: (1,0)->(0,1) cross at (0.5, 0.5)
    let msg = invalid_msg(Outline::from_points(&[
        [0.0, 0.0],
        [1.0, 1.0],
        [1.0, 0.0],
        [0.0, 1.0],
    ]));
    assert!(msg.contains("edge 0 (0, 0) -> (1, 1)"), "{msg}");
    assert!(msg.contains("edge 2 (1, 0) -> (0, 1)"), "{msg}");
    assert!(msg.contains("self-intersecting"), "{msg}");

    // figure eight with a vertex touching a non-adjacent edge: point 3
    // (1, 0) lies on edge 0 (0,0)->(2,0)
    let msg = invalid_msg(Outline::from_points(&[
        [0.0, 0.0],
        [2.0, 0.0],
        [2.0, 1.0],
        [1.0, 0.0],
        [0.0, 1.0],
    ]));
    assert!(msg.contains("edge 0 ") && msg.contains("edge 2 "), "{msg}");

    // collinear overlap of adjacent edges (a spike folding back on itself)
    let msg = invalid_msg(Outline::from_points(&[
        [0.0, 0.0],
        [2.0, 0.0],
        [2.0, 2.0],
        [2.0, 1.0],
        [1.0, 1.5],
    ]));
    assert!(msg.contains("edge 1 ") && msg.contains("edge 2 "), "{msg}");
}

#[test]
fn degenerate_outlines_rejected() {
    let msg = invalid_msg(Outline::from_points(&[[0.0, 0.0], [1.0, 0.0]]));
    assert!(msg.contains("2 points"), "{msg}");
    assert!(Outline::new(vec![]).is_err());
    let msg = invalid_msg(Outline::from_points(&[
        [0.0, 0.0],
        [1.0, 0.0],
        [1.0, 0.0],
        [0.0, 1.0],
    ]));
    assert!(
        msg.contains("points 1") && msg.contains("repeated"),
        "{msg}"
    );
    // closing point repeated
    let msg = invalid_msg(Outline::from_points(&[
        [0.0, 0.0],
        [1.0, 0.0],
        [0.0, 1.0],
        [0.0, 0.0],
    ]));
    assert!(msg.contains("repeated"), "{msg}");
    let msg = invalid_msg(Outline::from_points(&[[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]]));
    assert!(msg.contains("zero area"), "{msg}");
    let msg = invalid_msg(Outline::from_points(&[
        [0.0, 0.0],
        [1.0, f64::NAN],
        [0.0, 1.0],
    ]));
    assert!(msg.contains("point 1"), "{msg}");
    assert!(Outline::rectangle(0.0, 1.0).is_err());
    assert!(Outline::circle(v(0.0, 0.0), 1.0, 2).is_err());
    assert!(Outline::circle(v(0.0, 0.0), -1.0, 8).is_err());
    assert!(Outline::semicircle(1.0, 1).is_err());
    // an outline built by hand bypassing `new` is re-validated by the mesher
    let bad = Outline {
        points: vec![v(0.0, 0.0), v(1.0, 1.0), v(1.0, 0.0), v(0.0, 1.0)],
    };
    assert!(mesh_polygon(&bad, &PolygonMeshOptions::default()).is_err());
}

#[test]
fn options_validated() {
    let d = PolygonMeshOptions::default();
    assert_eq!(d.min_angle_deg, 25.0);
    assert!(d.max_area.is_none() && d.max_edge.is_none());
    assert!(d.validate().is_ok());
    let o = Outline::rectangle(1.0, 1.0).unwrap();
    for bad in [
        opts(0.0, None),
        opts(33.5, None),
        opts(f64::NAN, None),
        opts(25.0, Some(0.0)),
        opts(25.0, Some(-1.0)),
        opts(25.0, Some(f64::INFINITY)),
        PolygonMeshOptions {
            max_edge: Some(0.0),
            ..Default::default()
        },
        PolygonMeshOptions {
            max_nodes: 2,
            ..Default::default()
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
        assert!(mesh_polygon(&o, &bad).is_err());
    }
    assert!(opts(33.0, None).validate().is_ok());
    // node budget too small for the requested area: error, not a hang
    let tight = PolygonMeshOptions {
        max_area: Some(1e-4),
        max_nodes: 100,
        ..Default::default()
    };
    assert!(mesh_polygon(&o, &tight).is_err());
    // passes the up-front estimate (~25 nodes) but refinement needs more
    // than 30 nodes: stopped by the budget and reported
    let capped = PolygonMeshOptions {
        max_area: Some(0.02),
        max_nodes: 30,
        ..Default::default()
    };
    match mesh_polygon(&o, &capped) {
        Err(MeshError::Invalid(msg)) => assert!(msg.contains("max_nodes = 30"), "{msg}"),
        other => panic!("expected a max_nodes error, got {other:?}"),
    }
    // absurdly small max_edge: rejected by the node budget, no huge allocation
    let tiny = PolygonMeshOptions {
        max_edge: Some(1e-300),
        ..Default::default()
    };
    assert!(mesh_polygon(&o, &tiny).is_err());
    let uncapped = mesh_polygon(&o, &opts(25.0, Some(0.02))).unwrap();
    assert!(uncapped.n_nodes() > 30);
}

#[test]
fn contains_and_area() {
    let o = l_shape();
    assert!(o.contains(&v(0.05, 0.05)));
    assert!(o.contains(&v(0.15, 0.05)));
    assert!(o.contains(&v(0.05, 0.15)));
    assert!(!o.contains(&v(0.15, 0.15)));
    assert!(!o.contains(&v(-0.01, 0.05)));
    assert!(!o.contains(&v(0.05, 0.25)));
    // on the outline counts as inside
    assert!(o.contains(&v(0.1, 0.15)));
    assert!(o.contains(&v(0.0, 0.0)));
    assert!((o.perimeter() - 0.8).abs() < 1e-15);
    assert!((o.distance_to_boundary(&v(0.05, 0.03)) - 0.03).abs() < 1e-15);
    for i in 0..6 {
        let want = if i == 3 { 270.0 } else { 90.0 };
        assert!((o.interior_angle(i).to_degrees() - want).abs() < 1e-12);
        assert!((corner_angle_deg(&o.points, i) - want).abs() < 1e-12);
    }
    let c = Outline::circle(v(1.0, 2.0), 0.5, 64).unwrap();
    assert!(c.contains(&v(1.0, 2.0)));
    assert!(c.contains(&v(1.49, 2.0)));
    assert!(!c.contains(&v(1.51, 2.0)));
    let exact = 0.5 * 64.0 * 0.25 * (2.0 * PI / 64.0).sin();
    assert!((c.area() - exact).abs() < 1e-14);
}
