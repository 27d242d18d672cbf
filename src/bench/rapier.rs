//! rapier's FEM soft body on the same 3D slab (`--features rapier-compare`).

use anyhow::Result;

#[cfg(feature = "rapier-compare")]
pub fn run(dt: f64) -> Result<()> {
    let f = rheograsp::compare::rapier_slab_benchmark(super::fem3d::SLAB_DIVISIONS, dt)?;
    println!(
        "rapier3d-f64 soft body (co-rotational, elastic E = E1 + E2), same slab: {} tets, {} steps of {} s, {:.2} s wall = {:.2}x real time, peak RSS {} MB",
        f.tets,
        f.steps,
        f.dt,
        f.wall_s,
        f.realtime_factor,
        super::rss_mb(f.peak_rss_kib)
    );
    println!("  notes: {}", f.notes);
    Ok(())
}

#[cfg(not(feature = "rapier-compare"))]
pub fn run(_dt: f64) -> Result<()> {
    anyhow::bail!("--rapier: this binary was built without the rapier comparison; rebuild with `cargo run --release --features rapier-compare -- bench --rapier 0.01`")
}
