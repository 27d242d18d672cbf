//! The 3D sweets material 1 slab (12 × 4 × 18 cells, 5,184 tetrahedra),
//! full push-hold-retract-recover protocol, with the Cauchy, co-rotational
//! and Green strain. Replaces the ignored timed test of `tests/`; the
//! figures and this command go in the README.

use super::rss_mb;
use anyhow::Result;
use rheograsp::fem::StrainMeasure;
use rheograsp::scenario::study::bench_3d_slab;

/// Cells of the slab: 12 × 4 × 18 × 6 = 5,184 tetrahedra.
pub const SLAB_DIVISIONS: [usize; 3] = [12, 4, 18];

pub fn run() -> Result<()> {
    println!(
        "3D sweets material 1 slab {}x{}x{} cells, full protocol, one thread:",
        SLAB_DIVISIONS[0], SLAB_DIVISIONS[1], SLAB_DIVISIONS[2]
    );
    println!(
        "{:>14} {:>6} {:>7} {:>6} {:>9} {:>7} {:>8} {:>7} {:>10} {:>12} {:>12} {:>13} {:>14}",
        "strain",
        "tets",
        "nodes",
        "dofs",
        "sim [s]",
        "steps",
        "factor.",
        "newton",
        "wall [s]",
        "x real time",
        "peak F [N]",
        "residual [mm]",
        "peak RSS [MB]"
    );
    for strain in [
        StrainMeasure::Cauchy,
        StrainMeasure::Corotational,
        StrainMeasure::Green,
    ] {
        let b = bench_3d_slab(strain, SLAB_DIVISIONS, None)?;
        println!(
            "{:>14} {:>6} {:>7} {:>6} {:>9.2} {:>7} {:>8} {:>7} {:>10.2} {:>12.1} {:>12.4} {:>13.4} {:>14}",
            strain.name(),
            b.tetrahedra,
            b.nodes,
            b.dofs,
            b.simulated,
            b.steps,
            b.factorizations,
            b.newton_iterations,
            b.wall,
            b.realtime_factor,
            b.peak_bottom_force,
            b.residual_top_center * 1e3,
            rss_mb(b.peak_rss_kib)
        );
    }
    println!("  (peak RSS is the process's high-water mark, so it includes the runs above it)");
    Ok(())
}
