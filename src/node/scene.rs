//! The simulation `rheograsp node` serves: the FE object and the URDF hand
//! of [`crate::grasp::GraspSim`], built from `[scene]` of the node config
//! (the schema of a grasp trial's `[scene]`, see `config/grasp/`), behind
//! the [`NodeSimulation`] boundary.
//!
//! [`GraspNodeSim`] adapts [`GraspSim`]: joints are the URDF's non-fixed
//! joints (mimic joints included, as robot_state_publisher lists them; they
//! cannot be commanded), contact links the URDF links with collisions, and
//! every URDF joint is a frame on `/tf` (moving) or `/tf_static` (fixed),
//! plus `world → root link` (the hand base) on `/tf_static`.

use super::config::NodeConfig;
use super::sim::{
    FrameSpec, JointCommand, LinkContact, NodeSimulation, Rejected, Snapshot, StepFailed,
};
use crate::grasp::{resolve_scene, GraspError, GraspScene, GraspSim};
use crate::hand::model::JointKind;
use nalgebra::Isometry3;
use std::path::Path;
use std::sync::Arc;

/// Why the simulation could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneBuildError {
    /// `[scene]` does not resolve (a bad field, a missing URDF or mesh,
    /// an unknown material), or the coupled simulation cannot start.
    #[error("node config {file}: [scene]: {source}")]
    Scene {
        /// The node config file.
        file: String,
        /// What the grasp scene resolver or GraspSim said.
        source: Box<GraspError>,
    },
}

/// The simulation `cfg.scene` describes. `config_file` is the node config
/// (relative paths of `[scene]` resolve from its folder; it also names the
/// file in errors). The scene's `dt` is replaced by the node's step
/// `1/clock.physics_rate`.
pub fn build_simulation(
    cfg: &NodeConfig,
    config_file: &Path,
) -> Result<Box<dyn NodeSimulation>, SceneBuildError> {
    Ok(Box::new(GraspNodeSim::from_config(cfg, config_file)?))
}

/// [`GraspSim`] as a [`NodeSimulation`].
pub struct GraspNodeSim {
    sim: GraspSim,
    frames: Vec<FrameSpec>,
    /// (parent link, child link) of each moving frame, order of `frames`.
    moving: Vec<(usize, usize)>,
    contact_link_ids: Vec<usize>,
    actuated: Vec<bool>,
    triangles: Arc<Vec<[u32; 3]>>,
    world_frame: String,
}

impl GraspNodeSim {
    /// Resolve `cfg.scene` (paths relative to `config_file`'s folder) and
    /// build the coupled simulation.
    pub fn from_config(cfg: &NodeConfig, config_file: &Path) -> Result<Self, SceneBuildError> {
        let file = config_file.display().to_string();
        let base = config_file.parent().unwrap_or(Path::new(""));
        let mut scene_cfg = cfg.scene.clone();
        scene_cfg.dt = cfg.step().min(0.05);
        let err = |source: Box<GraspError>| SceneBuildError::Scene {
            file: file.clone(),
            source,
        };
        let scene = resolve_scene(&scene_cfg, &file, base).map_err(|e| err(Box::new(e)))?;
        Self::new(&scene, &cfg.ros.world_frame).map_err(err)
    }

    /// Build from a resolved scene; `world_frame` is the parent of the
    /// hand's root link on `/tf_static`.
    pub fn new(scene: &GraspScene, world_frame: &str) -> Result<Self, Box<GraspError>> {
        let sim = GraspSim::new(scene).map_err(Box::new)?;
        let model = sim.hand_model();
        let mut frames = vec![FrameSpec {
            parent: world_frame.to_string(),
            child: model.links[model.root].name.clone(),
            fixed: Some(scene.base_pose),
        }];
        let mut moving = Vec::new();
        for j in &model.joints {
            let fixed = (j.kind == JointKind::Fixed).then_some(j.x_pj);
            if fixed.is_none() {
                moving.push((j.parent, j.child));
            }
            frames.push(FrameSpec {
                parent: model.links[j.parent].name.clone(),
                child: model.links[j.child].name.clone(),
                fixed,
            });
        }
        let contact_link_ids = sim
            .contact_links()
            .iter()
            .map(|n| {
                model
                    .link_index(n)
                    .expect("GraspSim's contact links are links of its model")
            })
            .collect();
        let actuated = (0..sim.joint_names().len())
            .map(|j| sim.is_actuated(j))
            .collect();
        let triangles = Arc::new(sim.surface_triangles());
        Ok(Self {
            sim,
            frames,
            moving,
            contact_link_ids,
            actuated,
            triangles,
            world_frame: world_frame.to_string(),
        })
    }

