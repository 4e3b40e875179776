//! `ecoswarm run SCENARIO`: one run, `agents.csv` streamed to disk between ticks, the other
//! files at the end (summary last), pictures and the replay on request.

use std::path::{Path, PathBuf};

use ecoswarm::prelude::*;
use ecoswarm::sim::RunEnd;
use ecoswarm::telemetry::{AgentRow, Recorder, RowFormat, RowSpool};

use super::output::{self, OutputFolder};
use super::{CliError, Context, say};

/// What to run.
pub struct RunArgs {
    pub scenario: PathBuf,
    pub out: Option<PathBuf>,
    pub policy: Option<Policy>,
    pub seed: Option<u64>,
    pub record_every: Option<u32>,
    /// `agents.csv` or `agents.parquet`.
    pub rows: RowFormat,
    pub quiet: bool,
    pub plots: bool,
    pub replay: bool,
    pub force: bool,
}

/// Most agents the table prints one by one; beyond, one line per swarm and role.
const AGENTS_PRINTED_MAX: usize = 40;

/// `runs/<scenario name>-<policy>/`.
pub fn default_out(loaded: &LoadedScenario, policy: Option<Policy>) -> PathBuf {
    Path::new("runs").join(format!("{}-{}", loaded.scenario.name, policy.unwrap_or(loaded.scenario.policy).name()))
}

pub fn run(args: RunArgs, ctx: &Context) -> Result<(), CliError> {
    let mut loaded = super::load_scenario(&args.scenario, ctx)?;
    if let Some(n) = args.record_every {
        if n == 0 {
            return Err(CliError::input("--record-every must be at least 1"));
        }
        loaded.scenario.output.record_every_ticks = n;
    }
    let out = args.out.clone().unwrap_or_else(|| default_out(&loaded, args.policy));
    let folder = OutputFolder::claim(&out, &output::RUN, args.force)?;
    let mut sim = Simulation::new(&loaded, args.policy, args.seed);
    let bar = super::progress::bar(sim.total_ticks(), "ticks", args.quiet);
    // agents.csv goes to disk as the run goes; rows stay in memory only for the pictures and
    // the replay, which draw from them.
    let rows_file = args.rows.file_name();
    let mut spool =
        RowSpool::create_as(&out, args.rows).map_err(|e| CliError::failure(format!("cannot write {}/{rows_file}: {e}", out.display())))?;
    let mut kept: Vec<AgentRow> = Vec::new();
    let keep = args.plots || args.replay;
    let stop = super::stop();
    let end = sim.run_streaming(
        |k| {
            if k % 50 == 0 {
                bar.set_position(k);
            }
            stop.requested()
        },
        |rows| {
            if keep {
                kept.extend_from_slice(rows);
            }
            spool.write(rows)
        },
    );
    bar.finish_and_clear();
    let end =
        end.and_then(|end| spool.finish().map(|_| end)).map_err(|e| CliError::failure(format!("cannot write {}/{rows_file}: {e}", out.display())))?;
    let summary = sim.summary();
    let recorder = &mut *sim.world.resource_mut::<Recorder>();
    recorder.rows = kept;
    let files =
        ecoswarm::telemetry::end_of_run_files(&summary, &recorder.events).map_err(|e| CliError::failure(format!("cannot serialise outputs: {e}")))?;
    let named: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (*n, b.as_slice())).collect();
    ecoswarm::telemetry::write_files(&out, &named).map_err(|e| CliError::failure(format!("cannot write {}: {e}", out.display())))?;
    let mut written: Vec<String> = vec![rows_file.into()];
    written.extend(files.iter().map(|(n, _)| n.to_string()));
    let recorder = sim.world.resource::<Recorder>();
    if args.plots {
        let data = ecoswarm::plots::RunPlotData { scenario: &loaded, rows: &recorder.rows, summary: &summary };
        let paths = ecoswarm::plots::plot_run(&out, &data).map_err(CliError::failure)?;
        written.extend(paths.iter().filter_map(|p| p.file_name().and_then(|n| n.to_str()).map(str::to_string)));
    }
    if args.replay {
        let page = ecoswarm::replay::replay_html(&loaded, recorder, &summary);
        ecoswarm::telemetry::write_files(&out, &[("replay.html", page.as_bytes())])
            .map_err(|e| CliError::failure(format!("cannot write {}: {e}", out.display())))?;
        written.push("replay.html".into());
    }
    let removed = folder.remove_stale(&written)?;
    if !args.quiet {
        print_table(&summary);
        say!("{}", output::wrote(&out, &written));
        if !removed.is_empty() {
            say!("removed an earlier run's {}", removed.join(", "));
        }
    }
    match end {
        RunEnd::Completed => Ok(()),
        RunEnd::Interrupted => Err(CliError::interrupted(format!(
            "interrupted after {} of {} ticks: {} holds the partial run (\"complete\": false)",
            summary.ticks,
            sim.total_ticks(),
            out.display()
        ))),
        RunEnd::NumericalFailure { .. } => Err(CliError::failure(format!("{end}; {} holds the run up to it (\"complete\": false)", out.display()))),
    }
}

