#![allow(clippy::needless_range_loop)]
//! Strain measures (Cauchy, Green, co-rotational), 2D and 3D: rigid rotation,
//! patch test, energy gradient, tangent, small-strain limit.

use nalgebra::{Matrix2, Matrix3, Rotation3, SMatrix, Vector3};
use rheograsp::fem::{
    polar_rotation, ConstraintSet, FeModel, ImplicitSolver, ModelOptions, State, StrainMeasure,
    Trajectory,
};
use rheograsp::material::FiveElement;
use rheograsp::mesh::box3d::box_tets;
use rheograsp::mesh::polygon::{mesh_polygon, Outline, PolygonMeshOptions};
use rheograsp::mesh::structured::{rectangle, DiagonalPattern};
use rheograsp::mesh::Mesh;

const MEASURES: [StrainMeasure; 3] = [
    StrainMeasure::Cauchy,
    StrainMeasure::Green,
    StrainMeasure::Corotational,
];

fn material() -> FiveElement {
    FiveElement::single(0.35, 200.0, 500.0, 8000.0, 5000.0, 100.0)
}

fn model<const D: usize>(mesh: Mesh<D>, strain: StrainMeasure, rho: f64) -> FeModel<D> {
    let opts = ModelOptions {
        strain,
        thickness: 0.01,
        ..ModelOptions::default()
    };
    FeModel::new(mesh, vec![material()], vec![rho], opts).unwrap()
}

fn mesh2() -> Mesh<2> {
    let o = Outline::from_points(&[[0.0, 0.0], [0.1, 0.0], [0.12, 0.07], [0.03, 0.09]]).unwrap();
    mesh_polygon(
        &o,
        &PolygonMeshOptions {
            max_area: Some(2e-4),
            ..Default::default()
        },
    )
    .unwrap()
}

/// A box with its interior nodes moved off the grid (an irregular patch).
fn mesh3() -> Mesh<3> {
    let mut m = box_tets(0.06, 0.03, 0.05, 3, 2, 3).unwrap();
    let (lo, hi) = m.bounding_box();
    for (i, p) in m.nodes.iter_mut().enumerate() {
        let inside = (0..3).all(|k| p[k] > lo[k] + 1e-9 && p[k] < hi[k] - 1e-9);
        if inside {
            let s = (i as f64 * 1.7).sin();
            let c = (i as f64 * 2.3).cos();
            p[0] += 0.003 * s;
            p[1] += 0.002 * c;
            p[2] += 0.003 * s * c;
        }
    }
    m.validate().unwrap();
    m
}

fn affine<const D: usize>(m: &FeModel<D>, f: &SMatrix<f64, D, D>) -> Vec<f64> {
    let id = SMatrix::<f64, D, D>::identity();
    let mut u = vec![0.0; m.n_dofs()];
    for (i, x) in m.mesh.nodes.iter().enumerate() {
        let d = (f - id) * x;
        for k in 0..D {
            u[i * D + k] = d[k];
        }
    }
    u
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, x| a.max(x.abs()))
}

fn rot2(th: f64) -> Matrix2<f64> {
    Matrix2::new(th.cos(), -th.sin(), th.sin(), th.cos())
}

fn rot3() -> Matrix3<f64> {
    *Rotation3::from_axis_angle(
        &nalgebra::Unit::new_normalize(Vector3::new(1.0, 2.0, -0.5)),
        1.3,
    )
    .matrix()
}

#[test]
fn rigid_rotation_90_degrees_forces() {
    let q2 = rot2(std::f64::consts::FRAC_PI_2);
    let q3 = *Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2).matrix();
    for s in MEASURES {
        let m2 = model(mesh2(), s, 1000.0);
        let m3 = model(mesh3(), s, 1000.0);
        let u2 = affine(&m2, &q2);
        let u3 = affine(&m3, &q3);
        let p2 = max_abs(&m2.elastic_forces(&u2, 700.0));
        let p3 = max_abs(&m3.elastic_forces(&u3, 700.0));
        // force scale of a unit strain: E · (element size) · thickness
        let scale2 = 700.0 * 0.01 * 0.01;
        let scale3 = 700.0 * 0.01 * 0.01;
        match s {
            StrainMeasure::Cauchy => {
                // Cauchy sees strain cos 90° − 1 = −1 in every direction
                assert!(p2 > 0.05 * scale2, "Cauchy 2D force {p2}");
                assert!(p3 > 0.05 * scale3, "Cauchy 3D force {p3}");
                assert!(m2.elastic_energy(&u2, 700.0) > 0.0);
            }
            _ => {
                assert!(p2 < 1e-12 * scale2, "{s:?} 2D force {p2}");
                assert!(p3 < 1e-12 * scale3, "{s:?} 3D force {p3}");
                assert!(m3.elastic_energy(&u3, 700.0).abs() < 1e-15);
            }
        }
    }
}

