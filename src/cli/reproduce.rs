//! `ecoswarm reproduce`: the paper's Figure 8 cases and Figure 9, from the bundled paper
//! scenarios (or `--scenarios DIR`).

use std::path::PathBuf;

use ecoswarm::experiments::CaseResult;

use super::output::{self, OutputFolder};
use super::{CliError, Context, say};

pub struct ReproduceArgs {
    pub out: PathBuf,
    /// Folder with static.ron and dynamic_s{1,2,3}.ron; the bundled ones when `None`.
    pub scenarios: Option<PathBuf>,
    pub quiet: bool,
    pub force: bool,
}

pub fn run(args: ReproduceArgs, ctx: &Context) -> Result<(), CliError> {
    let folder = OutputFolder::claim(&args.out, &output::REPRODUCE, args.force)?;
    let fig9_runs = 3 * ecoswarm::experiments::SPEED_FACTORS.len();
    let bar = super::progress::bar((ecoswarm::experiments::paper_cases().len() + fig9_runs) as u64, "reproduce", args.quiet);
    let quiet = args.quiet;
    let report = |c: &CaseResult| {
        bar.inc(1);
        if !quiet {
            bar.suspend(|| say!("{}", case_line(c)));
        }
    };
    let scenarios = args.scenarios.as_deref();
    let stop = super::stop();
    let cases = ecoswarm::experiments::reproduce(scenarios, &ctx.assets, stop, report)?;
    let fig9 = if cases.complete { ecoswarm::experiments::figure9(scenarios, &ctx.assets, stop, |_| bar.inc(1))? } else { None };
    bar.finish_and_clear();
    let mut json = serde_json::to_vec_pretty(&serde_json::json!({
        "complete": fig9.is_some(),
        "not_done": if fig9.is_some() { Vec::new() } else { [cases.not_done.clone(), vec!["figure9"]].concat() },
        "cases": cases.cases,
    }))
    .map_err(CliError::failure)?;
    json.push(b'\n');
    let csv = ecoswarm::experiments::reproduce_csv(&cases.cases).map_err(CliError::failure)?;
    let mut files: Vec<(&str, Vec<u8>)> = vec![("reproduce.csv", csv)];
    if let Some(rows) = &fig9 {
        files.push(("fig9.csv", ecoswarm::telemetry::csv_bytes(rows).map_err(CliError::failure)?));
    }
    files.push(("reproduce.json", json));
    let named: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (*n, b.as_slice())).collect();
    ecoswarm::telemetry::write_files(&args.out, &named).map_err(|e| CliError::failure(format!("cannot write {}: {e}", args.out.display())))?;
    let mut written: Vec<String> = files.iter().map(|(n, _)| n.to_string()).collect();
    let name = |p: &std::path::PathBuf| p.file_name().and_then(|n| n.to_str()).map(str::to_string);
    written.extend(ecoswarm::plots::plot_figure8(&args.out, &cases.cases).map_err(CliError::failure)?.iter().filter_map(name));
    if let Some(rows) = &fig9 {
        written.extend(ecoswarm::plots::plot_figure9(&args.out, rows).map_err(CliError::failure)?.iter().filter_map(name));
    }
    folder.remove_stale(&written)?;
    if !args.quiet {
        say!("{}", output::wrote(&args.out, &written));
    }
    if fig9.is_some() {
        Ok(())
    } else {
        Err(CliError::interrupted(format!(
            "interrupted: {} of {} cases done, figure 9 not done; {} holds what finished (\"complete\": false)",
            cases.cases.len(),
            ecoswarm::experiments::paper_cases().len(),
            args.out.display()
        )))
    }
}

fn case_line(c: &CaseResult) -> String {
    let on: Vec<String> = c
        .sensor_on_s
        .iter()
        .filter(|(id, _)| id.as_str() != "1")
        .map(|(id, t)| {
            let paper = c.paper_sensor_on_s.get(id).map_or("-".to_string(), |p| format!("{p:.0}"));
            format!("{id}:{t:.1}/{paper}")
        })
        .collect();
    format!(
        "{:<17} paper {:>6.0}  ours {:>7.1} mWh ({:+5.1}%)  total {:>7.1}  collisions {}  followers on s (ours/paper) {}",
        c.case,
        c.paper_mwh,
        c.sensor_mwh,
        c.difference_pct,
        c.total_mwh,
        c.collisions,
        on.join(" ")
    )
}
