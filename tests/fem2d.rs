//! 2D FE model of the five-element rheological object against closed forms
//! of the thesis (Eqs. 3.12–3.14, 2.20, 2.21, 5.2, 5.4, 5.5) and invariants.

mod common;

use common::*;
use rheograsp::fem::FeModel;
use rheograsp::material::{FiveElement, MaterialPresets};
use rheograsp::trial::protocol::run_protocol;

fn preset(name: &str) -> FiveElement {
    MaterialPresets::shipped().get(name).unwrap().params
}

#[test]
fn connection_matrices_match_thesis_eq_3_12() {
    let m = rect_model(0.05, 0.04, 0.011, 0.03, 3, 2, preset("sweets-2-free"));
    let (jl, jm) = m.connection_matrices();
    let gamma = 0.3;
    let dense = thesis_m_gamma(&m, gamma, 0.011);
    let gl = gamma / ((1.0 + gamma) * (1.0 - 2.0 * gamma));
    let gm = 1.0 / (2.0 * (1.0 + gamma));
    let n = m.n_dofs();
    let scale = dense.amax();
    let mgam = m.m_gamma(gamma);
    for r in 0..n {
        for c in 0..n {
            let code = gl * jl.get(r, c) + gm * jm.get(r, c);
            assert!(
                (code - dense[(r, c)]).abs() <= 1e-12 * scale,
                "J at ({r},{c})"
            );
            assert!(
                (mgam.get(r, c) - dense[(r, c)]).abs() <= 1e-12 * scale,
                "M_gamma at ({r},{c})"
            );
        }
    }
    // symmetric, and rigid translations are in its null space
    for r in 0..n {
        let sx: f64 = (0..n).step_by(2).map(|c| mgam.get(r, c)).sum();
        let sy: f64 = (1..n).step_by(2).map(|c| mgam.get(r, c)).sum();
        assert!(sx.abs() < 1e-12 * scale && sy.abs() < 1e-12 * scale);
        for c in 0..n {
            assert!((mgam.get(r, c) - mgam.get(c, r)).abs() < 1e-12 * scale);
        }
    }
}

#[test]
fn undeformed_and_rigid_translation_give_zero_strain_and_patch_test_is_exact() {
    let m = rect_model(0.05, 0.04, 0.01, 0.03, 4, 3, preset("sweets-1-free"));
    let n = m.n_dofs();
    let mut eps = [0.0; 3];
    let zero = vec![0.0; n];
    let mut trans = vec![0.0; n];
    for i in 0..m.mesh.n_nodes() {
        trans[2 * i] = 0.013;
        trans[2 * i + 1] = -0.002;
    }
    for el in &m.elements {
        el.cauchy_strain(&zero, &mut eps);
        assert_eq!(eps, [0.0; 3]);
        el.cauchy_strain(&trans, &mut eps);
        assert!(eps.iter().all(|e| e.abs() < 1e-14));
    }
    // u = G x with a general gradient: every element has strain sym(G)
    let g = [[0.01, -0.004], [0.007, -0.02]];
    let mut u = vec![0.0; n];
    for (i, p) in m.mesh.nodes.iter().enumerate() {
        u[2 * i] = g[0][0] * p[0] + g[0][1] * p[1];
        u[2 * i + 1] = g[1][0] * p[0] + g[1][1] * p[1];
    }
    for el in &m.elements {
        el.cauchy_strain(&u, &mut eps);
        assert!((eps[0] - g[0][0]).abs() < 1e-15);
        assert!((eps[1] - g[1][1]).abs() < 1e-15);
        assert!((eps[2] - (g[0][1] + g[1][0])).abs() < 1e-15);
    }
    // the assembled force of a uniform stress vanishes at interior nodes
    let mut f = vec![0.0; n];
    for el in &m.elements {
        el.add_bt_sigma(&[100.0, -30.0, 12.0], 1.0, &mut f);
    }
    let boundary: std::collections::BTreeSet<usize> = ["bottom", "top", "left", "right"]
        .iter()
        .flat_map(|s| m.mesh.node_set(s).to_vec())
        .collect();
    for i in 0..m.mesh.n_nodes() {
        if !boundary.contains(&i) {
            assert!(
                f[2 * i].abs() < 1e-12 && f[2 * i + 1].abs() < 1e-12,
                "interior node {i}"
            );
        }
    }
}

