//! What a sweep's output folder says about itself (`sweep.json`), so a resume or a merge knows
//! which sweep, shard and runs a `results.csv` belongs to, and `merge`, which combines shards
//! only when they are one whole sweep.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{LoadedSweep, ResultRow, read_results, write_results};

/// `sweep.json`: written when a sweep starts writing a folder, checked on every resume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepManifest {
    /// The sweep file's `name`.
    pub sweep: String,
    /// FNV-1a 64 of the sweep and its base scenario as the runs see them: shards of one sweep
    /// share it, and no other sweep has it.
    pub fingerprint: String,
    pub ecoswarm_version: String,
    /// Runs in the whole sweep.
    pub total_runs: usize,
    /// `[index, count]` of this folder's shard; null: the whole sweep.
    pub shard: Option<(usize, usize)>,
}

impl SweepManifest {
    /// The manifest of shard `shard` (or the whole) of `sweep`.
    pub fn new(sweep: &LoadedSweep, total_runs: usize, shard: Option<(usize, usize)>) -> Self {
        let text = serde_json::to_string(&(&sweep.spec, &sweep.base.scenario, &sweep.base.hardware)).unwrap_or_default();
        SweepManifest {
            sweep: sweep.spec.name.clone(),
            fingerprint: super::fingerprint(text.as_bytes()),
            ecoswarm_version: env!("CARGO_PKG_VERSION").to_string(),
            total_runs,
            shard,
        }
    }

    /// The run numbers this folder is to hold.
    pub fn runs(&self) -> Vec<usize> {
        (0..self.total_runs).filter(|r| self.shard.is_none_or(|(i, n)| r % n == i)).collect()
    }

