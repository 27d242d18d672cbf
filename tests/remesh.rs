//! Narrow-area contact remeshing (thesis 4.2.2): state transfer and
//! conservation.

use nalgebra::Vector2;
use rheograsp::contact::remesh::*;
use rheograsp::fem::*;
use rheograsp::material::MaterialPresets;
use rheograsp::mesh::polygon::{mesh_polygon, Outline, PolygonMeshOptions};
use rheograsp::scene::*;
use std::path::Path;

fn square_model(max_area: f64) -> FeModel<2> {
    let o = Outline::rectangle(0.05, 0.05).unwrap();
    let mesh = mesh_polygon(
        &o,
        &PolygonMeshOptions {
            max_area: Some(max_area),
            ..Default::default()
        },
    )
    .unwrap();
    let m = MaterialPresets::shipped()
        .get("sweets-1-dual")
        .unwrap()
        .params;
    FeModel::new(
        mesh,
        vec![m],
        vec![1266.0],
        ModelOptions {
            thickness: 0.012,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn linear_fields_and_uniform_stresses_transfer_exactly() {
    let model = square_model(2e-5);
    let n = model.n_dofs();
    let mut st = State::rest(n, model.n_elements(), 3);
    let lin = |x: &Vector2<f64>| {
        [
            0.01 * x.x - 0.02 * x.y + 1e-4,
            0.03 * x.x + 0.005 * x.y - 2e-4,
        ]
    };
    for (i, x) in model.mesh.nodes.iter().enumerate() {
        let u = lin(x);
        st.u[i * 2] = u[0];
        st.u[i * 2 + 1] = u[1];
        st.v[i * 2] = 2.0 * u[1];
        st.v[i * 2 + 1] = -u[0];
    }
    for e in 0..model.n_elements() {
        st.branch[e * 6..e * 6 + 6].copy_from_slice(&[1.0, -2.0, 0.5, 3.0, 0.25, -1.5]);
    }
    let pts = [Vector2::new(0.0137, 0.05), Vector2::new(0.0311, 0.05)];
    for mode in [RemeshMode::Local, RemeshMode::Global] {
        let r = remesh_with_points(
            &model,
            &st,
            &pts,
            &RemeshOptions {
                mode,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(r.inserted.len(), 2);
        for (k, &id) in r.inserted.iter().enumerate() {
            assert!(
                (r.model.mesh.nodes[id] - pts[k]).norm() < 1e-12,
                "inserted node {k}"
            );
        }
        for (i, x) in r.model.mesh.nodes.iter().enumerate() {
            let u = lin(x);
            assert!(
                (r.state.u[i * 2] - u[0]).abs() < 1e-14
                    && (r.state.u[i * 2 + 1] - u[1]).abs() < 1e-14
            );
            assert!((r.state.v[i * 2] - 2.0 * u[1]).abs() < 1e-14);
        }
        for e in 0..r.model.n_elements() {
            assert_eq!(
                &r.state.branch[e * 6..e * 6 + 6],
                &[1.0, -2.0, 0.5, 3.0, 0.25, -1.5]
            );
        }
        // every old boundary node survives with its position
        for &b in &rheograsp::contact::geometry::boundary_nodes(&model.mesh) {
            let nb = r.old_to_new[b].unwrap();
            assert_eq!(r.model.mesh.nodes[nb], model.mesh.nodes[b]);
        }
        assert!((r.model.mesh.measure() - model.mesh.measure()).abs() < 1e-15);
    }
}

/// Push the top 2 mm in 4 s, hold; remesh at t = 5 s with a new boundary
/// point on the left side (no contact change) and compare with the run
/// without remeshing.
/// (bottom force, largest |u|, boundary (X, u) at the end)
type PushOut = (f64, f64, Vec<(Vector2<f64>, Vector2<f64>)>);

fn push_run(model0: &FeModel<2>, remesh_at: Option<f64>, mode: RemeshMode) -> PushOut {
    let mut model = model0.clone();
    let build = |m: &FeModel<2>| {
        let mut c = ConstraintSet::new();
        let gb = c.group("bottom");
        let gt = c.group("top");
        for &n in m.mesh.node_set("bottom") {
            for k in 0..2 {
                c.prescribe(n * 2 + k, Trajectory::constant(0.0), gb);
            }
        }
        for &n in m.mesh.node_set("top") {
            c.prescribe(n * 2, Trajectory::constant(0.0), gt);
            c.prescribe(n * 2 + 1, Trajectory::ramp_hold(0.0, -0.0005, 0.0, 4.0), gt);
        }
        c
    };
    let mut cons = build(&model);
    let mut st = State::rest(model.n_dofs(), model.n_elements(), 3);
    let mut solver = ImplicitSolver::new();
    let h = 0.05;
    let mut fb = 0.0;
    let mut done = false;
    while st.t < 10.0 - 1e-9 {
        if let Some(tr) = remesh_at {
            if !done && st.t >= tr - 1e-9 {
                let r = remesh_with_points(
                    &model,
                    &st,
                    &[Vector2::new(0.0, 0.0213)],
                    &RemeshOptions {
                        mode,
                        ..Default::default()
                    },
                )
                .unwrap();
                model = r.model;
                st = r.state;
                cons = build(&model);
                done = true;
            }
        }
        let f = vec![0.0; model.n_dofs()];
        let (next, rep) = solver.step(&model, &cons, &st, h, &f).unwrap();
        fb = cons.group_forces(2, &rep.multipliers)[0][1];
        st = next;
    }
    let side: Vec<_> = rheograsp::contact::geometry::boundary_nodes(&model.mesh)
        .into_iter()
        .map(|i| {
            (
                model.mesh.nodes[i],
                Vector2::new(st.u[i * 2], st.u[i * 2 + 1]),
            )
        })
        .collect();
    let umax = st.u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    (fb, umax, side)
}

#[test]
fn remeshing_without_contact_change_conserves_force_and_shape() {
    let model = square_model(1.5e-5);
    let (f0, u0, side0) = push_run(&model, None, RemeshMode::Local);
    // global remeshing changes the discretization: force within 0.5 %
    let (fg, _, _) = push_run(&model, Some(5.0), RemeshMode::Global);
    assert!(
        ((fg - f0) / f0).abs() < 0.005,
        "bottom force {f0} vs {fg} after global remeshing"
    );
    // local remeshing conserves force and shape
    let (f1, _, side1) = push_run(&model, Some(5.0), RemeshMode::Local);
    assert!(f0 > 0.0);
    assert!(
        ((f1 - f0) / f0).abs() < 0.005,
        "bottom force {f0} vs {f1} after remeshing"
    );
    // boundary shape: every old boundary node's displacement within 0.5 %
    // of the largest displacement
    let mut compared = 0;
    let mut worst: f64 = 0.0;
    for (x, u) in &side0 {
        if let Some((_, v)) = side1.iter().find(|(y, _)| (y - x).norm() < 1e-12) {
            worst = worst.max((u - v).norm() / u0);
            compared += 1;
        }
    }
    println!("force {f0} vs {f1}, worst boundary displacement change {worst}");
    assert!(
        worst < 0.005,
        "boundary displacement changed by {worst} of the largest"
    );
    assert!(compared >= side0.len());
}

#[test]
fn narrow_instrument_corners_become_nodes() {
    let text = std::fs::read_to_string("config/scenes/fig4-9-narrow-remesh.toml").unwrap();
    let mut cfg: SceneConfig = toml::from_str(&text).unwrap();
    cfg.object.max_area = Some(0.01);
    cfg.scene.duration = 3.0;
    cfg.output.extra_instants = vec![2.0];
    let s = resolve_scene(cfg, "fig4-9", Path::new("config/scenes")).unwrap();
    let r = run_scene(&s, |_| {}).unwrap();
    assert_eq!(r.remeshes.len(), 1);
    let ev = &r.remeshes[0];
    assert_eq!(ev.inserted, 2);
    assert!(ev.nodes_after > ev.nodes_before);
    // gap 0.2 m at 0.2 m/s: contact at 1 s, remeshed in that step
    assert!((ev.t - 1.0).abs() <= 0.02 + 1e-9, "remesh at {}", ev.t);
    assert!(r.max_penetration < 1e-9, "{}", r.max_penetration);
    // at t = 2 s a node sits on each bottom corner of the instrument
    let snap = r.snapshots.iter().find(|x| x.label == "t=2").unwrap();
    let inst = &s.instruments[0];
    let corners = inst.world_vertices(2.0);
    for c in &corners[..2] {
        let d = snap
            .positions
            .iter()
            .map(|p| ((p[0] - c.x).powi(2) + (p[1] - c.y).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(d < 1e-9, "corner {c:?}: nearest node {d} m away");
    }
    println!(
        "remesh wall time {:.3} ms (dev profile)",
        ev.wall_time * 1e3
    );
}
