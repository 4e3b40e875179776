//! Scenario files: the RON schema, loading (with ron's line and column on syntax errors),
//! semantic validation (with the field path and its line), and hardware profiles.

mod error;
mod hardware;
mod locate;
mod schema;
mod validate;

pub use error::{FieldProblem, ScenarioError};
pub use hardware::{BatteryProfile, ComputeProfile, HardwareProfile, LidarProfile, RadioProfile};
pub use locate::locate;
pub use schema::*;
pub use validate::validate;

use std::path::{Path, PathBuf};

/// A scenario that passed every check, with the hardware profile it names.
#[derive(Debug, Clone)]
pub struct LoadedScenario {
    pub path: PathBuf,
    pub scenario: Scenario,
    pub hardware: HardwareProfile,
}

fn ron_options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

fn parse<T: serde::de::DeserializeOwned>(file: &Path, src: &str) -> Result<T, ScenarioError> {
    ron_options().from_str::<T>(src).map_err(|e| ScenarioError::Syntax {
        file: file.to_path_buf(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: e.code.to_string(),
    })
}

fn read(file: &Path) -> Result<String, ScenarioError> {
    std::fs::read_to_string(file).map_err(|source| ScenarioError::Io { file: file.to_path_buf(), source })
}

fn invalid(file: &Path, src: &str, p: FieldProblem) -> ScenarioError {
    let (line, col) = locate(src, &p.field).unwrap_or((1, 1));
    ScenarioError::Invalid { file: file.to_path_buf(), line, col, field: p.field, message: p.message }
}

/// Parses and validates scenario text; `file` names it in errors.
pub fn parse_scenario(file: &Path, src: &str) -> Result<Scenario, ScenarioError> {
    let scenario: Scenario = parse(file, src)?;
    validate(&scenario).map_err(|p| invalid(file, src, p))?;
    Ok(scenario)
}

/// Where hardware profiles live by default: the crate's own `assets/hardware`.
pub fn default_assets_dir() -> PathBuf {
    std::env::var_os("ECOSWARM_ASSETS").map(PathBuf::from).unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("assets"))
}

/// Reads a scenario file and the hardware profile it names from `assets/hardware/`.
pub fn load(path: &Path, assets: &Path) -> Result<LoadedScenario, ScenarioError> {
    let src = read(path)?;
    let scenario = parse_scenario(path, &src)?;
    let profile_path = assets.join("hardware").join(format!("{}.ron", scenario.hardware));
    let valid_name = scenario.hardware.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') && !scenario.hardware.is_empty();
    if !valid_name || !profile_path.is_file() {
        let known = known_profiles(assets);
        return Err(invalid(
            path,
            &src,
            FieldProblem::new("hardware", format!("unknown hardware profile {:?} (known: {})", scenario.hardware, known.join(", "))),
        ));
    }
    let profile_src = read(&profile_path)?;
    let hardware: HardwareProfile = parse(&profile_path, &profile_src)?;
    validate::validate_hardware(&hardware).map_err(|p| invalid(&profile_path, &profile_src, p))?;
    Ok(LoadedScenario { path: path.to_path_buf(), scenario, hardware })
}

fn known_profiles(assets: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(assets.join("hardware"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_suffix(".ron")).map(str::to_string))
        .collect();
    names.sort();
    names
}