#[test]
fn element_force_is_gradient_of_elastic_energy() {
    let m = rect_model(0.05, 0.04, 0.01, 0.03, 2, 2, preset("clay-red-08-sumc"));
    let n = m.n_dofs();
    let u: Vec<f64> = (0..n)
        .map(|i| 1e-3 * ((i * 37 % 11) as f64 - 5.0))
        .collect();
    let energy = |u: &[f64]| -> f64 {
        let mut w = 0.0;
        let mut eps = [0.0; 3];
        for el in &m.elements {
            el.cauchy_strain(u, &mut eps);
            let d = &m.dhat_flat[el.region];
            let mut s = 0.0;
            for a in 0..3 {
                for b in 0..3 {
                    s += eps[a] * d[a * 3 + b] * eps[b];
                }
            }
            w += 0.5 * el.weight * s;
        }
        w
    };
    let mut f = vec![0.0; n];
    let mut eps = [0.0; 3];
    for el in &m.elements {
        el.cauchy_strain(&u, &mut eps);
        let d = &m.dhat_flat[el.region];
        let sig: Vec<f64> = (0..3)
            .map(|a| (0..3).map(|b| d[a * 3 + b] * eps[b]).sum())
            .collect();
        el.add_bt_sigma(&sig, 1.0, &mut f);
    }
    for i in 0..n {
        let hstep = 1e-7;
        let mut up = u.clone();
        let mut um = u.clone();
        up[i] += hstep;
        um[i] -= hstep;
        let fd = (energy(&up) - energy(&um)) / (2.0 * hstep);
        assert!(
            (fd - f[i]).abs() <= 1e-6 * f.iter().fold(0.0f64, |a, b| a.max(b.abs())),
            "dof {i}: fd {fd} vs {}",
            f[i]
        );
    }
}

/// Eqs. 5.4, 5.5: the FE bottom force over push and hold equals
/// k(γ) σ_1D(t), with k from the thesis's M_γ and the quasi-static field.
#[test]
fn full_top_push_force_matches_calculation_based_expression() {
    let (w, h, t, mass) = SWEETS1;
    for (name, nx, ny) in [("sweets-1-free", 4, 4), ("clay-red-08-sumc", 6, 6)] {
        let mat = preset(name);
        let model = rect_model(w, h, t, mass, nx, ny, mat);
        let spec = protocol(2e-4, 28.87, 60.0, 0.0);
        let r = run_protocol(&model, &spec, &implicit(None), 0.1, &[], |_| {}).unwrap();
        let m = thesis_m_gamma(&model, mat.gamma, t);
        let (k, _) = quasi_static_field(&model, &m, model.mesh.node_set("top"));
        let peak = r.bottom_force.iter().cloned().fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        for (i, &ti) in r.t.iter().enumerate() {
            // skip the first 0.5 s and 0.5 s after the velocity jump at t_p
            // (inertial / c3 transients of a few ms resolved by the integrator)
            if ti < 0.5 || (ti > spec.t_push && ti < spec.t_push + 0.5) || ti > spec.t_release() {
                continue;
            }
            let calc = k * sigma_1d(&mat, spec.velocity, spec.t_push, ti);
            let rel = (r.bottom_force[i] - calc).abs() / calc.abs();
            worst = worst.max(rel);
        }
        assert!(k > 0.0);
        println!(
            "{name} {nx}x{ny}: k = {k:.5} m, peak {peak:.4} N, worst relative deviation {:.3} %",
            worst * 100.0
        );
        assert!(
            worst < 0.01,
            "{name}: FE vs Eq. 5.4/5.5 differ by {:.3} %",
            worst * 100.0
        );
        // quasi-static: pusher and bottom forces balance
        let i_hold = r.t.iter().position(|&x| x > 40.0).unwrap();
        assert!((r.bottom_force[i_hold] - r.pusher_force[i_hold]).abs() < 1e-3 * peak);
    }
}

