//! Plane sections of finger shapes (for 2D objects) against closed forms:
//! a box cut at an angle (rectangle), a cube cut through its centre normal
//! to a diagonal (regular hexagon), a sphere (circle of radius
//! sqrt(r² − d²)), a cylinder cut along its axis (rectangle 2r × L), and
//! the gripper pads cut by its closing plane.

use std::f64::consts::PI;
use std::path::Path;

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rheograsp::hand::slice::{polygon_area, polygon_width};
use rheograsp::hand::{
    load_urdf_file, slice_shape, CollisionShape, LoadOptions, SliceOptions, SlicePlane,
};

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}

/// Edge lengths of a polygon, in order.
fn edges(p: &[Point2<f64>]) -> Vec<f64> {
    (0..p.len())
        .map(|i| (p[(i + 1) % p.len()] - p[i]).norm())
        .collect()
}

#[test]
fn box_cut_at_an_angle_is_the_predicted_rectangle() {
    let (a, b, c) = (0.01, 0.02, 0.03); // half extents
    let shape = CollisionShape::Box {
        size: Vector3::new(2.0 * a, 2.0 * b, 2.0 * c),
    };
    let alpha = 30f64.to_radians();
    // A plane through the centre containing the x axis, tilted by alpha
    // about x: in the y-z square it is the line along (cos α, −sin α), which
    // leaves through the y faces first: half-length b / cos α.
    let n = Vector3::new(0.0, alpha.sin(), alpha.cos());
    // Pose the box somewhere and move the plane with it: same section.
    let x_ws = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.7),
        UnitQuaternion::from_euler_angles(0.4, -0.3, 1.1),
    );
    let plane = SlicePlane::new(
        x_ws * Point3::origin(),
        x_ws.rotation * n,
        x_ws.rotation * Vector3::x(),
    )
    .unwrap();
    let poly = slice_shape(&shape, &x_ws, &plane, &SliceOptions::default()).unwrap();
    assert_eq!(poly.len(), 4, "{poly:?}");
    let long = 2.0 * (b / alpha.cos()).min(c / alpha.sin());
    close(
        polygon_area(&poly),
        2.0 * a * long,
        1e-15,
        "area (counter-clockwise, positive)",
    );
    let mut e = edges(&poly);
    e.sort_by(f64::total_cmp);
    close(e[0], 2.0 * a, 1e-15, "short side");
    close(e[1], 2.0 * a, 1e-15, "short side");
    close(e[2], long, 1e-15, "long side");
    close(e[3], long, 1e-15, "long side");
    // steeper than the diagonal: the z faces cut it, half-length c / sin α
    let alpha = 70f64.to_radians();
    let plane = SlicePlane::new(
        Point3::origin(),
        Vector3::new(0.0, alpha.sin(), alpha.cos()),
        Vector3::x(),
    )
    .unwrap();
    let poly = slice_shape(
        &shape,
        &Isometry3::identity(),
        &plane,
        &SliceOptions::default(),
    )
    .unwrap();
    let long = 2.0 * (b / alpha.cos()).min(c / alpha.sin());
    close(long, 2.0 * c / alpha.sin(), 0.0, "the z faces bound it");
    close(polygon_area(&poly), 2.0 * a * long, 1e-15, "area");
    // a plane beside the box misses it
    let off = SlicePlane::new(Point3::new(0.0, 0.0, c + 1e-6), Vector3::z(), Vector3::x()).unwrap();
    assert!(slice_shape(
        &shape,
        &Isometry3::identity(),
        &off,
        &SliceOptions::default()
    )
    .is_none());
}

#[test]
fn cube_cut_normal_to_its_diagonal_is_a_regular_hexagon() {
    let a = 0.015; // half side
    let shape = CollisionShape::Box {
        size: Vector3::repeat(2.0 * a),
    };
    let n = Vector3::new(1.0, 1.0, 1.0);
    let plane = SlicePlane::new(Point3::origin(), n, Vector3::new(1.0, -1.0, 0.0)).unwrap();
    let poly = slice_shape(
        &shape,
        &Isometry3::identity(),
        &plane,
        &SliceOptions::default(),
    )
    .unwrap();
    assert_eq!(poly.len(), 6);
    // side a√2 (the hexagon's vertices are edge midpoints of the cube), area 3√3 a²
    for e in edges(&poly) {
        close(e, a * 2f64.sqrt(), 1e-15, "side");
    }
    for p in &poly {
        close(p.coords.norm(), a * 2f64.sqrt(), 1e-15, "circumradius");
    }
    close(
        polygon_area(&poly),
        3.0 * 3f64.sqrt() * a * a,
        1e-16,
        "area",
    );
}

#[test]
fn sphere_section_is_a_circle_of_radius_sqrt_r2_minus_d2() {
    let r = 0.008;
    let shape = CollisionShape::Sphere { radius: r };
    let centre = Vector3::new(0.01, 0.02, -0.03);
    let x_ws = Isometry3::from_parts(
        Translation3::from(centre),
        UnitQuaternion::from_euler_angles(0.3, 0.2, 0.1),
    );
    let n = Vector3::new(0.2, -0.5, 1.0).normalize();
    let opts = SliceOptions::default();
    for d in [0.0, 0.003, -0.005, 0.0079] {
        let plane = SlicePlane::new(Point3::from(centre + n * d), n, Vector3::x()).unwrap();
        let poly = slice_shape(&shape, &x_ws, &plane, &opts).unwrap();
        let rho = (r * r - d * d).sqrt();
        let c2 = plane.to_plane(&Point3::from(centre));
        for p in &poly {
            close((p - c2).norm(), rho, 1e-15, "on the circle");
        }
        // regular n-gon inscribed in the circle: area n/2 ρ² sin(2π/n)
        let k = poly.len() as f64;
        assert_eq!(poly.len() as u32, opts.segments);
        close(
            polygon_area(&poly),
            k / 2.0 * rho * rho * (2.0 * PI / k).sin(),
            1e-18,
            "area",
        );
    }
    let plane = SlicePlane::new(Point3::from(centre + n * (r * 1.01)), n, Vector3::x()).unwrap();
    assert!(
        slice_shape(&shape, &x_ws, &plane, &opts).is_none(),
        "beyond the radius"
    );
}

