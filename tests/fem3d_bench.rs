//! The 3D benchmark (sweets material 1 protocol, ≥ 5000 tetrahedra), run
//! on demand: `cargo test --release --test fem3d_bench -- --ignored --nocapture`.
//! It asserts the speed targets of the issue (one core, release build).

use rheograsp::fem::StrainMeasure;
use rheograsp::scenario::study::bench_3d_slab;

#[test]
#[ignore]
fn bench_sweets_slab_3d() {
    let div = [12, 4, 18]; // 5184 tetrahedra
    for (s, target) in [
        (StrainMeasure::Cauchy, 20.0),
        (StrainMeasure::Corotational, 5.0),
        (StrainMeasure::Green, 1.0),
    ] {
        let b = bench_3d_slab(s, div, None).unwrap();
        println!(
            "{s:?}: {} tets, {} dofs, {:.1} s simulated in {:.2} s wall = {:.1}x real time, {} steps, peak force {:.4} N, residual {:.3} mm, peak RSS {:?} KiB",
            b.tetrahedra, b.dofs, b.simulated, b.wall, b.realtime_factor, b.steps, b.peak_bottom_force, 1e3 * b.residual_top_center, b.peak_rss_kib
        );
        assert!(b.tetrahedra >= 5000);
        assert!(
            b.realtime_factor >= target,
            "{s:?}: {:.1}x < {target}x",
            b.realtime_factor
        );
    }
}