/// Every node is driven through a rigid rotation by 90° about the centroid
/// (in 20 implicit steps), held, then released. Green and co-rotational:
/// no constraint force after the hold and no motion after release; Cauchy:
/// constraint forces and a spurious expansion after release (Fig. 3.6).
#[test]
fn driven_rotation_by_90_degrees() {
    for s in MEASURES {
        let m = model(mesh2(), s, 1000.0);
        let n = m.n_dofs();
        let (lo, hi) = m.mesh.bounding_box();
        let c = (lo + hi) * 0.5;
        let t_rot = 1.0;
        let mut cons = ConstraintSet::new();
        let g = cons.group("all");
        for (i, x) in m.mesh.nodes.iter().enumerate() {
            let r = x - c;
            for k in 0..2 {
                let traj = Trajectory::new(move |t| {
                    let th = std::f64::consts::FRAC_PI_2 * (t / t_rot).clamp(0.0, 1.0);
                    let d = rot2(th) * r - r;
                    [d[k], 0.0, 0.0]
                });
                cons.prescribe(i * 2 + k, traj, g);
            }
        }
        let f = vec![0.0; n];
        let mut solver = ImplicitSolver::new();
        let mut st = State::rest(n, m.n_elements(), FeModel::<2>::NV);
        let mut mult = Vec::new();
        for _ in 0..24 {
            let (next, rep) = solver.step(&m, &cons, &st, 0.05, &f).unwrap();
            st = next;
            mult = rep.multipliers;
        }
        let area0 = m.mesh.measure();
        assert!((m.deformed_measure(&st.u) - area0).abs() < 1e-12 * area0);
        let fmax = max_abs(&mult);
        // force scale: E · element size · thickness ≈ 700 · 0.01 · 0.01
        let scale = 700.0 * 0.01 * 0.01;
        let held = st.u.clone();
        cons.remove_group(g);
        for _ in 0..40 {
            st = solver.step(&m, &cons, &st, 0.05, &f).unwrap().0;
        }
        let moved =
            st.u.iter()
                .zip(&held)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        let area1 = m.deformed_measure(&st.u);
        if s == StrainMeasure::Cauchy {
            assert!(fmax > 0.01 * scale, "Cauchy constraint force {fmax}");
            assert!(moved > 1e-3, "Cauchy moved {moved}");
            assert!(area1 > 1.01 * area0, "Cauchy area {area0} -> {area1}");
        } else {
            assert!(fmax < 1e-9 * scale, "{s:?} constraint force {fmax}");
            assert!(moved < 1e-10, "{s:?} moved {moved}");
            assert!((area1 - area0).abs() < 1e-9 * area0);
        }
    }
}

/// Boundary nodes follow an affine motion x = F X; a (nearly) static step
/// must put every interior node on the same affine field and give every
/// element the strain E(F).
fn patch_test<const D: usize>(mesh: Mesh<D>, f: SMatrix<f64, D, D>, s: StrainMeasure) {
    // tiny density: the step is static to ~1e-12
    let m = model(mesh, s, 1e-6);
    let target = affine(&m, &f);
    let (lo, hi) = m.mesh.bounding_box();
    let mut cons = ConstraintSet::new();
    let g = cons.group("boundary");
    let mut interior = 0;
    for (i, x) in m.mesh.nodes.iter().enumerate() {
        let on_boundary = (0..D)
            .any(|k| (x[k] - lo[k]).abs() < 1e-12 || (x[k] - hi[k]).abs() < 1e-12)
            || (D == 2 && is_on_outline_2d(&m, i));
        if on_boundary {
            for k in 0..D {
                cons.prescribe(i * D + k, Trajectory::constant(target[i * D + k]), g);
            }
        } else {
            interior += 1;
        }
    }
    assert!(interior > 0, "patch needs interior nodes");
    let st = State::rest(m.n_dofs(), m.n_elements(), FeModel::<D>::NV);
    let mut solver = ImplicitSolver::new();
    let (next, rep) = solver
        .step(&m, &cons, &st, 1.0, &vec![0.0; m.n_dofs()])
        .unwrap();
    assert!(rep.newton_converged);
    let size = (hi - lo).norm();
    let err = next
        .u
        .iter()
        .zip(&target)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(err < 1e-9 * size, "{s:?} D={D}: patch error {err}");
    // every element carries E(F): branch-1 stress = E1 b1 D̂ E(F), same for all
    let kin = rheograsp::fem::Kinematics::<D>::of(s, f);
    let nv = FeModel::<D>::NV;
    let e_ref = &kin.strain[..nv];
    for (e, el) in m.elements.iter().enumerate() {
        let k = el.kinematics(s, &next.u);
        for c in 0..nv {
            assert!((k.strain[c] - e_ref[c]).abs() < 1e-8, "element {e} strain");
        }
        let s1 = &next.branch[(e * 2) * nv..(e * 2 + 1) * nv];
        let s1_ref = &next.branch[0..nv];
        for c in 0..nv {
            assert!((s1[c] - s1_ref[c]).abs() < 1e-6 * (1.0 + s1_ref[c].abs()));
        }
    }
}