/// Eq. 5.2 / 2.27: after a long recovery of a single-moduli object,
/// Σc · d_final = ∫_0^{t_release} F dt / k for the pushed (unit-shape) top.
#[test]
fn final_shape_satisfies_eq_5_2() {
    let (w, h, t, mass) = SWEETS1;
    let mat = preset("clay-red-08-sumc"); // τ1 = c1/E1 ≈ 244 s, τ2 ≈ 6 s
    let model = rect_model(w, h, t, mass, 4, 4, mat);
    let spec = protocol(5e-4, 16.10, 300.0, 4000.0);
    let r = run_protocol(&model, &spec, &implicit(None), 0.5, &[], |_| {}).unwrap();
    let m = thesis_m_gamma(&model, mat.gamma, t);
    let (k, vhat) = quasi_static_field(&model, &m, model.mesh.node_set("top"));
    let n_rel = r.t.iter().position(|&x| x >= spec.t_release()).unwrap();
    let integral = trapz(&r.t[..=n_rel], &r.bottom_force[..=n_rel]);
    let sum_c = mat.c1 + mat.c2 + mat.c3;
    let d_pred = integral / (k * sum_c);
    let d_fe = r.residual_top_center;
    println!("k = {k}, integral = {integral}, sum_c = {sum_c}");
    println!(
        "Eq. 5.2: predicted residual {:.5} mm, FE {:.5} mm",
        d_pred * 1e3,
        d_fe * 1e3
    );
    assert!(((d_fe - d_pred) / d_pred).abs() < 0.01);
    // the whole final shape is the unit held shape scaled by d_pred
    let u = &r.final_state.u;
    let umax = u.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for i in 0..u.len() {
        assert!(
            (u[i] - d_pred * vhat[i]).abs() < 0.01 * umax,
            "dof {i}: {} vs {}",
            u[i],
            d_pred * vhat[i]
        );
    }
}

/// Table 5.1: only γ changes the held shape; every parameter changes the final one.
#[test]
fn held_shape_depends_on_gamma_only() {
    let (w, h, t, mass) = SWEETS1;
    let base = preset("sweets-1-free");
    let spec = protocol(2e-3, 3.0, 10.0, 20.0);
    let run = |m: FiveElement| {
        let model = rect_model(w, h, t, mass, 4, 4, m);
        let r = run_protocol(&model, &spec, &implicit(None), 0.1, &[], |_| {}).unwrap();
        let held = r.shapes.iter().find(|s| s.0 == "held").unwrap().2.clone();
        let fin = r.shapes.iter().find(|s| s.0 == "final").unwrap().2.clone();
        (held, fin, r.peak_bottom_force)
    };
    let dist = |a: &[nalgebra::Vector2<f64>], b: &[nalgebra::Vector2<f64>]| -> f64 {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max)
    };
    let (h0, f0, p0) = run(base);
    let d = spec.applied_displacement();
    let variants: [(&str, FiveElement); 5] = [
        (
            "E1",
            FiveElement {
                E1: 2.0 * base.E1,
                ..base
            },
        ),
        (
            "E2",
            FiveElement {
                E2: 2.0 * base.E2,
                ..base
            },
        ),
        (
            "c1",
            FiveElement {
                c1: 0.3 * base.c1,
                ..base
            },
        ),
        (
            "c2",
            FiveElement {
                c2: 3.0 * base.c2,
                ..base
            },
        ),
        (
            "c3",
            FiveElement {
                c3: 50.0 * base.c3,
                ..base
            },
        ),
    ];
    for (name, m) in variants {
        let (hh, ff, pp) = run(m);
        let dh = dist(&h0, &hh);
        let df = dist(&f0, &ff);
        println!(
            "{name}: held shape moves {:.2e} m, final shape {:.2e} m, peak force {:.4} -> {:.4} N",
            dh, df, p0, pp
        );
        assert!(dh < 1e-6 * d, "{name} changed the held shape by {dh} m");
        assert!(df > 1e-4 * d, "{name} did not change the final shape");
        assert!(
            (pp - p0).abs() > 1e-4 * p0,
            "{name} did not change the force"
        );
    }
    let (hg, _, _) = run(FiveElement { gamma: 0.3, ..base });
    let dg = dist(&h0, &hg);
    println!("gamma: held shape moves {dg:.2e} m");
    assert!(dg > 1e-3 * d);
}

