//! The sweep file (`SWEEP.ron`).

use std::path::{Path, PathBuf};

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::scenario::ScenarioError;

/// A sweep: a base scenario and the parameters to vary.
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[serde(rename = "Sweep")]
pub struct SweepSpec {
    /// Short name; also the default output folder `runs/<name>/`.
    pub name: String,
    /// The base scenario, relative to the sweep file.
    pub base: PathBuf,
    /// Every combination of the parameters' values, or a random sample.
    #[serde(default)]
    pub mode: SampleMode,
    /// The varied fields (at least one).
    pub parameters: Vec<Parameter>,
}

/// Every combination, or a seeded random sample.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize, schemars::JsonSchema)]
pub enum SampleMode {
    /// Every combination of the parameters' values.
    #[default]
    Grid,
    /// `samples` runs, each parameter drawn from its values or its range.
    Random {
        /// Runs drawn (at least one).
        samples: u32,
        /// Seed of the draws.
        seed: u64,
    },
}

/// One varied field: listed `values` (grid and random), or a `range` sampled uniformly (random only;
/// a grid takes `steps` evenly spaced values from it).
#[derive(Debug, Clone, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// The scenario field, as a path: `radio.loss_probability`, `swarm.agents`, `seed`, `policy`.
    pub path: String,
    /// The values it takes.
    #[serde(default)]
    pub values: Vec<SweepValue>,
    /// Lowest and highest value, instead of `values`.
    #[serde(default)]
    pub range: Option<(f64, f64)>,
    /// Values a grid takes from `range`.
    #[serde(default = "default_steps")]
    pub steps: u32,
}

fn default_steps() -> u32 {
    3
}

/// A parameter value: `true`, `3`, `0.1` or `"Adaptive"` (a choice's variant by name).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum SweepValue {
    /// Yes or no.
    Bool(bool),
    /// A whole number.
    Int(i64),
    /// A number.
    Float(f64),
    /// Text, or a variant's name.
    Text(String),
}

impl SweepValue {
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            SweepValue::Bool(b) => (*b).into(),
            SweepValue::Int(i) => (*i).into(),
            SweepValue::Float(x) => serde_json::Number::from_f64(*x).map_or(serde_json::Value::Null, serde_json::Value::Number),
            SweepValue::Text(s) => s.clone().into(),
        }
    }
}

impl std::fmt::Display for SweepValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SweepValue::Bool(b) => write!(f, "{b}"),
            SweepValue::Int(i) => write!(f, "{i}"),
            SweepValue::Float(x) => write!(f, "{x}"),
            SweepValue::Text(s) => write!(f, "{s}"),
        }
    }
}

impl Parameter {
    /// The values a grid takes.
    pub fn grid_values(&self) -> Vec<SweepValue> {
        match self.range {
            Some((lo, hi)) if self.values.is_empty() => {
                let n = self.steps.max(1);
                (0..n).map(|k| SweepValue::Float(if n == 1 { lo } else { lo + (hi - lo) * f64::from(k) / f64::from(n - 1) })).collect()
            }
            _ => self.values.clone(),
        }
    }

    /// One random value.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> SweepValue {
        use rand::RngExt;
        match self.range {
            Some((lo, hi)) if self.values.is_empty() => SweepValue::Float(super::uniform(rng, lo, hi)),
            _ => self.values[rng.random_range(0..self.values.len().max(1)).min(self.values.len().saturating_sub(1))].clone(),
        }
    }
}

/// A sweep file read and checked, with its base scenario loaded.
#[derive(Debug, Clone)]
pub struct LoadedSweep {
    /// The path errors name (a bundled sweep's repository path).
    pub path: PathBuf,
    pub text: String,
    pub spec: SweepSpec,
    pub base: crate::scenario::LoadedScenario,
}

impl LoadedSweep {
    /// A problem with parameter `k` of a planned run, pointed at where the sweep file names it.
    pub fn parameter_error(&self, k: Option<usize>, message: String) -> ScenarioError {
        let field = k.map_or("parameters".to_string(), |k| format!("parameters[{k}]"));
        let (line, col) = crate::scenario::locate(&self.text, &field).unwrap_or((1, 1));
        ScenarioError::Invalid { file: self.path.clone(), line, col, field, message }
    }
}

/// Reads and checks a sweep file (from disk, or bundled), then its base scenario (relative to
/// the sweep file) and every planned run's scenario: errors name the file, line and column.
pub fn load_sweep_with_base(path: &Path, assets: &crate::scenario::Assets) -> Result<LoadedSweep, ScenarioError> {
    let (path, text) = crate::scenario::read_scenario_text(path)?;
    let spec = parse_sweep(&path, &text)?;
    let base_path = path.parent().unwrap_or(Path::new(".")).join(&spec.base);
    let base = crate::scenario::load(&base_path, assets)?;
    let loaded = LoadedSweep { path, text, spec, base };
    for run in super::plan(&loaded.spec) {
        if let Err(e) = super::apply(&loaded.base, &run) {
            let k = loaded.spec.parameters.iter().position(|p| e.contains(&p.path));
            return Err(loaded.parameter_error(k, e));
        }
    }
    Ok(loaded)
}

/// Reads and checks a sweep file; errors name the file, line and column or the field.
pub fn load_sweep(path: &Path) -> Result<SweepSpec, ScenarioError> {
    let (path, text) = crate::scenario::read_scenario_text(path)?;
    parse_sweep(&path, &text)
}

fn parse_sweep(path: &Path, src: &str) -> Result<SweepSpec, ScenarioError> {
    let spec: SweepSpec = crate::scenario::parse(path, src, &ron::Options::default())?;
    let invalid = |field: String, message: String| {
        let (line, col) = crate::scenario::locate(src, &field).unwrap_or((1, 1));
        ScenarioError::Invalid { file: path.to_path_buf(), line, col, field, message }
    };
    if spec.parameters.is_empty() {
        return Err(invalid("parameters".into(), "must name at least one parameter".into()));
    }
    for (k, p) in spec.parameters.iter().enumerate() {
        if p.values.is_empty() && p.range.is_none() {
            return Err(invalid(format!("parameters[{k}]"), format!("{}: give values or a range", p.path)));
        }
        if let Some((lo, hi)) = p.range
            && !(lo.is_finite() && hi.is_finite() && lo <= hi)
        {
            return Err(invalid(format!("parameters[{k}].range"), format!("({lo}, {hi}) is not a finite range")));
        }
    }
    if let SampleMode::Random { samples: 0, .. } = spec.mode {
        return Err(invalid("mode".into(), "a random sample needs at least one run".into()));
    }
    Ok(spec)
}
