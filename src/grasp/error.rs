//! Errors of the grasp subsystem: every one names the file and field, the
//! link or the joint it is about.

use crate::hand::HandError;
use crate::world::WorldError;

/// Failures of loading, building or stepping a grasp.
#[derive(Debug, thiserror::Error)]
pub enum GraspError {
    /// The file: unreadable, bad TOML (line and column), or a bad field.
    #[error(transparent)]
    File(#[from] crate::file_error::FileError),
    #[error("{file}: hand: {source}")]
    Hand {
        file: String,
        #[source]
        source: HandError,
    },
    #[error("link '{link}': {message}")]
    Link { link: String, message: String },
    #[error("joint index {index}: {message}")]
    Joint { index: usize, message: String },
    #[error("object: {0}")]
    Object(String),
    #[error("simulation failed: {0}")]
    World(#[from] WorldError),
    #[error("hand simulation failed: {0}")]
    HandStep(#[source] HandError),
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

impl GraspError {
    pub(crate) fn field(file: &str, field: &str, message: impl Into<String>) -> Self {
        GraspError::File(crate::file_error::FileError::Field {
            file: file.to_string(),
            field: field.to_string(),
            message: message.into(),
        })
    }
}
