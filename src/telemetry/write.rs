//! Serialising a finished run and writing it atomically (temporary file, then rename).

use std::io::Write;
use std::path::Path;

use super::{Recorder, Summary};

/// A run's output files, serialised in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutputs {
    pub summary_json: Vec<u8>,
    pub agents_csv: Vec<u8>,
    pub events_jsonl: Vec<u8>,
    pub agents_summary_csv: Vec<u8>,
}

impl RunOutputs {
    /// Serialises the summary and everything recorded.
    pub fn new(summary: &Summary, recorder: &Recorder) -> Result<Self, std::io::Error> {
        let [(_, events_jsonl), (_, agents_summary_csv), (_, summary_json)] = end_of_run_files(summary, &recorder.events)?;
        Ok(Self { summary_json, agents_csv: csv_bytes(&recorder.rows)?, events_jsonl, agents_summary_csv })
    }
}

/// The files a run writes at its end (all but the streamed `agents.csv`), in writing order:
/// `events.jsonl`, `agents_summary.csv`, and `summary.json` last.
pub fn end_of_run_files(summary: &Summary, events: &[super::EventRow]) -> std::io::Result<[(&'static str, Vec<u8>); 3]> {
    Ok([("events.jsonl", events_jsonl(events)?), ("agents_summary.csv", csv_bytes(summary.agent_rows())?), ("summary.json", summary_json(summary)?)])
}

/// `summary.json`'s bytes.
pub fn summary_json(summary: &Summary) -> std::io::Result<Vec<u8>> {
    let mut bytes = serde_json::to_vec_pretty(summary).map_err(std::io::Error::other)?;
    bytes.push(b'\n');
    Ok(bytes)
}

/// `events.jsonl`'s bytes.
pub fn events_jsonl(events: &[super::EventRow]) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    for e in events {
        serde_json::to_writer(&mut bytes, e).map_err(std::io::Error::other)?;
        bytes.push(b'\n');
    }
    Ok(bytes)
}

/// `rows` as CSV (a header from the first row's field names, then one line per row).
pub fn csv_bytes<T: serde::Serialize>(rows: impl IntoIterator<Item = T>) -> std::io::Result<Vec<u8>> {
    let mut csv = csv::Writer::from_writer(Vec::new());
    for row in rows {
        csv.serialize(row).map_err(std::io::Error::other)?;
    }
    csv.into_inner().map_err(|e| std::io::Error::other(e.to_string()))
}

/// Writes `agents.csv`, `events.jsonl`, `agents_summary.csv` and `summary.json` into `dir`
/// (created if needed), the summary last.
pub fn write_outputs(dir: &Path, outputs: &RunOutputs) -> std::io::Result<()> {
    write_files(
        dir,
        &[
            ("agents.csv", &outputs.agents_csv),
            ("events.jsonl", &outputs.events_jsonl),
            ("agents_summary.csv", &outputs.agents_summary_csv),
            ("summary.json", &outputs.summary_json),
        ],
    )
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

/// How `agents.*` is written: CSV, or Parquet (the cargo feature `parquet`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RowFormat {
    #[default]
    Csv,
    Parquet,
}

impl RowFormat {
    /// The file's name in a run's folder.
    pub fn file_name(self) -> &'static str {
        match self {
            RowFormat::Csv => "agents.csv",
            RowFormat::Parquet => "agents.parquet",
        }
    }
}

/// `agents.csv` (or `agents.parquet`) written while the run goes, so a long run of a large swarm
/// never holds its rows in memory: rows are appended to a hidden file beside it and renamed into
/// place by `finish`. The CSV's bytes are those `csv_bytes` gives for the same rows. Dropped
/// unfinished (an error), the hidden file is removed: no partial output.
pub struct RowSpool {
    sink: Sink,
    tmp: HiddenFile,
    dest: std::path::PathBuf,
}

enum Sink {
    Csv(Box<csv::Writer<std::io::BufWriter<std::fs::File>>>),
    #[cfg(feature = "parquet")]
    Parquet(Box<super::parquet::ParquetRows>),
}