fn is_on_outline_2d<const D: usize>(m: &FeModel<D>, node: usize) -> bool {
    // boundary nodes of a 2D mesh: nodes of edges used by one triangle only
    let mut count = std::collections::HashMap::new();
    for el in &m.elements {
        for a in 0..=D {
            for b in (a + 1)..=D {
                let (i, j) = (el.nodes[a].min(el.nodes[b]), el.nodes[a].max(el.nodes[b]));
                *count.entry((i, j)).or_insert(0) += 1;
            }
        }
    }
    count
        .iter()
        .any(|(&(i, j), &c)| c == 1 && (i == node || j == node))
}

#[test]
fn patch_test_2d() {
    // stretch + shear + rotation by 0.6 rad
    let f = rot2(0.6) * Matrix2::new(1.15, 0.08, 0.0, 0.93);
    for s in MEASURES {
        patch_test(mesh2(), f, s);
    }
}

#[test]
fn patch_test_3d() {
    let f = rot3() * Matrix3::new(1.1, 0.05, 0.0, 0.0, 0.95, 0.04, 0.02, 0.0, 1.08);
    for s in MEASURES {
        patch_test(mesh3(), f, s);
    }
}

fn pseudo_random_u<const D: usize>(m: &FeModel<D>, amp: f64, seed: f64) -> Vec<f64> {
    (0..m.n_dofs())
        .map(|i| amp * ((i as f64 + 1.0) * seed).sin())
        .collect()
}

fn energy_gradient_check<const D: usize>(m: &FeModel<D>, u: &[f64]) {
    let e_mod = 700.0;
    let p = m.elastic_forces(u, e_mod);
    let eps = 1e-7;
    let pmax = max_abs(&p);
    assert!(pmax > 0.0);
    let mut uu = u.to_vec();
    for d in 0..m.n_dofs() {
        uu[d] = u[d] + eps;
        let ep = m.elastic_energy(&uu, e_mod);
        uu[d] = u[d] - eps;
        let em = m.elastic_energy(&uu, e_mod);
        uu[d] = u[d];
        let fd = (ep - em) / (2.0 * eps);
        assert!(
            (fd - p[d]).abs() < 1e-6 * pmax,
            "{:?} D={D} dof {d}: force {} vs FD {}",
            m.options.strain,
            p[d],
            fd
        );
    }
}

#[test]
fn forces_are_energy_gradients() {
    for s in MEASURES {
        let m2 = model(mesh2(), s, 1000.0);
        // large displacements (tens of % strain, rotations)
        let mut u2 = affine(&m2, &rot2(0.9));
        for (a, b) in u2.iter_mut().zip(pseudo_random_u(&m2, 0.004, 0.37)) {
            *a += b;
        }
        energy_gradient_check(&m2, &u2);
        let m3 = model(mesh3(), s, 1000.0);
        let mut u3 = affine(&m3, &rot3());
        for (a, b) in u3.iter_mut().zip(pseudo_random_u(&m3, 0.003, 0.53)) {
            *a += b;
        }
        energy_gradient_check(&m3, &u3);
    }
}