#[test]
fn cylinder_cut_along_its_axis_is_a_2r_by_length_rectangle() {
    let (r, len) = (0.006, 0.04);
    let shape = CollisionShape::Cylinder {
        radius: r,
        length: len,
    };
    // URDF cylinders lie along z; tilt it and cut with planes containing the axis.
    let x_ws = Isometry3::from_parts(
        Translation3::new(0.1, 0.0, 0.2),
        UnitQuaternion::from_euler_angles(0.7, 0.0, 0.0),
    );
    let axis = x_ws.rotation * Vector3::z();
    let opts = SliceOptions::default();
    let n_seg = opts.segments as f64;
    for phi in [0.0f64, 0.3, 1.0] {
        // normal perpendicular to the axis at angle phi about it
        let normal = x_ws.rotation * Vector3::new(phi.cos(), phi.sin(), 0.0);
        let plane = SlicePlane::new(x_ws * Point3::origin(), normal, axis).unwrap();
        let poly = slice_shape(&shape, &x_ws, &plane, &opts).unwrap();
        assert_eq!(poly.len(), 4, "{poly:?}");
        let us: Vec<f64> = poly.iter().map(|p| p.x).collect();
        let vs: Vec<f64> = poly.iter().map(|p| p.y).collect();
        let span = |v: &[f64]| {
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        close(span(&us), len, 1e-15, "length along the axis");
        // the tessellated circle's chord: between 2r cos(π/n) and 2r
        let w = span(&vs);
        assert!(
            w <= 2.0 * r + 1e-15 && w >= 2.0 * r * (PI / n_seg).cos() - 1e-15,
            "width {w}"
        );
        close(polygon_width(&poly), w, 1e-15, "rectangle width");
    }
}

#[test]
fn gripper_pads_in_the_closing_plane() {
    let m = load_urdf_file(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/parallel_gripper.urdf"),
        &LoadOptions::default(),
    )
    .unwrap();
    let q_open = 0.02;
    let (q, _) = m
        .joint_positions(&[("left_finger_joint".into(), q_open)])
        .unwrap();
    let x = m.forward_kinematics(&q);
    // closing plane: x = 0 of base_link, in-plane axes y (closing) and z (approach)
    let plane = SlicePlane::new(Point3::origin(), Vector3::x(), Vector3::y()).unwrap();
    for (link, sign) in [("left_finger", 1.0), ("right_finger", -1.0)] {
        let li = m.link_index(link).unwrap();
        let pad = m.links[li]
            .collisions
            .iter()
            .find(|c| c.name.as_deref().is_some_and(|n| n.ends_with("pad")))
            .unwrap();
        let poly = slice_shape(
            &pad.shape,
            &(x[li] * pad.x_lc),
            &plane,
            &SliceOptions::default(),
        )
        .unwrap();
        assert_eq!(poly.len(), 4);
        close(polygon_area(&poly), 0.003 * 0.02, 1e-18, "pad section");
        // inner face at y = ±q
        let inner = poly.iter().map(|p| sign * p.x).fold(f64::MAX, f64::min);
        close(inner, q_open, 1e-15, "inner face");
    }
}

/// The section must not depend on how the box is posed: rounding makes the
/// points on one side of the section arrive in arbitrary order, which a
/// hull with a collinearity tolerance inside its chain got wrong (it
/// dropped true corners). Sweep poses and tilts.
#[test]
fn box_sections_are_rectangles_in_every_pose() {
    let (a, b, c) = (0.01, 0.02, 0.03);
    let shape = CollisionShape::Box {
        size: Vector3::new(2.0 * a, 2.0 * b, 2.0 * c),
    };
    let mut worst: f64 = 0.0;
    for k in 0..200 {
        let t = k as f64;
        let x_ws = Isometry3::from_parts(
            Translation3::new(0.1 * (t * 0.37).sin(), 0.2 * (t * 0.11).cos(), 0.05 * t),
            UnitQuaternion::from_euler_angles(t * 0.731, -t * 0.377, t * 1.113),
        );
        let alpha = (5.0 + 80.0 * ((t * 0.618) % 1.0)).to_radians();
        let n = Vector3::new(0.0, alpha.sin(), alpha.cos());
        let plane = SlicePlane::new(
            x_ws * Point3::origin(),
            x_ws.rotation * n,
            x_ws.rotation * Vector3::x(),
        )
        .unwrap();
        let poly = slice_shape(&shape, &x_ws, &plane, &SliceOptions::default()).unwrap();
        assert_eq!(poly.len(), 4, "pose {k}: {poly:?}");
        let long = 2.0 * (b / alpha.cos()).min(c / alpha.sin());
        let rel = (polygon_area(&poly) - 2.0 * a * long).abs() / (2.0 * a * long);
        worst = worst.max(rel);
        assert!(rel < 1e-12, "pose {k}: area off by {rel}");
        close(polygon_width(&poly), 2.0 * a, 1e-14, "width 2a");
    }
    println!("worst relative area error over 200 poses: {worst:e}");
}
