//! Loading and validation: raw TOML / JSON → [`Scenario`]. (Stub: being written.)

use super::Scenario;
use std::path::Path;

/// The two accepted file formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// TOML (the primary format; refusals name the line).
    Toml,
    /// The same structure as JSON.
    Json,
}

/// The scenario file as written, before validation.
#[derive(Clone, Debug, Default)]
pub struct RawScenario {}

/// A refused scenario: which field, on which line (TOML), and why.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct ScenarioError {
    /// Path of the offending field, e.g. `uav[2].speed`.
    pub field: Option<String>,
    /// 1-based line in the file, where known.
    pub line: Option<usize>,
    /// What is wrong and how to fix it.
    pub message: String,
}

impl Scenario {
    /// Validate a raw scenario.
    pub fn validate(_raw: RawScenario) -> Result<Scenario, ScenarioError> {
        todo!()
    }
}

/// Parse and validate a scenario from text.
pub fn load_str(_text: &str, _format: Format) -> Result<Scenario, ScenarioError> {
    todo!()
}

/// Read, parse and validate a scenario file (format from the extension: `.json` is JSON, else TOML).
pub fn load_file(_path: &Path) -> Result<Scenario, ScenarioError> {
    todo!()
}
