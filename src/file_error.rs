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

/// Parses `text` (the contents of `file`) as TOML into `T`; syntax and type
/// errors become [`FileError::Parse`] with toml's line and column.
pub fn parse_toml<T: serde::de::DeserializeOwned>(file: &str, text: &str) -> Result<T, FileError> {
    toml::from_str(text).map_err(|e| FileError::Parse {
        file: file.to_string(),
        message: e.to_string(),
    })
}

/// Reads and parses the TOML file at `path` into `T` ([`read_text`] then
/// [`parse_toml`]).
pub fn load_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, FileError> {
    parse_toml(&path.display().to_string(), &read_text(path)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct T {
        #[allow(dead_code)]
        a: f64,
    }

    #[test]
    fn parse_errors_name_the_file_and_line() {
        let e = parse_toml::<T>("x.toml", "a = 1.0\nb = 2\n").unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("x.toml: "), "{s}");
        assert!(s.contains("line 2"), "{s}");
        assert!(s.contains("unknown field `b`"), "{s}");
    }

    #[test]
    fn missing_file_is_an_io_error_naming_it() {
        let e = load_toml::<T>(Path::new("/nonexistent/y.toml")).unwrap_err();
        assert!(matches!(e, FileError::Io { .. }));
        assert!(e
            .to_string()
            .starts_with("/nonexistent/y.toml: cannot read"));
    }
}
