//! Errors from reading and checking scenario and hardware files. Every variant names the file;
//! syntax errors carry ron's line and column, semantic ones the field path and its line.

use std::path::PathBuf;

/// Why a scenario could not be used. Displayed as `file:line:col: field: message`.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: cannot read: {source}")]
    Io { file: PathBuf, source: std::io::Error },
    #[error("{file}:{line}:{col}: {message}")]
    Syntax { file: PathBuf, line: usize, col: usize, message: String },
    #[error("{file}:{line}:{col}: {field}: {message}")]
    Invalid { file: PathBuf, line: usize, col: usize, field: String, message: String },
}

impl ScenarioError {
    /// The field path of a semantic error (`swarm.cruise_speed_m_s`), if any.
    pub fn field(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { field, .. } => Some(field),
            _ => None,
        }
    }

    /// The 1-based line the error points at, if any.
    pub fn line(&self) -> Option<usize> {
        match self {
            ScenarioError::Syntax { line, .. } | ScenarioError::Invalid { line, .. } => Some(*line),
            ScenarioError::Io { .. } => None,
        }
    }
}

/// A semantic problem found by validation, before it is located in the source text.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldProblem {
    /// Dotted path with list indices, e.g. `obstacles[1].shape.radius_m`.
    pub field: String,
    pub message: String,
}

impl FieldProblem {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self { field: field.into(), message: message.into() }
    }
}
