//! Serialising a finished run and writing it atomically (temporary file, then rename).

use std::io::Write;
use std::path::Path;

use super::{Recorder, Summary};

/// A run's three output files, serialised in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutputs {
    pub summary_json: Vec<u8>,
    pub agents_csv: Vec<u8>,
    pub events_jsonl: Vec<u8>,
}

impl RunOutputs {
    /// Serialises the summary and everything recorded.
    pub fn new(summary: &Summary, recorder: &Recorder) -> Result<Self, std::io::Error> {
        let mut summary_json = serde_json::to_vec_pretty(summary).map_err(std::io::Error::other)?;
        summary_json.push(b'\n');
        let agents_csv = csv_bytes(&recorder.rows)?;
        let mut events_jsonl = Vec::new();
        for e in &recorder.events {
            serde_json::to_writer(&mut events_jsonl, e).map_err(std::io::Error::other)?;
            events_jsonl.push(b'\n');
        }
        Ok(Self { summary_json, agents_csv, events_jsonl })
    }
}

/// `rows` as CSV (a header from the first row's field names, then one line per row).
pub fn csv_bytes<T: serde::Serialize>(rows: impl IntoIterator<Item = T>) -> std::io::Result<Vec<u8>> {
    let mut csv = csv::Writer::from_writer(Vec::new());
    for row in rows {
        csv.serialize(row).map_err(std::io::Error::other)?;
    }
    csv.into_inner().map_err(|e| std::io::Error::other(e.to_string()))
}

/// Writes `summary.json`, `agents.csv` and `events.jsonl` into `dir` (created if needed),
/// the summary last.
pub fn write_outputs(dir: &Path, outputs: &RunOutputs) -> std::io::Result<()> {
    write_files(dir, &[("agents.csv", &outputs.agents_csv), ("events.jsonl", &outputs.events_jsonl), ("summary.json", &outputs.summary_json)])
}

/// Writes each (name, bytes) into `dir` (created if needed), in order. Each file is written
/// beside its final name and renamed into place, so a reader never sees a half-written file.
pub fn write_files(dir: &Path, files: &[(&str, &[u8])]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for (name, bytes) in files {
        let tmp = dir.join(format!(".{name}.tmp"));
        {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()?;
        }
        std::fs::rename(&tmp, dir.join(name))?;
    }
    Ok(())
}
