//! Output folders: a command writes only into a folder that is empty or holds only files it
//! owns (an earlier run of the same kind), unless `--force`; after writing, it removes the files
//! it owns that this run did not write, so old and new outputs never mix.

use std::path::{Path, PathBuf};

use super::CliError;

/// The files (and folders of files) one kind of command writes.
pub struct Owned {
    pub files: &'static [&'static str],
    pub dirs: &'static [&'static str],
}

/// `ecoswarm run`.
pub const RUN: Owned = Owned {
    files: &[
        "summary.json",
        "agents.csv",
        "agents.parquet",
        "events.jsonl",
        "agents_summary.csv",
        "replay.html",
        "trajectories.png",
        "trajectories.svg",
        "separation.png",
        "separation.svg",
        "energy.png",
        "energy.svg",
    ],
    dirs: &[],
};

/// `ecoswarm reproduce`.
pub const REPRODUCE: Owned =
    Owned { files: &["reproduce.json", "reproduce.csv", "fig9.csv", "fig8.png", "fig8.svg", "fig9.png", "fig9.svg"], dirs: &[] };

/// `ecoswarm stress`.
pub const STRESS: Owned = Owned { files: &["stress.csv", "stress.json"], dirs: &["fields"] };

/// `ecoswarm crossing`.
pub const CROSSING: Owned = Owned { files: &["crossing.csv"], dirs: &[] };

/// `ecoswarm depth`.
pub const DEPTH: Owned = Owned { files: &["depth.csv", "depth.json"], dirs: &[] };
/// `ecoswarm endurance`.
pub const ENDURANCE: Owned =
    Owned { files: &["endurance.csv", "endurance.json", "battery.png", "battery.svg", "mission_life.png", "mission_life.svg"], dirs: &[] };

/// A folder a command has claimed.
pub struct OutputFolder {
    pub dir: PathBuf,
    owned: &'static Owned,
}

impl OutputFolder {
    /// Claims `dir`: it may be missing, empty, or hold only what `owned` names (hidden
    /// temporary files aside); anything else is refused without `force`, before any output.
    pub fn claim(dir: &Path, owned: &'static Owned, force: bool) -> Result<Self, CliError> {
        let folder = OutputFolder { dir: dir.to_path_buf(), owned };
        if dir.exists() && !dir.is_dir() {
            return Err(CliError::input(format!("{}: exists and is not a folder", dir.display())));
        }
        if !force {
            let foreign: Vec<String> = entries(dir).into_iter().filter(|n| !folder.owns(n) && !n.starts_with('.')).collect();
            if !foreign.is_empty() {
                return Err(CliError::input(format!(
                    "{} holds files this command did not write ({}); choose another --out, or --force to write beside them",
                    dir.display(),
                    preview(&foreign)
                )));
            }
        }
        Ok(folder)
    }

    fn owns(&self, name: &str) -> bool {
        self.owned.files.contains(&name) || self.owned.dirs.contains(&name)
    }

    /// Removes the owned files that `written` (names relative to the folder, `fields/field-3.ron`)
    /// does not list: what an earlier run left. Returns what it removed.
    pub fn remove_stale(&self, written: &[String]) -> Result<Vec<String>, CliError> {
        let mut removed = Vec::new();
        let mut remove = |rel: String| -> Result<(), CliError> {
            if !written.contains(&rel) {
                std::fs::remove_file(self.dir.join(&rel))
                    .map_err(|e| CliError::failure(format!("cannot remove stale {}: {e}", self.dir.join(&rel).display())))?;
                removed.push(rel);
            }
            Ok(())
        };
        for name in self.owned.files {
            if self.dir.join(name).is_file() {
                remove(name.to_string())?;
            }
        }
        for sub in self.owned.dirs {
            for name in entries(&self.dir.join(sub)) {
                if self.dir.join(sub).join(&name).is_file() {
                    remove(format!("{sub}/{name}"))?;
                }
            }
        }
        Ok(removed)
    }
}

/// File names in `dir`, sorted (none if it does not exist).
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> =
        std::fs::read_dir(dir).into_iter().flatten().flatten().filter_map(|e| e.file_name().to_str().map(str::to_string)).collect();
    names.sort();
    names
}

fn preview(names: &[String]) -> String {
    let shown: Vec<&str> = names.iter().take(5).map(String::as_str).collect();
    if names.len() > shown.len() { format!("{} and {} more", shown.join(", "), names.len() - shown.len()) } else { shown.join(", ") }
}

/// `dir/{a, b, c}` for the "wrote …" line.
pub fn wrote(dir: &Path, files: &[String]) -> String {
    format!("wrote {}/{{{}}}", dir.display(), files.join(", "))
}
