//! What the binary carries inside it, so an installed `ecoswarm` works in any folder: the
//! hardware profiles of `assets/hardware/` and every scenario file of `scenarios/` (a test keeps
//! these lists equal to the folders). A folder on disk (`--assets DIR`, `$ECOSWARM_ASSETS`)
//! replaces the bundled profiles; a scenario path that names a file on disk is read from disk.

use std::path::{Component, Path, PathBuf};

/// `(profile name, RON text)` of every bundled hardware profile.
pub const HARDWARE: &[(&str, &str)] =
    &[("multirotor", include_str!("../../assets/hardware/multirotor.ron")), ("paper", include_str!("../../assets/hardware/paper.ron"))];

/// `(path in the repository, RON text)` of every bundled scenario and sweep file, sorted by
/// path (listed by `build.rs`: every `.ron` under `scenarios/`).
pub const SCENARIOS: &[(&str, &str)] = include!(concat!(env!("OUT_DIR"), "/bundled_scenarios.rs"));

/// The bundled scenario a name stands for: its repository path (`scenarios/paper/static.ron`),
/// or that path without `scenarios/` and `.ron` (`paper/static`). `..` and `.` are resolved, so
/// a sweep's base relative to a bundled sweep file is found too.
pub fn scenario(name: &Path) -> Option<(&'static str, &'static str)> {
    let normal = normalize(name);
    let normal = normal.to_str()?;
    SCENARIOS.iter().copied().find(|(path, _)| {
        *path == normal
            || path.strip_prefix("scenarios/").and_then(|p| p.strip_suffix(".ron")).is_some_and(|short| short == normal.trim_end_matches(".ron"))
    })
}

/// The names `scenario` accepts, short form (`paper/static`).
pub fn scenario_names() -> Vec<&'static str> {
    SCENARIOS.iter().filter_map(|(p, _)| p.strip_prefix("scenarios/").and_then(|p| p.strip_suffix(".ron"))).collect()
}

/// `path` with `.` dropped and `a/..` folded, lexically (no file system access).
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other),
        }
    }
    out
}

/// Where hardware profiles come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Assets {
    /// The profiles built into the binary.
    Bundled,
    /// A folder holding `hardware/<profile>.ron`.
    Dir(PathBuf),
}

impl Assets {
    /// `dir` if given, else `$ECOSWARM_ASSETS` if set, else the bundled profiles.
    pub fn resolve(dir: Option<PathBuf>) -> Self {
        dir.or_else(|| std::env::var_os("ECOSWARM_ASSETS").map(PathBuf::from)).map_or(Assets::Bundled, Assets::Dir)
    }

    /// A profile's RON text and the path its errors name, or `None` if there is no such profile.
    pub fn hardware(&self, name: &str) -> Option<Result<(PathBuf, String), std::io::Error>> {
        let plain = !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !plain {
            return None;
        }
        match self {
            Assets::Bundled => HARDWARE
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(n, text)| Ok((PathBuf::from(format!("<bundled>/hardware/{n}.ron")), text.to_string()))),
            Assets::Dir(dir) => {
                let path = dir.join("hardware").join(format!("{name}.ron"));
                path.is_file().then(|| std::fs::read_to_string(&path).map(|text| (path, text)))
            }
        }
    }

    /// The profile names on offer, sorted.
    pub fn known_profiles(&self) -> Vec<String> {
        let mut names: Vec<String> = match self {
            Assets::Bundled => HARDWARE.iter().map(|(n, _)| n.to_string()).collect(),
            Assets::Dir(dir) => std::fs::read_dir(dir.join("hardware"))
                .into_iter()
                .flatten()
                .flatten()
                .filter_map(|e| e.file_name().to_str().and_then(|n| n.strip_suffix(".ron")).map(str::to_string))
                .collect(),
        };
        names.sort();
        names
    }

    /// Where profiles are looked for, for messages.
    pub fn describe(&self) -> String {
        match self {
            Assets::Bundled => "the profiles built into ecoswarm (--assets DIR or $ECOSWARM_ASSETS to use DIR/hardware/)".into(),
            Assets::Dir(dir) => format!("{}", dir.join("hardware").display()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_scenarios_are_found_by_their_path_and_short_name_and_relative_to_a_sweep() {
        assert_eq!(scenario(Path::new("scenarios/paper/static.ron")).map(|s| s.0), Some("scenarios/paper/static.ron"));
        assert_eq!(scenario(Path::new("paper/static")).map(|s| s.0), Some("scenarios/paper/static.ron"));
        assert_eq!(scenario(Path::new("./paper/static.ron")).map(|s| s.0), Some("scenarios/paper/static.ron"));
        assert_eq!(scenario(Path::new("scenarios/sweeps/../paper/dynamic_s1.ron")).map(|s| s.0), Some("scenarios/paper/dynamic_s1.ron"));
        assert_eq!(scenario(Path::new("paper/nosuch")), None);
        assert_eq!(scenario(Path::new("/etc/passwd")), None);
        assert!(scenario_names().contains(&"scale/deep_tree"));
    }

    #[test]
    fn an_odd_profile_name_is_no_profile() {
        assert!(Assets::Bundled.hardware("paper").is_some());
        for bad in ["", "../paper", "pa per", "nosuch"] {
            assert!(Assets::Bundled.hardware(bad).is_none(), "{bad:?}");
        }
    }
}
