//! The shipped contact scenes: Fig. 4.5 semicircle and the Fig. 4.9
//! remeshing step.

use anyhow::Result;
use rheograsp::scene::contact_benchmark;
use std::path::Path;

/// Times the scenes of `scene_dir` (the shipped config/scenes/).
pub fn run(scene_dir: &Path) -> Result<()> {
    let b = contact_benchmark(scene_dir)?;
    println!("contact scenes ({}):", scene_dir.display());
    println!(
        "  Fig. 4.5 semicircle, {} nodes: {:.2} s simulated in {:.3} s wall = {:.0}x real time",
        b.fig45_nodes, b.fig45_simulated, b.fig45_wall, b.fig45_realtime_factor
    );
    println!(
        "  Fig. 4.5 World::step during the hold ({} nodes in contact, no contact changes): {:.1} us by superposition, {:.1} us with the contact rows in the KKT system",
        b.world_step_contacts,
        b.world_step_wall * 1e6,
        b.world_step_wall_kkt * 1e6
    );
    println!(
        "  Fig. 4.9 remeshing step: {:.3} ms ({} -> {} nodes; the remesh and transfer alone, the span timed before World: {:.3} ms)",
        b.remesh_wall * 1e3,
        b.remesh_nodes_before,
        b.remesh_nodes_after,
        b.remesh_only_wall * 1e3
    );
    Ok(())
}
