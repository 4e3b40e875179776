//! Recording: per-tick agent rows (decimated), events, and the end-of-run summary; writing
//! them atomically. Telemetry only reads the simulation.

pub mod columns;
#[cfg(feature = "parquet")]
pub mod parquet;
mod record;
pub mod round;
mod summary;
mod write;

pub use record::{AgentRow, EventKind, EventRow, Recorder, TelemetryPlugin};
pub use summary::{AGENTS_LISTED_MAX, AgentSummary, AgentSummaryRow, DepthLatency, RunInfo, Summary, SwarmSummary, summarize};
pub use write::{RowFormat, RowSpool, RunOutputs, csv_bytes, end_of_run_files, events_jsonl, summary_json, write_files, write_outputs};
