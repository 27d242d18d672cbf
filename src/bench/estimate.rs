//! Parameter estimation on the synthetic clay red-08 experiment (4x4).

use anyhow::Result;
use rheograsp::estimate::bench::run_bench;

pub fn run() -> Result<()> {
    let b = run_bench(true, 3)?;
    println!("parameter estimation (synthetic clay red-08 experiment, 4x4):");
    println!(
        "  gamma estimation: {:.1} ms for the starts 0.15, 0.25, 0.35 ({:?} iterations)",
        b.gamma_seconds * 1e3,
        b.gamma_iterations
    );
    println!(
        "  calculation-based fit: {:.2} ms per start ({:?} iterations)",
        b.calc_ms_per_start, b.calc_iterations
    );
    if let Some(s) = b.sim_seconds_per_start {
        println!(
            "  simulation-based fit of four parameters: {:.2} s per start ({} iterations)",
            s,
            b.sim_iterations.unwrap_or(0)
        );
    }
    Ok(())
}
