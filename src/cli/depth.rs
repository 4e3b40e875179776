//! `ecoswarm depth`: the swarm-depth experiment (`experiments::depth_sweep`).

use std::path::PathBuf;

use super::output::{self, OutputFolder};
use super::{CliError, Context, say};

pub struct DepthArgs {
    /// Base scenario; the bundled `scale/tree_depth3` when `None`.
    pub scenario: Option<PathBuf>,
    pub branching: u32,
    pub max_depth: u32,
    pub out: PathBuf,
    pub quiet: bool,
    pub force: bool,
}

pub fn run(args: DepthArgs, ctx: &Context) -> Result<(), CliError> {
    let loaded = match &args.scenario {
        Some(path) => super::load_scenario(path, ctx)?,
        None => ecoswarm::scenario::load_bundled("scale/tree_depth3", &ctx.assets)?,
    };
    // The experiment reshapes one swarm; beside others it would measure their interference too.
    if !loaded.scenario.more_swarms.is_empty() {
        return Err(CliError::input(format!(
            "{}: more_swarms: depth flies one swarm, and this scenario has {}; remove more_swarms to sweep the first",
            loaded.path.display(),
            loaded.scenario.swarms().len()
        )));
    }
    let folder = OutputFolder::claim(&args.out, &output::DEPTH, args.force)?;
    let bar = super::progress::bar(u64::from(args.max_depth), "depth", args.quiet);
    let report = ecoswarm::experiments::depth_sweep(&loaded, args.branching, args.max_depth, super::stop(), |d| bar.set_position(u64::from(d - 1)));
    bar.finish_and_clear();
    let (Ok(csv_bytes), Ok(mut json_bytes)) = (ecoswarm::telemetry::csv_bytes(&report.rows), serde_json::to_vec_pretty(&report)) else {
        return Err(CliError::failure("cannot serialise the depth table"));
    };
    json_bytes.push(b'\n');
    ecoswarm::telemetry::write_files(&args.out, &[("depth.csv", &csv_bytes), ("depth.json", &json_bytes)])
        .map_err(|e| CliError::failure(format!("{}: {e}", args.out.display())))?;
    let written = vec!["depth.csv".to_string(), "depth.json".to_string()];
    folder.remove_stale(&written)?;
    if !args.quiet {
        say!(
            "{:>5} {:>9} {:>12} {:>12} {:>8} {:>14} {:>14} {:>9} {:>10} {:>8}",
            "depth",
            "followers",
            "adaptive_mWh",
            "always_mWh",
            "saved_%",
            "adapt_obs/agt",
            "always_obs/agt",
            "sensing",
            "latency_s",
            "radio_m"
        );
        for r in &report.rows {
            say!(
                "{:>5} {:>9} {:>12.1} {:>12.1} {:>8.1} {:>14} {:>14} {:>9} {:>10.2} {:>8}",
                r.depth,
                r.followers,
                r.adaptive_sensor_mwh,
                r.always_on_sensor_mwh,
                r.sensor_energy_saved_pct,
                format!("{}/{}", r.adaptive_collisions - r.adaptive_agent_collisions, r.adaptive_agent_collisions),
                format!("{}/{}", r.always_on_collisions - r.always_on_agent_collisions, r.always_on_agent_collisions),
                r.followers_sensing,
                r.deepest_latency_max_s,
                r.radio_range_m
            );
        }
        say!("{}", output::wrote(&args.out, &written));
    }
    if report.complete {
        Ok(())
    } else {
        Err(CliError::interrupted(format!(
            "interrupted: depths {:?} not done; {} holds the finished ones (\"complete\": false)",
            report.not_done,
            args.out.display()
        )))
    }
}
