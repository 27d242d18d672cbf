//! Named material parameter sets (thesis Tables 6.9–6.13), shipped in
//! `config/materials.toml` and compiled into the binary, plus user files in
//! the same format.

use super::{FiveElement, MaterialError};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The shipped presets file, compiled in.
pub const SHIPPED_PRESETS: &str = include_str!("../../config/materials.toml");

/// Problems with a presets file or a preset name.
#[derive(Debug, thiserror::Error)]
pub enum PresetError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: preset '{name}': {source}")]
    Invalid {
        file: String,
        name: String,
        #[source]
        source: MaterialError,
    },
    #[error("unknown material preset '{name}' (known: {known})")]
    Unknown { name: String, known: String },
    #[error("{file}: holds {count} presets; name one with `preset = \"...\"`")]
    Ambiguous { file: String, count: usize },
}

/// One preset: parameters plus provenance.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    pub name: String,
    pub description: String,
    pub source: String,
    pub params: FiveElement,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
struct PresetEntry {
    #[serde(default)]
    description: String,
    #[serde(default)]
    source: String,
    gamma: f64,
    E1: f64,
    E2: f64,
    c1: f64,
    c2: f64,
    c3: f64,
    #[serde(default)]
    alpha1: f64,
    #[serde(default)]
    alpha2: f64,
    /// Informational Σc of the constrained fits (Pa·s); not used.
    #[serde(default)]
    #[allow(dead_code)]
    sum_c: Option<f64>,
}

/// A set of named presets.
#[derive(Debug, Clone, Default)]
pub struct MaterialPresets {
    pub presets: BTreeMap<String, Preset>,
}

impl MaterialPresets {
    /// The presets compiled into the binary.
    pub fn shipped() -> Self {
        Self::parse(SHIPPED_PRESETS, "config/materials.toml")
            .expect("the shipped config/materials.toml is valid (checked by tests)")
    }

    /// Reads a presets file (tables keyed by preset name).
    pub fn load(path: &Path) -> Result<Self, PresetError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| PresetError::Io {
            file: file.clone(),
            source,
        })?;
        Self::parse(&text, &file)
    }

    /// Parses presets text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, PresetError> {
        let entries: BTreeMap<String, PresetEntry> =
            toml::from_str(text).map_err(|e| PresetError::Parse {
                file: file.to_string(),
                message: e.to_string(),
            })?;
        let mut presets = BTreeMap::new();
        for (name, e) in entries {
            let params = FiveElement {
                gamma: e.gamma,
                E1: e.E1,
                E2: e.E2,
                c1: e.c1,
                c2: e.c2,
                c3: e.c3,
                alpha1: e.alpha1,
                alpha2: e.alpha2,
            };
            params.validate().map_err(|source| PresetError::Invalid {
                file: file.to_string(),
                name: name.clone(),
                source,
            })?;
            presets.insert(
                name.clone(),
                Preset {
                    name,
                    description: e.description,
                    source: e.source,
                    params,
                },
            );
        }
        Ok(Self { presets })
    }

    /// Looks a preset up by name.
    pub fn get(&self, name: &str) -> Result<&Preset, PresetError> {
        self.presets.get(name).ok_or_else(|| PresetError::Unknown {
            name: name.to_string(),
            known: self.presets.keys().cloned().collect::<Vec<_>>().join(", "),
        })
    }

    /// The only preset of a single-preset file.
    pub fn single(&self, file: &str) -> Result<&Preset, PresetError> {
        if self.presets.len() == 1 {
            Ok(self.presets.values().next().unwrap())
        } else {
            Err(PresetError::Ambiguous {
                file: file.to_string(),
                count: self.presets.len(),
            })
        }
    }

    /// TOML text of one preset in the presets-file format (what `estimate`
    /// writes and trials accept).
    pub fn to_toml(name: &str, description: &str, source: &str, p: &FiveElement) -> String {
        format!(
            "# rheograsp material preset (SI units: Pa, Pa s). c_load = c + alpha, c_unload = c - alpha.\n\
             [{name}]\n\
             description = {description:?}\n\
             source = {source:?}\n\
             gamma = {:e}\n\
             E1 = {:e}\n\
             E2 = {:e}\n\
             c1 = {:e}\n\
             c2 = {:e}\n\
             c3 = {:e}\n\
             alpha1 = {:e}\n\
             alpha2 = {:e}\n",
            p.gamma, p.E1, p.E2, p.c1, p.c2, p.c3, p.alpha1, p.alpha2
        )
    }
}
