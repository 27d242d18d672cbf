//! Mesh convergence on the thesis's 5.1 setup (0.08 m × 0.08 m, top pushed
//! at 0.002 m/s for 10 s, held 10 s, released, 20 s recovery), 2×2 … 16×16,
//! material clay-red-08-sumc (Table 6.9, single moduli).
//!
//! Three independent checks and one regression check:
//! * the residual dent at the end is the 1D five-element free recovery
//!   (Eq. 2.27 / 5.2 generalized to a finite recovery time), computed here
//!   from the thesis's closed-form branch stresses: for a full-top push of a
//!   uniform object the FE field is the quasi-static unit field times the 1D
//!   history, so it is the same at every mesh and must equal
//!   [∫σ₁ dt + Σ (c_i/E_i) σ_i(t_end)] / Σc;
//! * the peak bottom force on each mesh is k(γ)·σ₁(t_p) (Eqs. 5.4, 5.5),
//!   with k from the thesis's M_γ (Eq. 3.12–3.14, dense LU in the test);
//! * the observed convergence order of the peak force lies in a band;
//! * every figure agrees with the committed
//!   `tests/reference/mesh_convergence_2d.txt` (regenerate it with
//!   `cargo test --test mesh_convergence_2d -- --nocapture` if the physics
//!   changes on purpose).
//!
//! Catches (tried once by breaking the code, then restored): c3 scaled by
//! 1.1 in the implicit step moves the figures by ≈ 1e-5 relative only
//! (c3 v is tiny against the branch stresses here), which the committed
//! reference comparison (2e-6) catches and the physics checks cannot; a
//! wrong branch update or κ breaks the residual check (2e-4), a wrong
//! element stiffness the k·σ₁ check (0.2 %).

mod common;

use common::*;
use rheograsp::material::MaterialPresets;
use rheograsp::trial::protocol::run_protocol;

const V: f64 = 0.002;
const T_PUSH: f64 = 10.0;
const T_HOLD: f64 = 10.0;
const T_REC: f64 = 20.0;

/// Rows of the committed reference: (n, nodes, peak, end of hold, residual mm).
fn reference() -> Vec<(usize, usize, f64, f64, f64)> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/mesh_convergence_2d.txt"
    );
    let text = std::fs::read_to_string(path).expect("committed reference file");
    text.lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            let n = f.first()?.split_once('x')?.0.parse().ok()?;
            Some((
                n,
                f[1].parse().ok()?,
                f[2].parse().ok()?,
                f[3].parse().ok()?,
                f[4].parse().ok()?,
            ))
        })
        .collect()
}