/// The Green tangent (material + geometric) is the exact derivative of the
/// element force G σ ∇N_a with σ = k D̂ E; the Cauchy tangent is K̂.
fn tangent_check<const D: usize>(m: &FeModel<D>, s: StrainMeasure, u: &[f64]) {
    let k = 700.0;
    for el in m.elements.iter().take(5) {
        let (lam, mu) = m.lame[el.region];
        let nd = (D + 1) * D;
        let mut kt = std::collections::HashMap::new();
        let (sig, g) = el.elastic_stress(s, u, k, lam, mu);
        let geo = (s == StrainMeasure::Green).then_some(&sig[..FeModel::<D>::NV]);
        el.add_tangent(&g, lam, mu, k, geo, |r, c, v| {
            *kt.entry((r, c)).or_insert(0.0) += v
        });
        let force = |uu: &[f64]| {
            let mut f = vec![0.0; m.n_dofs()];
            let (sg, gg) = el.elastic_stress(s, uu, k, lam, mu);
            el.add_g_sigma(&gg, &sg, 1.0, &mut f);
            f
        };
        let eps = 1e-7;
        let mut scale: f64 = 0.0;
        for v in kt.values() {
            scale = scale.max(v.abs());
        }
        for b in 0..nd {
            let col = el.nodes[b / D] * D + b % D;
            let mut up = u.to_vec();
            let mut um = u.to_vec();
            up[col] += eps;
            um[col] -= eps;
            let (fp, fm) = (force(&up), force(&um));
            for a in 0..nd {
                let row = el.nodes[a / D] * D + a % D;
                let fd = (fp[row] - fm[row]) / (2.0 * eps);
                let an = kt.get(&(row, col)).copied().unwrap_or(0.0);
                assert!(
                    (fd - an).abs() < 1e-6 * scale,
                    "{s:?} D={D} K[{row},{col}] = {an}, FD {fd}"
                );
            }
        }
    }
}

#[test]
fn green_and_cauchy_tangents_match_finite_differences() {
    let m2 = model(mesh2(), StrainMeasure::Green, 1000.0);
    let mut u2 = affine(&m2, &(rot2(0.4) * Matrix2::new(1.2, 0.1, 0.0, 0.9)));
    for (a, b) in u2.iter_mut().zip(pseudo_random_u(&m2, 0.003, 0.71)) {
        *a += b;
    }
    tangent_check(&m2, StrainMeasure::Green, &u2);
    tangent_check(&m2, StrainMeasure::Cauchy, &u2);
    let m3 = model(mesh3(), StrainMeasure::Green, 1000.0);
    let u3 = affine(
        &m3,
        &(rot3() * Matrix3::new(1.1, 0.1, 0.0, 0.0, 0.9, 0.0, 0.0, 0.05, 1.2)),
    );
    tangent_check(&m3, StrainMeasure::Green, &u3);
    tangent_check(&m3, StrainMeasure::Cauchy, &u3);
}

#[test]
fn polar_rotation_is_orthogonal_and_recovers_rotation() {
    let u3 = Matrix3::new(1.2, 0.1, 0.05, 0.1, 0.9, -0.02, 0.05, -0.02, 1.05); // SPD stretch
    let q = rot3();
    let r = polar_rotation(&(q * u3));
    assert!((r - q).norm() < 1e-12, "3D polar: {}", (r - q).norm());
    let u2 = Matrix2::new(1.3, 0.2, 0.2, 0.8);
    let q2 = rot2(2.5); // more than 90°
    let r2 = polar_rotation(&(q2 * u2));
    assert!((r2 - q2).norm() < 1e-12);
    // inverted element: still a proper rotation
    let bad = Matrix3::new(-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0) * 0.5;
    let rb = polar_rotation(&bad);
    assert!((rb.transpose() * rb - Matrix3::identity()).norm() < 1e-10);
    assert!((rb.determinant() - 1.0).abs() < 1e-10);
}

/// At small displacement the Green and co-rotational forces agree with the
/// Cauchy forces to first order: relative difference O(|∇u|).
#[test]
fn small_strain_limit_is_cauchy() {
    let mc = model(mesh3(), StrainMeasure::Cauchy, 1000.0);
    for s in [StrainMeasure::Green, StrainMeasure::Corotational] {
        let m = model(mesh3(), s, 1000.0);
        let mut prev = f64::INFINITY;
        for amp in [1e-4, 1e-5, 1e-6] {
            let u = pseudo_random_u(&m, amp, 0.29);
            let pc = mc.elastic_forces(&u, 700.0);
            let pn = m.elastic_forces(&u, 700.0);
            let d: Vec<f64> = pc.iter().zip(&pn).map(|(a, b)| a - b).collect();
            let rel = max_abs(&d) / max_abs(&pc);
            assert!(rel < 500.0 * amp, "{s:?} amp {amp}: rel {rel}");
            // first order: shrinks ~10x per decade
            assert!(rel < 0.2 * prev, "{s:?} amp {amp}: {rel} vs {prev}");
            prev = rel;
        }
    }
}

/// The structured rectangle mesh is a valid 2D patch too (plane-strain
/// Cauchy on a regular mesh).
#[test]
fn patch_test_structured_rectangle() {
    let f = rot2(-0.3) * Matrix2::new(0.9, 0.0, 0.05, 1.1);
    for s in MEASURES {
        patch_test(
            rectangle(0.05, 0.04, 4, 3, DiagonalPattern::Symmetric).unwrap(),
            f,
            s,
        );
    }
}
