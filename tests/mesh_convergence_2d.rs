//! Mesh convergence on the thesis's 5.1 setup (0.08 m × 0.08 m, top pushed
//! at 0.002 m/s for 10 s, held 10 s, released, 20 s recovery), 2×2 … 16×16.
//! Reference figures (printed with --nocapture) are committed in
//! tests/reference/mesh_convergence_2d.txt.

mod common;

use common::*;
use rheograsp::material::MaterialPresets;
use rheograsp::trial::protocol::run_protocol;

#[test]
fn mesh_convergence_thesis_5_1() {
    let mat = MaterialPresets::shipped()
        .get("clay-red-08-sumc")
        .unwrap()
        .params;
    let spec = protocol(0.002, 10.0, 10.0, 20.0);
    let mut rows = Vec::new();
    println!(
        "{:>6} {:>8} {:>14} {:>16} {:>16}",
        "mesh", "nodes", "peak F [N]", "F end hold [N]", "residual [mm]"
    );
    for n in [2usize, 4, 8, 16] {
        let model = rect_model(0.08, 0.08, 0.01, 0.08 * 0.08 * 0.01 * 1200.0, n, n, mat);
        let r = run_protocol(&model, &spec, &implicit(None), 0.1, &[], |_| {}).unwrap();
        println!(
            "{:>6} {:>8} {:>14.6} {:>16.6} {:>16.6}",
            format!("{n}x{n}"),
            model.mesh.n_nodes(),
            r.peak_bottom_force,
            r.bottom_force_end_of_hold,
            r.residual_top_center * 1e3
        );
        rows.push((
            r.peak_bottom_force,
            r.bottom_force_end_of_hold,
            r.residual_top_center,
        ));
    }
    // successive differences shrink (the force converges from above, as a
    // stiff coarse mesh overestimates it) and 8x8 is within 3 % of 16x16
    for k in 0..2 {
        let d1 = (rows[k].0 - rows[k + 1].0).abs();
        let d2 = (rows[k + 1].0 - rows[k + 2].0).abs();
        println!(
            "peak-force differences {:.2e} -> {:.2e} (ratio {:.2})",
            d1,
            d2,
            d1 / d2
        );
        assert!(d2 < d1, "no convergence in the peak force");
        assert!(rows[k].0 > rows[k + 1].0, "coarser mesh should be stiffer");
    }
    assert!((rows[2].0 - rows[3].0).abs() / rows[3].0 < 0.03);
    assert!((rows[2].2 - rows[3].2).abs() / rows[3].2 < 0.03);
}
