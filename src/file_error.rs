//! The one error type of every file schema: trial, scene, 3D scene, grasp
//! trial and batch sweep files all report a bad file through [`FileError`],
//! which names the file, the field and what was expected; TOML syntax and
//! type errors carry the line and column (toml's own message). Each
//! subsystem's error enum wraps it (`#[error(transparent)] File(..)`) next
//! to what is its own (a bad instrument, a failed run, an output).

use std::path::Path;

/// A file that cannot be read, parsed or validated.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file cannot be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// Syntax or type error; `message` names the line and column.
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    /// A field has a value outside its range or contradicts another.
    #[error("{file}: field '{field}': {message}")]
    Field {
        file: String,
        field: String,
        message: String,
    },
}

impl FileError {
    /// A field error of `file`.
    pub fn field(
        file: impl Into<String>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        FileError::Field {
            file: file.into(),
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Reads `path` as text.
pub fn read_text(path: &Path) -> Result<String, FileError> {
    std::fs::read_to_string(path).map_err(|source| FileError::Io {
        file: path.display().to_string(),
        source,
    })
}