    /// The wrapped simulation.
    pub fn grasp_sim(&self) -> &GraspSim {
        &self.sim
    }

    /// The world frame name it was built with.
    pub fn world_frame(&self) -> &str {
        &self.world_frame
    }
}

impl NodeSimulation for GraspNodeSim {
    fn joint_names(&self) -> &[String] {
        self.sim.joint_names()
    }
    fn contact_links(&self) -> &[String] {
        self.sim.contact_links()
    }
    fn frames(&self) -> &[FrameSpec] {
        &self.frames
    }
    fn urdf(&self) -> &str {
        self.sim.urdf_text()
    }
    fn is_actuated(&self, joint: usize) -> bool {
        self.actuated.get(joint).copied().unwrap_or(false)
    }
    fn apply(&mut self, cmd: &JointCommand) -> Result<(), Rejected> {
        // whole or nothing: check every target before setting any
        let names = self.sim.joint_names();
        for t in &cmd.targets {
            let name = names.get(t.joint).map_or("?", |s| s.as_str());
            if !self.is_actuated(t.joint) {
                return Err(Rejected {
                    reason: format!("joint {name:?} is a mimic joint: command its leader"),
                });
            }
            if !t.position.is_finite() || t.max_effort.is_some_and(|e| !(e > 0.0 && e.is_finite()))
            {
                return Err(Rejected {
                    reason: format!(
                        "joint {name:?}: target {} / max effort {:?} not finite and > 0",
                        t.position, t.max_effort
                    ),
                });
            }
        }
        for t in &cmd.targets {
            self.sim
                .set_target(t.joint, t.position, t.max_effort)
                .map_err(|e| Rejected {
                    reason: e.to_string(),
                })?;
        }
        Ok(())
    }
    fn step(&mut self, h: f64) -> Result<Snapshot, StepFailed> {
        self.sim.step(h).map_err(|e| StepFailed {
            reason: e.to_string(),
        })?;
        Ok(self.snapshot())
    }
    fn reset(&mut self) {
        self.sim.reset();
    }
    #[allow(non_snake_case)] // frame-named values (f_W, support_force_W)
    fn snapshot(&self) -> Snapshot {
        let poses: Vec<Isometry3<f64>> =
            self.sim.link_poses().into_iter().map(|(_, x)| x).collect();
        let moving_transforms = self
            .moving
            .iter()
            .map(|&(p, c)| poses[p].inverse() * poses[c])
            .collect();
        let contacts = self
            .sim
            .link_wrenches()
            .into_iter()
            .zip(&self.contact_link_ids)
            .map(|((f_W, tau_W, touching), &l)| LinkContact {
                X_WL: poses[l],
                f_W,
                tau_W,
                touching,
            })
            .collect();
        let (support_force_W, support_torque_W) = self.sim.support_wrench();
        let node_positions = self.sim.node_positions();
        let triangles = if self
            .triangles
            .iter()
            .flatten()
            .all(|&i| (i as usize) < node_positions.len())
        {
            self.triangles.clone()
        } else {
            Arc::new(self.sim.surface_triangles())
        };
        Snapshot {
            time: self.sim.time(),
            step: self.sim.steps() as u64,
            joint_position: self.sim.joint_positions(),
            joint_velocity: self.sim.joint_velocities(),
            joint_effort: self.sim.joint_efforts(),
            joint_target: self.sim.joint_targets(),
            moving_transforms,
            contacts,
            support_force_W,
            support_torque_W,
            node_positions,
            node_contact: self.sim.node_contact(),
            surface_triangles: triangles,
        }
    }
}
