//! `run --rows parquet`: agents.parquet holds the rows of agents.csv, the same columns with
//! their own types, read back with the parquet crate's own reader.
#![cfg(feature = "parquet")]

mod common;

use std::process::Command;

use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;

fn run(rows: &str, out: &std::path::Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_ecoswarm"))
        .args(["run", "paper/dynamic_s3", "--rows", rows, "--record-every", "1", "--quiet", "--out", out.to_str().unwrap()])
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn agents_parquet_reads_back_equal_to_agents_csv() {
    let dir = tempfile::tempdir().unwrap();
    let (csv_dir, pq_dir) = (dir.path().join("csv"), dir.path().join("parquet"));
    run("csv", &csv_dir);
    run("parquet", &pq_dir);
    assert!(!pq_dir.join("agents.csv").exists() && !csv_dir.join("agents.parquet").exists());
    // The other files are the same.
    for file in ["summary.json", "events.jsonl", "agents_summary.csv"] {
        assert_eq!(std::fs::read(csv_dir.join(file)).unwrap(), std::fs::read(pq_dir.join(file)).unwrap(), "{file}");
    }
    let mut csv = csv::Reader::from_path(csv_dir.join("agents.csv")).unwrap();
    let header: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
    let records: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    let reader = SerializedFileReader::new(std::fs::File::open(pq_dir.join("agents.parquet")).unwrap()).unwrap();
    assert_eq!(reader.metadata().file_metadata().num_rows() as usize, records.len());
    let names: Vec<String> = reader.metadata().file_metadata().schema_descr().columns().iter().map(|c| c.name().to_string()).collect();
    assert_eq!(names, header);
    let mut nulls = 0;
    for (k, row) in reader.get_row_iter(None).unwrap().enumerate() {
        let row = row.unwrap();
        for (c, (_, field)) in row.get_column_iter().enumerate() {
            let cell = &records[k][c];
            let same = match field {
                Field::Double(v) => *v == cell.parse::<f64>().unwrap(),
                Field::Float(v) => *v == cell.parse::<f32>().unwrap(),
                Field::UInt(v) => *v == cell.parse::<u32>().unwrap(),
                Field::Bool(v) => v.to_string() == cell,
                Field::Str(v) => v == cell,
                Field::Null => {
                    nulls += 1;
                    cell.is_empty()
                }
                other => panic!("column {} has an unexpected type: {other:?}", header[c]),
            };
            assert!(same, "row {k}, {}: parquet {field:?}, csv {cell:?}", header[c]);
        }
    }
    // The leader's slot error is null, as it is empty in the CSV.
    assert_eq!(nulls, records.iter().filter(|r| r[9].is_empty()).count());
    assert!(nulls > 0);
}
