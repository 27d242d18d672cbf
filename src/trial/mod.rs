//! Push–hold–release trials (thesis 5.1, 6.1–6.2): configuration, the
//! protocol driver, and output files.

pub mod config;
pub mod output;
pub mod protocol;

pub use config::{load_trial, ResolvedTrial, TrialConfig, TrialError};
pub use protocol::{run_protocol, ProtocolResult, ProtocolSpec, PushMode};
pub mod plots;

/// Meshes a polygon object (see [`crate::mesh::polygon`]).
pub(crate) fn polygon_mesh(trial: &ResolvedTrial) -> Result<crate::mesh::Mesh<2>, String> {
    let _ = trial;
    Err("polygon outlines are not available in this build".to_string())
}
