//! `HandSim::step` of the shipped hands (dynamic rapier multibody and
//! kinematic mode): the fingers close while the base lifts, with a contact
//! spring on the parallel gripper's pads, at h = 1 ms.

use anyhow::{Context, Result};
use nalgebra::{Isometry3, Matrix3, Translation3, Vector3};
use rheograsp::hand::sim::BaseMotion;
use rheograsp::hand::{load_urdf_file, HandSim, HandSimOptions, LoadOptions, SimMode, Wrench};
use std::path::Path;
use std::time::Instant;

/// Times `steps` steps per hand and mode; prints µs per step.
pub fn run(urdf_dir: &Path) -> Result<()> {
    let h = 1e-3;
    let steps = 2000;
    println!("hand dynamics (HandSim::step, h = 1 ms, {steps} steps: closing while the base lifts 5 cm):");
    for (file, targets) in [
        ("parallel_gripper.urdf", vec![("left_finger_joint", 0.0)]),
        (
            "three_finger_hand.urdf",
            vec![
                ("left_proximal_joint", 0.8),
                ("left_distal_joint", 0.5),
                ("middle_proximal_joint", -0.3),
                ("middle_distal_joint", 0.4),
                ("right_proximal_joint", 1.0),
                ("right_distal_joint", 1.2),
            ],
        ),
    ] {
        let path = urdf_dir.join(file);
        let model = load_urdf_file(&path, &LoadOptions::default())
            .with_context(|| format!("loading {}", path.display()))?;
        let pads: Vec<usize> = ["left_finger", "right_finger"]
            .iter()
            .filter_map(|n| model.link_index(n))
            .collect();
        for mode in [SimMode::Dynamic, SimMode::Kinematic] {
            let mut q0 = vec![0.0; model.joints.len()];
            if let Some(i) = model.joint_index("left_finger_joint") {
                q0[i] = 0.03;
            }
            model.apply_mimics(&mut q0);
            let mut sim = HandSim::new(
                model.clone(),
                HandSimOptions {
                    mode,
                    initial_positions: Some(q0),
                    ..Default::default()
                },
            )?;
            let mut inputs = sim.targets_by_name(&targets)?;
            let lift = BaseMotion {
                from: Isometry3::identity(),
                to: Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.05), Default::default()),
                start: 0.5,
                duration: 1.0,
            };
            let k = 2e4;
            let t0 = Instant::now();
            for n in 0..steps {
                // a 2e4 N/m spring 20 mm from the closed position on each pad
                let st = sim.state();
                let mut w = vec![Wrench::default(); model.links.len()];
                let mut ks = vec![None; model.links.len()];
                for (side, &li) in pads.iter().enumerate() {
                    let y = (lift.pose_at(st.t).inverse() * st.link_poses[li])
                        .translation
                        .y;
                    let sign = if side == 0 { 1.0 } else { -1.0 };
                    let pen = (0.02 - sign * y).max(0.0);
                    w[li].force =
                        lift.pose_at(st.t).rotation * Vector3::new(0.0, sign * k * pen, 0.0);
                    if pen > 0.0 {
                        ks[li] = Some(Matrix3::from_diagonal(&Vector3::new(0.0, k, 0.0)));
                    }
                }
                inputs.external_wrenches = w;
                inputs.contact_stiffness = ks;
                inputs.base_pose = Some(lift.pose_at((n + 1) as f64 * h));
                sim.step(h, &inputs)?;
            }
            let us = t0.elapsed().as_secs_f64() / steps as f64 * 1e6;
            println!(
                "  {file} ({} links, {} joints), {mode:?}: {us:.1} us per step = {:.0}x real time",
                model.links.len(),
                model.joints.len(),
                h * 1e6 / us
            );
        }
    }
    Ok(())
}
