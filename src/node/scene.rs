//! Building the served simulation from `[scene]` of the node config.
//!
//! The FE `World` with the URDF hand implements [`NodeSimulation`] in the
//! world/hand modules; this is where the node asks for it. Until that
//! wiring lands, [`build_simulation`] reports that no simulation is
//! available instead of serving something else under the scene's name.

use super::config::NodeConfig;
use super::sim::NodeSimulation;
use std::path::Path;

/// Why the simulation could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SceneBuildError {
    /// The World/hand simulation is not wired into the node yet.
    #[error(
        "the node's scene (hand {hand}, material {material}, {dim}D) needs the World + URDF hand \
         simulation, which is not wired into `rheograsp node` yet (src/node/scene.rs)"
    )]
    NotWired {
        /// `scene.hand_urdf`.
        hand: String,
        /// `scene.material`.
        material: String,
        /// `scene.dimension`.
        dim: u8,
    },
}

/// The simulation `cfg.scene` describes; `config_dir` resolves relative
/// paths.
pub fn build_simulation(
    cfg: &NodeConfig,
    config_dir: &Path,
) -> Result<Box<dyn NodeSimulation>, SceneBuildError> {
    Err(SceneBuildError::NotWired {
        hand: config_dir.join(&cfg.scene.hand_urdf).display().to_string(),
        material: cfg.scene.material.clone(),
        dim: cfg.scene.dimension,
    })
}