/// A file removed when dropped, unless it was renamed into place.
struct HiddenFile(Option<std::path::PathBuf>);

impl Drop for HiddenFile {
    fn drop(&mut self) {
        if let Some(path) = self.0.take() {
            let _ = std::fs::remove_file(path);
        }
    }
}

impl RowSpool {
    /// Starts `dir/agents.csv` (the folder is created if needed).
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        Self::create_as(dir, RowFormat::Csv)
    }

    /// Starts `dir/agents.csv` or `dir/agents.parquet`. Parquet in a build without the
    /// `parquet` feature is an error.
    pub fn create_as(dir: &Path, format: RowFormat) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let name = format.file_name();
        let tmp = dir.join(format!(".{name}.tmp"));
        let file = std::fs::File::create(&tmp)?;
        let hidden = HiddenFile(Some(tmp));
        let sink = match format {
            RowFormat::Csv => Sink::Csv(Box::new(csv::Writer::from_writer(std::io::BufWriter::with_capacity(1 << 20, file)))),
            #[cfg(feature = "parquet")]
            RowFormat::Parquet => Sink::Parquet(Box::new(super::parquet::ParquetRows::new(file)?)),
            #[cfg(not(feature = "parquet"))]
            RowFormat::Parquet => return Err(std::io::Error::other("this ecoswarm was built without the `parquet` feature")),
        };
        Ok(Self { sink, tmp: hidden, dest: dir.join(name) })
    }

    /// Appends rows.
    pub fn write(&mut self, rows: &[super::AgentRow]) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Csv(csv) => {
                for row in rows {
                    csv.serialize(row).map_err(std::io::Error::other)?;
                }
                Ok(())
            }
            #[cfg(feature = "parquet")]
            Sink::Parquet(p) => p.write(rows),
        }
    }

    /// Flushes, syncs and renames the file into place.
    pub fn finish(self) -> std::io::Result<()> {
        let Self { sink, mut tmp, dest } = self;
        let file = match sink {
            Sink::Csv(csv) => (*csv).into_inner().map_err(|e| std::io::Error::other(e.to_string()))?.into_inner().map_err(|e| e.into_error())?,
            #[cfg(feature = "parquet")]
            Sink::Parquet(p) => p.finish()?,
        };
        file.sync_all()?;
        if let Some(path) = &tmp.0 {
            std::fs::rename(path, &dest)?;
        }
        tmp.0 = None;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mode::Mode;
    use crate::telemetry::AgentRow;

    fn rows() -> Vec<AgentRow> {
        (0..5u32)
            .map(|k| AgentRow {
                t_s: f64::from(k) * 0.1,
                agent: k + 1,
                x_m: k as f32,
                y_m: 2.0,
                heading_rad: 0.5,
                mode: if k == 0 { Mode::Leader } else { Mode::LowConscious },
                sensor_on: k == 0,
                energy_mwh: 1.25 * f64::from(k),
                battery_pct: 100.0 - k as f32,
                slot_error_m: (k > 0).then_some(0.5),
            })
            .collect()
    }

    #[test]
    fn a_spool_writes_what_csv_bytes_gives_and_an_unfinished_one_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let rows = rows();
        let mut spool = RowSpool::create(dir.path()).unwrap();
        spool.write(&rows[..2]).unwrap();
        spool.write(&rows[2..]).unwrap();
        assert!(!dir.path().join("agents.csv").exists(), "nothing is in place before finish");
        spool.finish().unwrap();
        assert_eq!(std::fs::read(dir.path().join("agents.csv")).unwrap(), csv_bytes(&rows).unwrap());
        let other = dir.path().join("failed");
        let mut spool = RowSpool::create(&other).unwrap();
        spool.write(&rows).unwrap();
        drop(spool);
        assert_eq!(std::fs::read_dir(&other).unwrap().count(), 0, "an unfinished spool leaves no file");
    }
}
