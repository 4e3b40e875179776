//! Scenario files: the RON schema, loading (with ron's line and column on syntax errors),
//! semantic validation (with the field path and its line), and hardware profiles.

mod bundled;
mod error;
mod hardware;
mod locate;
mod ranges;
pub mod reference;
mod schema;
mod shift;
mod syntax;
mod validate;

pub use bundled::{Assets, SCENARIOS as BUNDLED_SCENARIOS, scenario_names};
pub use error::{FieldProblem, ScenarioError};
pub use hardware::{BatteryProfile, ComputeProfile, HardwareProfile, LidarProfile, PropulsionProfile, RadioProfile};
pub use locate::locate;
pub use ranges::SwarmRanges;
pub use schema::*;
pub use syntax::first_identifier;
pub use validate::{validate, validate_links};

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

/// Deserialises RON text; an error names the field it was in (`swarm.agents`) and its line and
/// column, as validation errors do.
pub(crate) fn parse<T: serde::de::DeserializeOwned>(file: &Path, src: &str, options: &ron::Options) -> Result<T, ScenarioError> {
    let syntax = |e: ron::error::SpannedError, path: String| {
        let (line, col) = (e.span.start.line, e.span.start.col);
        let path = if path == "." || path == "?" { String::new() } else { path };
        // Between two fields serde's path is the enclosing struct's: add the field just written,
        // when what stands there continues its value (`10.5` where a whole number was read);
        // stray punctuation stays a plain syntax error.
        let field = if syntax::between_fields(&e.code) && syntax::continues_value(src, line, col) {
            match syntax::field_before(src, line, col) {
                Some(last) if path.is_empty() => last,
                Some(last) if path != last && !path.ends_with(&format!(".{last}")) => format!("{path}.{last}"),
                _ => path,
            }
        } else {
            path
        };
        let message = syntax::explain(&e.code, src, line, col);
        if field.is_empty() {
            ScenarioError::Syntax { file: file.to_path_buf(), line, col, message }
        } else {
            ScenarioError::Invalid { file: file.to_path_buf(), line, col, field, message }
        }
    };
    let mut de = ron::Deserializer::from_str_with_options(src, options).map_err(|e| syntax(e, String::new()))?;
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        let spanned = de.span_error(e.into_inner());
        syntax(spanned, field)
    })?;
    de.end().map_err(|e| syntax(de.span_error(e), String::new()))?;
    Ok(value)
}

fn invalid(file: &Path, src: &str, p: FieldProblem) -> ScenarioError {
    let (line, col) = locate(src, &p.field).unwrap_or((1, 1));
    ScenarioError::Invalid { file: file.to_path_buf(), line, col, field: p.field, message: p.message }
}

/// Parses and validates scenario text; `file` names it in errors. A sweep file is refused with
/// a message that says so (`ecoswarm validate` checks sweep files itself).
pub fn parse_scenario(file: &Path, src: &str) -> Result<Scenario, ScenarioError> {
    if syntax::first_identifier(src) == Some("Sweep") {
        return Err(ScenarioError::Syntax {
            file: file.to_path_buf(),
            line: 1,
            col: 1,
            message: "this is a sweep file, not a scenario (run it with `ecoswarm sweep`)".into(),
        });
    }
    let scenario: Scenario = parse(file, src, &ron_options())?;
    validate(&scenario).map_err(|p| invalid(file, src, p))?;
    Ok(scenario)
}

/// A scenario file's text and the path its errors name: the file on disk, or, when there is no
/// such file, the bundled scenario the path names (`scenarios/paper/static.ron`, `paper/static`).
pub fn read_scenario_text(path: &Path) -> Result<(PathBuf, String), ScenarioError> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((path.to_path_buf(), text)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => match bundled::scenario(path) {
            Some((name, text)) => Ok((PathBuf::from(name), text.to_string())),
            None => Err(ScenarioError::Io {
                file: path.to_path_buf(),
                source: std::io::Error::new(e.kind(), format!("{e} (nor is it a bundled scenario: {})", bundled::scenario_names().join(", "))),
            }),
        },
        Err(source) => Err(ScenarioError::Io { file: path.to_path_buf(), source }),
    }
}

/// Reads a scenario file (from disk, or bundled: `read_scenario_text`) and the hardware profile
/// it names from `assets`. A bad file is an error that names the file, line, column and field:
///
/// ```
/// use ecoswarm::scenario::{Assets, load};
///
/// let dir = tempfile::tempdir().unwrap();
/// let file = dir.path().join("bad.ron");
/// std::fs::write(&file, "Scenario(name: \"x\", duration_s: -1.0)").unwrap();
/// let message = load(&file, &Assets::Bundled).unwrap_err().to_string();
/// assert!(message.contains("bad.ron:1:"), "{message}");
/// ```
pub fn load(path: &Path, assets: &Assets) -> Result<LoadedScenario, ScenarioError> {
    let (path, src) = read_scenario_text(path)?;
    load_text(path, &src, assets)
}

/// Loads a bundled scenario by name (`paper/static`, `scenarios/paper/static.ron`), never a
/// file on disk.
pub fn load_bundled(name: &str, assets: &Assets) -> Result<LoadedScenario, ScenarioError> {
    let (path, src) = bundled::scenario(Path::new(name)).ok_or_else(|| ScenarioError::Io {
        file: PathBuf::from(name),
        source: std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("no such bundled scenario (bundled: {})", bundled::scenario_names().join(", ")),
        ),
    })?;
    load_text(PathBuf::from(path), src, assets)
}

/// The hardware profile `name` from `assets`, parsed and checked; `None` if there is no such
/// profile.
pub fn load_profile(name: &str, assets: &Assets) -> Option<Result<HardwareProfile, ScenarioError>> {
    let read = assets.hardware(name)?;
    Some(read.map_err(|source| ScenarioError::Io { file: PathBuf::from(name), source }).and_then(|(path, src)| {
        let hardware: HardwareProfile = parse(&path, &src, &ron_options())?;
        validate::validate_hardware(&hardware).map_err(|p| invalid(&path, &src, p))?;
        Ok(hardware)
    }))
}

fn load_text(path: PathBuf, src: &str, assets: &Assets) -> Result<LoadedScenario, ScenarioError> {
    let src = src.to_string();
    let scenario = parse_scenario(&path, &src)?;
    let Some(profile) = assets.hardware(&scenario.hardware) else {
        let known = assets.known_profiles();
        let known = if known.is_empty() { "none".to_string() } else { known.join(", ") };
        return Err(invalid(
            &path,
            &src,
            FieldProblem::new(
                "hardware",
                format!("unknown hardware profile {:?} (known: {known}; looked in {})", scenario.hardware, assets.describe()),
            ),
        ));
    };
    let (profile_path, profile_src) = profile.map_err(|source| ScenarioError::Io { file: path.clone(), source })?;
    let hardware: HardwareProfile = parse(&profile_path, &profile_src, &ron_options())?;
    validate::validate_hardware(&hardware).map_err(|p| invalid(&profile_path, &profile_src, p))?;
    validate::validate_links(&scenario, hardware.radio.range_m).map_err(|p| invalid(&path, &src, p))?;
    Ok(LoadedScenario { path, scenario, hardware })
}