/// RK4 with constraint stabilization (the thesis's method) and the implicit
/// integrator agree on force and shapes.
#[test]
fn runge_kutta_and_implicit_agree() {
    let (w, h, t, mass) = SWEETS1;
    for name in ["sweets-1-dual", "clay-red-08-free"] {
        let mat = preset(name);
        let model = rect_model(w, h, t, mass, 4, 4, mat);
        let spec = protocol(4e-4, 8.0, 6.0, 6.0);
        let a = run_protocol(&model, &spec, &implicit(Some(0.01)), 0.1, &[], |_| {}).unwrap();
        let b = run_protocol(&model, &spec, &rk4(None), 0.1, &[], |_| {}).unwrap();
        let peak = a.peak_bottom_force;
        let mut worst: f64 = 0.0;
        for i in 0..a.t.len() {
            // away from the impulsive transients at the phase changes
            let near = [0.0, spec.t_push, spec.t_release()]
                .iter()
                .any(|&e| (a.t[i] - e).abs() < 0.3);
            if !near {
                worst = worst.max((a.bottom_force[i] - b.bottom_force[i]).abs() / peak);
            }
        }
        let mut worst_shape: f64 = 0.0;
        for (sa, sb) in a.shapes.iter().zip(&b.shapes) {
            assert_eq!(sa.0, sb.0);
            for (p, q) in sa.2.iter().zip(&sb.2) {
                worst_shape = worst_shape.max((p - q).norm());
            }
        }
        let d = spec.applied_displacement();
        println!(
            "{name}: steps implicit {} rk4 {}, force deviation {:.3} % of peak, shape deviation {:.3} % of the push",
            a.steps,
            b.steps,
            100.0 * worst,
            100.0 * worst_shape / d
        );
        assert!(worst < 0.005);
        assert!(worst_shape < 0.005 * d);
    }
}

/// Dual moduli (Eqs. 2.30, 3.59): identical to the c_load model up to
/// release, then a different recovery; far more residual for sweets 1 than
/// with the Table 6.12 set.
#[test]
fn dual_moduli_switch_at_release() {
    let (w, h, t, mass) = SWEETS1;
    let dual = preset("sweets-1-dual");
    let load = dual.loading_equivalent();
    let spec = protocol(2e-4, 28.87, 182.06, 40.0);
    let run = |m: FiveElement| {
        let model = rect_model(w, h, t, mass, 4, 4, m);
        run_protocol(&model, &spec, &implicit(None), 0.1, &[], |_| {}).unwrap()
    };
    let a = run(dual);
    let b = run(load);
    let n_rel = a.t.iter().position(|&x| x >= spec.t_release()).unwrap();
    for i in 0..n_rel {
        assert_eq!(a.bottom_force[i], b.bottom_force[i], "t = {}", a.t[i]);
    }
    let held_a = &a.shapes.iter().find(|s| s.0 == "held").unwrap().2;
    let held_b = &b.shapes.iter().find(|s| s.0 == "held").unwrap().2;
    assert_eq!(held_a, held_b);
    let free = run(preset("sweets-1-free"));
    println!(
        "residual top centre: dual {:.3} mm, c_load only {:.3} mm, Table 6.12 set {:.3} mm (push {:.3} mm)",
        a.residual_top_center * 1e3,
        b.residual_top_center * 1e3,
        free.residual_top_center * 1e3,
        spec.applied_displacement() * 1e3
    );
    assert!(a.residual_top_center > 2.0 * free.residual_top_center);
    assert!((a.residual_top_center - b.residual_top_center).abs() > 0.1 * a.residual_top_center);
    // quasi-statically the FE object is the 1D model in the coordinate of the
    // unit push shape: the 1D dual-moduli residual (Eq. 2.27 with the switch,
    // displacement rate v as "strain" rate) predicts the FE top residual once
    // the unloading branches (τ = (c − α)/E ≈ 0.7 s, 1.4 s) have relaxed
    use rheograsp::rheology::dual::{FiveElement1d, FiveElementParams};
    let one_d = FiveElement1d::new(FiveElementParams {
        e1: dual.E1,
        e2: dual.E2,
        c1: dual.c1,
        c2: dual.c2,
        c3: dual.c3,
        alpha1: dual.alpha1,
        alpha2: dual.alpha2,
    })
    .unwrap();
    let pred = one_d
        .residual_strain(spec.velocity, spec.t_push, spec.t_hold, true)
        .unwrap();
    println!(
        "1D closed-form residual {:.4} mm, FE {:.4} mm",
        pred * 1e3,
        a.residual_top_center * 1e3
    );
    assert!((a.residual_top_center - pred).abs() < 0.01 * pred);
}