    /// Reads `dir/sweep.json`; `Ok(None)` if there is none.
    pub fn read(dir: &Path) -> Result<Option<Self>, String> {
        let path = dir.join("sweep.json");
        match std::fs::read(&path) {
            Ok(bytes) => serde_json::from_slice(&bytes).map(Some).map_err(|e| format!("{}: {e}", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(format!("{}: {e}", path.display())),
        }
    }

    /// Writes `dir/sweep.json`, or checks that the one there is this one (a resume of the same
    /// sweep and shard).
    pub fn claim(&self, dir: &Path) -> Result<(), String> {
        match Self::read(dir)? {
            Some(there) if &there == self => Ok(()),
            Some(there) => Err(format!(
                "{} holds {} (shard {}), not this sweep's {} (shard {}): use another --out",
                dir.display(),
                describe(&there),
                shard_name(there.shard),
                describe(self),
                shard_name(self.shard)
            )),
            None if dir.join("results.csv").exists() => {
                Err(format!("{} has a results.csv but no sweep.json: it was not written by this sweep; use another --out", dir.display()))
            }
            None => {
                let mut bytes = serde_json::to_vec_pretty(self).map_err(|e| e.to_string())?;
                bytes.push(b'\n');
                crate::telemetry::write_files(dir, &[("sweep.json", &bytes)]).map_err(|e| format!("{}: {e}", dir.display()))
            }
        }
    }
}

fn describe(m: &SweepManifest) -> String {
    format!("sweep {:?} [{}] of ecoswarm {}", m.sweep, m.fingerprint, m.ecoswarm_version)
}

fn shard_name(shard: Option<(usize, usize)>) -> String {
    shard.map_or("all".into(), |(i, n)| format!("{i}/{n}"))
}

/// What a merge found and wrote (`merge.json`).
#[derive(Debug, Clone, Serialize)]
pub struct MergeReport {
    pub sweep: String,
    pub fingerprint: String,
    pub total_runs: usize,
    pub merged_runs: usize,
    /// True if runs are missing (written only with `--allow-partial`).
    pub partial: bool,
    pub missing_runs: Vec<usize>,
    /// Shard indices of the sweep's shard count that no folder holds.
    pub missing_shards: Vec<usize>,
    pub shards: Vec<PathBuf>,
}

/// Combines the shard folders `inputs` of one sweep into `out` (`results.csv`, `merge.json`,
/// and a `sweep.json` of the whole sweep, so a partial merge can be finished by running the
/// sweep into `out`). A missing folder, one not written by a sweep, shards of different sweeps,
/// a shard given twice, or runs missing from the plan is an error naming what is wrong, and
/// nothing is written; with `allow_partial`, missing runs and shards are allowed and listed.
pub fn merge(out: &Path, inputs: &[&Path], allow_partial: bool) -> Result<MergeReport, String> {
    let mut first: Option<SweepManifest> = None;
    let mut seen_dirs = BTreeSet::new();
    let mut shard_of: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut whole = false;
    let mut shard_count = None;
    let mut all: BTreeMap<usize, ResultRow> = BTreeMap::new();
    for dir in inputs {
        if !dir.is_dir() {
            return Err(format!("{}: no such folder", dir.display()));
        }
        let canonical = dir.canonicalize().map_err(|e| format!("{}: {e}", dir.display()))?;
        if !seen_dirs.insert(canonical) {
            return Err(format!("{}: given twice", dir.display()));
        }
        let m = SweepManifest::read(dir)?.ok_or_else(|| format!("{}: not a sweep folder (no sweep.json)", dir.display()))?;
        if let Some(f) = &first
            && (f.fingerprint.as_str(), f.ecoswarm_version.as_str(), f.total_runs)
                != (m.fingerprint.as_str(), m.ecoswarm_version.as_str(), m.total_runs)
        {
            return Err(format!("{}: {} is another sweep than {}", dir.display(), describe(&m), describe(f)));
        }
        match m.shard {
            None => whole = true,
            Some((i, n)) => {
                if shard_count.is_some_and(|c| c != n) {
                    return Err(format!("{}: shard {i}/{n}, but other folders are shards of {}", dir.display(), shard_count.unwrap_or(n)));
                }
                shard_count = Some(n);
                if let Some(other) = shard_of.insert(i, dir.to_path_buf()) {
                    return Err(format!("shard {i}/{n} given twice: {} and {}", other.display(), dir.display()));
                }
            }
        }
        let planned: BTreeSet<usize> = m.runs().into_iter().collect();
        for (run, row) in read_results(&dir.join("results.csv"))? {
            if !planned.contains(&run) {
                return Err(format!("{}: run {run} is not in shard {}", dir.display(), shard_name(m.shard)));
            }
            all.insert(run, row);
        }
        first.get_or_insert(m);
    }
    let m = first.ok_or("no shard folders given")?;
    let missing_shards: Vec<usize> = match (whole, shard_count) {
        (false, Some(n)) => (0..n).filter(|i| !shard_of.contains_key(i)).collect(),
        _ => Vec::new(),
    };
    let missing_runs: Vec<usize> = (0..m.total_runs).filter(|r| !all.contains_key(r)).collect();
    if !missing_runs.is_empty() && !allow_partial {
        let shards = if missing_shards.is_empty() {
            String::new()
        } else {
            format!("; shards missing: {}", missing_shards.iter().map(|i| format!("{i}/{}", shard_count.unwrap_or(0))).collect::<Vec<_>>().join(", "))
        };
        return Err(format!(
            "{} of {} runs are missing ({}){shards}: finish them (rerun the shard's sweep command) or merge with --allow-partial",
            missing_runs.len(),
            m.total_runs,
            list(&missing_runs)
        ));
    }
    let report = MergeReport {
        sweep: m.sweep.clone(),
        fingerprint: m.fingerprint.clone(),
        total_runs: m.total_runs,
        merged_runs: all.len(),
        partial: !missing_runs.is_empty(),
        missing_runs,
        missing_shards,
        shards: inputs.iter().map(|p| p.to_path_buf()).collect(),
    };
    let whole_manifest = SweepManifest { shard: None, ..m };
    if let Some(there) = SweepManifest::read(out)?
        && there != whole_manifest
    {
        return Err(format!("{} holds {}: merge into another folder", out.display(), describe(&there)));
    }
    let mut manifest = serde_json::to_vec_pretty(&whole_manifest).map_err(|e| e.to_string())?;
    manifest.push(b'\n');
    let mut merge_json = serde_json::to_vec_pretty(&report).map_err(|e| e.to_string())?;
    merge_json.push(b'\n');
    write_results(out, &all)?;
    crate::telemetry::write_files(out, &[("sweep.json", &manifest), ("merge.json", &merge_json)]).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(report)
}

/// `1, 2, 5-9`.
fn list(runs: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    while k < runs.len() {
        let start = runs[k];
        while k + 1 < runs.len() && runs[k + 1] == runs[k] + 1 {
            k += 1;
        }
        parts.push(if runs[k] == start { start.to_string() } else { format!("{start}-{}", runs[k]) });
        k += 1;
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    #[test]
    fn run_lists_fold_ranges() {
        assert_eq!(super::list(&[0, 1, 2, 5, 7, 8]), "0-2, 5, 7-8");
        assert_eq!(super::list(&[]), "");
    }
}