fn print_table(s: &Summary) {
    say!("{} · policy {} · seed {} · {} ticks of {} s", s.scenario, s.policy, s.seed, s.ticks, s.dt_s);
    if s.agents.len() <= AGENTS_PRINTED_MAX {
        print_agents(s);
    } else {
        print_groups(s);
    }
    let e = &s.energy_mwh;
    say!("energy mWh: sensor {:.1} · compute {:.1} · radio {:.2} · total {:.1}", e.sensor, e.compute, e.radio, e.total);
    let fmt = |v: Option<f32>| v.map_or("none within 50 m".to_string(), |v| format!("{v:.2} m"));
    say!(
        "collisions {} · min clearance {} · min separation {} · destination {}",
        s.collisions,
        fmt(s.min_clearance_m),
        fmt(s.min_separation_m),
        if s.reached_destination { "reached" } else { "NOT reached" }
    );
    if s.swarms.len() > 1 {
        for w in &s.swarms {
            say!(
                "swarm {}: agents {}–{} · leader {} · sensor {:.1} · total {:.1} mWh · destination {}",
                w.swarm,
                w.first_agent,
                w.first_agent + w.agents.saturating_sub(1),
                w.final_leader.map_or("none".to_string(), |l| l.to_string()),
                w.energy_mwh.sensor,
                w.energy_mwh.total,
                if w.reached_destination { "reached" } else { "NOT reached" }
            );
        }
    }
}

fn print_agents(s: &Summary) {
    say!(
        "{:>5} {:>8} {:>9} {:>7} {:>8} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "agent",
        "role",
        "sensor_s",
        "high_s",
        "dev_m",
        "sensor",
        "compute",
        "radio",
        "total",
        "batt_%"
    );
    for a in &s.agents {
        say!(
            "{:>5} {:>8} {:>9.1} {:>7.1} {:>8} {:>9.1} {:>9.1} {:>9.2} {:>9.1} {:>8.2}",
            a.id,
            a.role,
            a.sensor_on_s,
            a.high_conscious_s,
            if a.deviated { format!("{:.1}", a.max_deviation_m) } else { "-".into() },
            a.energy_mwh.sensor,
            a.energy_mwh.compute,
            a.energy_mwh.radio,
            a.energy_mwh.total,
            a.battery_left_pct
        );
    }
}

/// One line per swarm and role: how many, how many ever sensed or deviated, energy summed,
/// the lowest battery (the per-agent figures are in `agents_summary.csv`).
fn print_groups(s: &Summary) {
    say!("{} agents: one line per swarm and role (every agent in agents_summary.csv)", s.agents.len());
    say!(
        "{:>5} {:>8} {:>7} {:>7} {:>8} {:>11} {:>11} {:>11} {:>10} {:>11} {:>9}",
        "swarm",
        "role",
        "agents",
        "sensed",
        "deviated",
        "sensor_s",
        "sensor",
        "compute",
        "radio",
        "total",
        "min_batt%"
    );
    let mut groups: std::collections::BTreeMap<(u32, &str), Vec<&ecoswarm::telemetry::AgentSummary>> = std::collections::BTreeMap::new();
    for a in &s.agents {
        groups.entry((s.swarm_of(a.id), a.role)).or_default().push(a);
    }
    for ((swarm, role), agents) in groups {
        let sum = |f: fn(&ecoswarm::telemetry::AgentSummary) -> f64| agents.iter().map(|a| f(a)).sum::<f64>();
        say!(
            "{:>5} {:>8} {:>7} {:>7} {:>8} {:>11.1} {:>11.1} {:>11.1} {:>10.2} {:>11.1} {:>9.2}",
            swarm,
            role,
            agents.len(),
            agents.iter().filter(|a| a.sensor_on_s > 0.0).count(),
            agents.iter().filter(|a| a.deviated).count(),
            sum(|a| a.sensor_on_s),
            sum(|a| a.energy_mwh.sensor),
            sum(|a| a.energy_mwh.compute),
            sum(|a| a.energy_mwh.radio),
            sum(|a| a.energy_mwh.total),
            agents.iter().map(|a| a.battery_left_pct).fold(f64::INFINITY, f64::min)
        );
    }
}