/// Gravity adds the object's weight m g to the bottom force (linear
/// superposition, quasi-static); lumped and consistent mass agree.
#[test]
fn gravity_adds_weight_and_mass_matrices_agree() {
    use rheograsp::fem::{MassLumping, ModelOptions};
    use rheograsp::mesh::structured::{rectangle, DiagonalPattern};
    let (w, h, t, mass) = SWEETS1;
    let mat = preset("clay-red-08-free");
    let spec = protocol(2e-4, 5.0, 5.0, 0.0);
    let mut forces = Vec::new();
    for (g, lump) in [
        (0.0, MassLumping::Lumped),
        (9.81, MassLumping::Lumped),
        (0.0, MassLumping::Consistent),
    ] {
        let mesh = rectangle(w, h, 4, 4, DiagonalPattern::Symmetric).unwrap();
        let opts = ModelOptions {
            thickness: t,
            gravity: g,
            mass: lump,
            ..ModelOptions::default()
        };
        let model = FeModel::new(mesh, vec![mat], vec![mass / (w * h * t)], opts).unwrap();
        assert!((model.total_mass() - mass).abs() < 1e-12 * mass);
        let r = run_protocol(&model, &spec, &implicit(None), 0.1, &[], |_| {}).unwrap();
        forces.push((r.bottom_force, r.pusher_force));
    }
    let n = forces[0].0.len();
    for i in n / 2..n {
        // vertical balance of the (quasi-static) object: bottom support up,
        // pusher down: bottom - pusher = m g with gravity, 0 without
        let (b0, p0) = (forces[0].0[i], forces[0].1[i]);
        let (b1, p1) = (forces[1].0[i], forces[1].1[i]);
        assert!((b0 - p0).abs() < 1e-4 * b0, "no gravity: {b0} vs {p0}");
        assert!(
            ((b1 - p1) - mass * 9.81).abs() < 1e-3 * mass * 9.81,
            "gravity: {b1} - {p1} vs m g"
        );
        assert!((forces[2].0[i] - b0).abs() < 1e-6 * b0.abs().max(1e-9));
    }
}

/// A centred push on a mesh symmetric about x = W/2 gives a symmetric
/// held shape, and the bottom force equals the pusher force while holding.
#[test]
fn center_push_is_symmetric() {
    use rheograsp::trial::protocol::PushMode;
    let (w, h, t, mass) = SWEETS1;
    let model = rect_model(w, h, t, mass, 8, 8, preset("clay-average-sumc"));
    let mut spec = protocol(5e-4, 10.0, 20.0, 5.0);
    spec.push = PushMode::Center;
    spec.push_width = Some(0.02);
    let r = run_protocol(&model, &spec, &implicit(None), 0.1, &[], |_| {}).unwrap();
    assert_eq!(
        r.pushed_nodes.len(),
        3,
        "nodes within ±10 mm of the centre on an 8x8 top edge of 58 mm"
    );
    let held = &r.shapes.iter().find(|s| s.0 == "held").unwrap().2;
    for (i, p) in model.mesh.nodes.iter().enumerate() {
        let j = model
            .mesh
            .nodes
            .iter()
            .position(|q| (q[0] - (w - p[0])).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12)
            .unwrap();
        assert!(
            (held[i][0] - (w - held[j][0])).abs() < 1e-9,
            "x mirror of node {i}"
        );
        assert!(
            (held[i][1] - held[j][1]).abs() < 1e-9,
            "y mirror of node {i}"
        );
    }
    let k = r.t.iter().position(|&x| x > 20.0).unwrap();
    assert!((r.bottom_force[k] - r.pusher_force[k]).abs() < 1e-3 * r.pusher_force[k]);
}
