//! Grasp trials: coupling, metrics, errors, bags.

use rheograsp::grasp::script::{load_grasp_trial, run_grasp};
use std::path::Path;

fn shipped(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config/grasp")
        .join(name)
}

#[test]
fn smoke_default() {
    let trial = load_grasp_trial(&shipped("default.toml")).unwrap();
    let run = run_grasp(&trial, &mut (), |_| {}).unwrap();
    println!(
        "steps {} wall {:.3} s peak grip {:.4} N dent {:.4e} m",
        run.steps, run.wall_time, run.peak_grip_force, run.residual_dent
    );
    for s in run.samples.iter().step_by(10) {
        println!(
            "t {:.3} q {:?} e {:?} grip {:.4} table {:?} n_table {}",
            s.t,
            s.joint_positions,
            s.joint_efforts,
            s.grip_force,
            s.support_force,
            s.table_contacts
        );
    }
    println!("{:?}", run.contacts);
}
