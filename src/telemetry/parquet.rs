//! `agents.parquet`: the rows of `agents.csv` as Parquet (`run --rows parquet`), the same
//! columns in the same order with their own types (`columns.rs`), snappy-compressed, written a
//! row group at a time as the run goes. Built with the cargo feature `parquet` (on by default).

use std::fs::File;
use std::io::BufWriter;
use std::sync::Arc;

use parquet::basic::Compression;
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, FloatType, Int32Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;

use super::AgentRow;
use super::columns::{ColumnValues, agent_columns};

/// The file's schema: `agents.csv`'s columns; `slot_error_m` is null for leaders.
pub const SCHEMA: &str = "message agents {
    REQUIRED DOUBLE t_s;
    REQUIRED INT32 agent (INTEGER(32, false));
    REQUIRED FLOAT x_m;
    REQUIRED FLOAT y_m;
    REQUIRED FLOAT heading_rad;
    REQUIRED BYTE_ARRAY mode (STRING);
    REQUIRED BOOLEAN sensor_on;
    REQUIRED DOUBLE energy_mwh;
    REQUIRED FLOAT battery_pct;
    OPTIONAL FLOAT slot_error_m;
}";

/// Rows buffered before a row group is written (about 6 MB of rows).
pub const ROW_GROUP_ROWS: usize = 1 << 17;

fn io(e: parquet::errors::ParquetError) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// A Parquet file of agent rows being written.
pub struct ParquetRows {
    writer: SerializedFileWriter<BufWriter<File>>,
    buffered: Vec<AgentRow>,
}

impl ParquetRows {
    pub fn new(file: File) -> std::io::Result<Self> {
        let schema = Arc::new(parse_message_type(SCHEMA).map_err(io)?);
        let props = Arc::new(
            WriterProperties::builder()
                .set_compression(Compression::SNAPPY)
                .set_created_by(format!("ecoswarm {}", env!("CARGO_PKG_VERSION")))
                .build(),
        );
        let writer = SerializedFileWriter::new(BufWriter::with_capacity(1 << 20, file), schema, props).map_err(io)?;
        Ok(Self { writer, buffered: Vec::new() })
    }

    /// Appends rows; a full buffer is written as a row group.
    pub fn write(&mut self, rows: &[AgentRow]) -> std::io::Result<()> {
        self.buffered.extend_from_slice(rows);
        if self.buffered.len() >= ROW_GROUP_ROWS { self.flush() } else { Ok(()) }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.buffered.is_empty() {
            return Ok(());
        }
        let mut group = self.writer.next_row_group().map_err(io)?;
        for column in agent_columns(&self.buffered) {
            let mut w = group.next_column().map_err(io)?.ok_or_else(|| std::io::Error::other(format!("no {} column in the schema", column.name)))?;
            match column.values {
                ColumnValues::F64(v) => w.typed::<DoubleType>().write_batch(&v, None, None),
                ColumnValues::F32(v) => w.typed::<FloatType>().write_batch(&v, None, None),
                ColumnValues::OptF32(v) => {
                    let present: Vec<f32> = v.iter().flatten().copied().collect();
                    let defined: Vec<i16> = v.iter().map(|x| i16::from(x.is_some())).collect();
                    w.typed::<FloatType>().write_batch(&present, Some(&defined), None)
                }
                // Stored as INT32 with the unsigned 32-bit logical type: the bits are the same.
                ColumnValues::U32(v) => w.typed::<Int32Type>().write_batch(&v.iter().map(|&x| x as i32).collect::<Vec<_>>(), None, None),
                ColumnValues::Bool(v) => w.typed::<BoolType>().write_batch(&v, None, None),
                ColumnValues::Text(v) => {
                    w.typed::<ByteArrayType>().write_batch(&v.iter().map(|s| ByteArray::from(*s)).collect::<Vec<_>>(), None, None)
                }
            }
            .map_err(io)?;
            w.close().map_err(io)?;
        }
        group.close().map_err(io)?;
        self.buffered.clear();
        Ok(())
    }

    /// Writes what is buffered and the footer; returns the file.
    pub fn finish(mut self) -> std::io::Result<File> {
        self.flush()?;
        let out = self.writer.into_inner().map_err(io)?;
        out.into_inner().map_err(|e| e.into_error())
    }
}
