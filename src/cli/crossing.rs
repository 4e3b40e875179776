//! `ecoswarm crossing`: the crossing suite (`scenarios/crossing/`, `experiments::crossing`) under
//! every policy; `--write-scenarios DIR` writes the suite's files instead.

use std::path::PathBuf;

use super::output::{self, OutputFolder};
use super::{CliError, Context, say};

pub struct CrossingArgs {
    pub out: PathBuf,
    pub write_scenarios: Option<PathBuf>,
    pub quiet: bool,
    pub force: bool,
}

pub fn run(args: CrossingArgs, ctx: &Context) -> Result<(), CliError> {
    if let Some(dir) = &args.write_scenarios {
        let suite = ecoswarm::experiments::suite();
        let files: Vec<(String, &[u8])> = suite.iter().map(|(name, text)| (format!("{name}.ron"), text.as_bytes())).collect();
        let named: Vec<(&str, &[u8])> = files.iter().map(|(n, t)| (n.as_str(), *t)).collect();
        ecoswarm::telemetry::write_files(dir, &named).map_err(|e| CliError::failure(format!("{}: {e}", dir.display())))?;
        say!("wrote {} crossing cases to {}", files.len(), dir.display());
        return Ok(());
    }
    let hardware = ecoswarm::scenario::load_bundled("paper/static", &ctx.assets)?.hardware;
    let mut cases = Vec::new();
    for (path, text) in ecoswarm::scenario::BUNDLED_SCENARIOS {
        if let Some(name) = path.strip_prefix("scenarios/crossing/").and_then(|p| p.strip_suffix(".ron")) {
            cases.push((name.to_string(), ecoswarm::experiments::load_case(name, text, &hardware)?));
        }
    }
    let folder = OutputFolder::claim(&args.out, &output::CROSSING, args.force)?;
    let bar = super::progress::bar(cases.len() as u64, "crossing", args.quiet);
    let rows = ecoswarm::experiments::fly_suite(&cases, super::stop(), |k| bar.set_position(k as u64));
    bar.finish_and_clear();
    let csv = ecoswarm::telemetry::csv_bytes(&rows).map_err(|e| CliError::failure(format!("cannot write crossing.csv: {e}")))?;
    ecoswarm::telemetry::write_files(&args.out, &[("crossing.csv", &csv)]).map_err(|e| CliError::failure(format!("{}: {e}", args.out.display())))?;
    folder.remove_stale(&["crossing.csv".to_string()])?;
    if !args.quiet {
        say!(
            "{:<22} {:<17} {:>10} {:>13} {:>14} {:>15} {:>8}",
            "case",
            "policy",
            "collisions",
            "clearance_m",
            "deviation_m",
            "sensing_at_end",
            "reached"
        );
        for r in &rows {
            let clearance = r.min_clearance_m.map_or("-".to_string(), |c| format!("{c:.2}"));
            say!(
                "{:<22} {:<17} {:>10} {:>13} {:>14.1} {:>15} {:>8}",
                r.case,
                r.policy,
                r.collisions,
                clearance,
                r.max_follower_deviation_m,
                r.followers_sensing_at_end,
                r.reached_destination
            );
        }
        let collided = rows.iter().filter(|r| r.collisions > 0).count();
        let worst = rows.iter().map(|r| r.max_follower_deviation_m).fold(0.0, f32::max);
        say!("{} runs of {} cases: {collided} with a collision; largest follower deviation {worst:.1} m", rows.len(), cases.len());
        say!("wrote {}/crossing.csv", args.out.display());
    }
    if rows.len() == cases.len() * ecoswarm::experiments::POLICIES.len() {
        Ok(())
    } else {
        Err(CliError::interrupted(format!("interrupted: {} of {} runs flown; {} holds them", rows.len(), cases.len() * 3, args.out.display())))
    }
}