#[test]
fn mesh_convergence_thesis_5_1() {
    let mat = MaterialPresets::shipped()
        .get("clay-red-08-sumc")
        .unwrap()
        .params;
    assert!(!mat.is_dual());
    let (w, h, thick) = (0.08, 0.08, 0.01);
    let spec = protocol(V, T_PUSH, T_HOLD, T_REC);
    let reference = reference();
    assert_eq!(reference.len(), 4, "reference file has 4 mesh rows");

    let d_pred = free_recovery_1d(&mat, V, T_PUSH, T_HOLD, T_REC);
    let sum_c = mat.c1 + mat.c2 + mat.c3;
    let d_inf = stress_integral_1d(&mat, V, T_PUSH, T_HOLD) / sum_c; // Eq. 5.2, t → ∞
    let d_inf_rec = free_recovery_1d(&mat, V, T_PUSH, T_HOLD, f64::INFINITY);
    assert!(
        (d_inf - d_inf_rec).abs() < 1e-9 * d_inf,
        "two closed forms of Eq. 5.2"
    );
    let sigma_tp: f64 = branch_stresses_1d(&mat, V, T_PUSH, T_PUSH)
        .iter()
        .sum::<f64>()
        + mat.c3 * V;
    println!(
        "1D: residual at t_end {:.6} mm (Eq. 5.2 limit ∫σ₁dt/Σc = {:.6} mm), σ₁(t_p) = {sigma_tp:.4} N/m",
        d_pred * 1e3,
        d_inf * 1e3
    );
    // the limit is larger than the residual after 20 s (still recovering)
    assert!(d_inf < d_pred && d_pred < V * T_PUSH);

    let mut rows = Vec::new();
    println!(
        "{:>6} {:>8} {:>14} {:>16} {:>16}",
        "mesh", "nodes", "peak F [N]", "F end hold [N]", "residual [mm]"
    );
    for (idx, n) in [2usize, 4, 8, 16].into_iter().enumerate() {
        let model = rect_model(w, h, thick, w * h * thick * 1200.0, n, n, mat);
        let r = run_protocol(&model, &spec, &implicit(None), 0.1, &[], |_| {}).unwrap();
        println!(
            "{:>6} {:>8} {:>14.6} {:>16.6} {:>16.6}",
            format!("{n}x{n}"),
            model.mesh.n_nodes(),
            r.peak_bottom_force,
            r.bottom_force_end_of_hold,
            r.residual_top_center * 1e3
        );
        // residual: the 1D free recovery, at every mesh
        let rel = (r.residual_top_center - d_pred).abs() / d_pred;
        assert!(
            rel < 2e-4,
            "{n}x{n}: residual {:.6} mm vs 1D recovery {:.6} mm",
            r.residual_top_center * 1e3,
            d_pred * 1e3
        );
        // peak and end-of-hold force: k(γ) σ₁ (Eqs. 5.4, 5.5)
        let m = thesis_m_gamma(&model, mat.gamma, thick);
        let (k, _) = quasi_static_field(&model, &m, model.mesh.node_set("top"));
        let peak_calc = k * sigma_tp;
        let hold_calc = k * branch_stresses_1d(&mat, V, T_PUSH, T_PUSH + T_HOLD)
            .iter()
            .sum::<f64>();
        assert!(
            (r.peak_bottom_force - peak_calc).abs() < 2e-3 * peak_calc,
            "{n}x{n}: peak {} vs k σ₁ = {peak_calc}",
            r.peak_bottom_force
        );
        assert!(
            (r.bottom_force_end_of_hold - hold_calc).abs() < 2e-3 * hold_calc,
            "{n}x{n}: end of hold {} vs k σ₁ = {hold_calc}",
            r.bottom_force_end_of_hold
        );
        // committed figures (printed to 6 decimals: compare to 2e-6 relative)
        let (rn, rnodes, rpeak, rhold, rres) = reference[idx];
        assert_eq!((rn, rnodes), (n, model.mesh.n_nodes()));
        for (what, got, want) in [
            ("peak", r.peak_bottom_force, rpeak),
            ("end of hold", r.bottom_force_end_of_hold, rhold),
            ("residual", r.residual_top_center * 1e3, rres),
        ] {
            assert!(
                (got - want).abs() <= 2e-6 * want.abs() + 1.5e-6,
                "{n}x{n} {what}: {got:.6} vs committed {want:.6}"
            );
        }
        rows.push(r.peak_bottom_force);
    }
    // observed order p = log2(|F_h − F_{h/2}| / |F_{h/2} − F_{h/4}|). Linear
    // triangles give O(h²) for the energy-like reaction on smooth solutions;
    // the bottom corners (both components fixed, free sides, γ = 0.29) carry
    // a stress singularity that lowers it. The band [0.9, 2.1] rejects a
    // non-converging (p ≈ 0) or wrongly assembled mesh family while allowing
    // the singular rate; the force converges from above (a coarse mesh is
    // stiffer).
    for k in 0..2 {
        let d1 = rows[k] - rows[k + 1];
        let d2 = rows[k + 1] - rows[k + 2];
        let p = (d1 / d2).log2();
        println!(
            "peak-force differences {d1:.2e} -> {d2:.2e} (ratio {:.2}, order {p:.2})",
            d1 / d2
        );
        assert!(d1 > 0.0 && d2 > 0.0, "coarser mesh should be stiffer");
        assert!(
            (0.9..=2.1).contains(&p),
            "observed order {p:.2} outside [0.9, 2.1]"
        );
    }
    // Richardson estimate of the converged peak with the last observed order
    let p = ((rows[1] - rows[2]) / (rows[2] - rows[3])).log2();
    let f_inf = rows[3] - (rows[2] - rows[3]) / (2f64.powf(p) - 1.0);
    println!("Richardson extrapolated peak {f_inf:.4} N");
    assert!(
        (rows[3] - f_inf) / f_inf < 0.01,
        "16x16 within 1 % of the extrapolated peak"
    );
}
