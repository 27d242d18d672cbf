//! The 2D protocol trial on several structured meshes.

use super::TrialSweep;
use anyhow::Result;
use rheograsp::trial::output::run_trial;

/// Times `sweep.trial` on each mesh `sweep.repeat` times and prints the
/// median wall time, the real-time factor and the peak force.
pub fn run(sweep: &TrialSweep) -> Result<()> {
    let total = sweep.trial.config.protocol.total_time();
    let repeat = sweep.repeat.max(1);
    println!(
        "bench: {} ({}), simulated time {:.2} s, integrator {}, median of {} runs, one thread",
        sweep.trial.config.name,
        sweep.path.display(),
        total,
        sweep.integrator,
        repeat
    );
    println!(
        "{:>8} {:>7} {:>9} {:>8} {:>12} {:>14} {:>14}",
        "mesh", "nodes", "elements", "steps", "wall [ms]", "x real time", "peak F [N]"
    );
    for grid in &sweep.meshes {
        let mut t = sweep.trial.clone();
        t.config.object.mesh = Some(vec![grid.nx, grid.ny]);
        let mut times = Vec::with_capacity(repeat);
        let mut run = run_trial(&t, |_| {})?;
        times.push(run.wall_time);
        for _ in 1..repeat {
            run = run_trial(&t, |_| {})?;
            times.push(run.wall_time);
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        println!(
            "{:>8} {:>7} {:>9} {:>8} {:>12.2} {:>14.0} {:>14.5}",
            grid.to_string(),
            run.model.mesh.n_nodes(),
            run.model.mesh.n_elements(),
            run.result.steps,
            median * 1e3,
            total / median,
            run.result.peak_bottom_force
        );
    }
    Ok(())
}
