//! The `ecoswarm` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use ecoswarm::prelude::*;

#[derive(Parser)]
#[command(name = "ecoswarm", version, about = "Energy-aware leader–follower drone swarm simulator")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Folder holding `hardware/<profile>.ron` (default: the crate's `assets/`, or $ECOSWARM_ASSETS).
    #[arg(long, global = true)]
    assets: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario and write summary.json, agents.csv and events.jsonl.
    Run {
        scenario: PathBuf,
        /// Output folder (default: runs/<scenario name>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Sensing policy, overriding the file's.
        #[arg(long, value_parser = ["always-on", "leader-triggered", "adaptive"])]
        policy: Option<String>,
        /// Seed, overriding the file's.
        #[arg(long)]
        seed: Option<u64>,
        /// Keep an agents.csv row every N ticks, overriding the file's.
        #[arg(long)]
        record_every: Option<u32>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
    },
    /// Check a scenario file: exit 0, or exit 2 with the error.
    Validate { scenario: PathBuf },
}

/// Exit code for bad input (scenario or arguments).
const BAD_INPUT: u8 = 2;

fn load_or_report(path: &Path, assets: &Path) -> Result<LoadedScenario, ExitCode> {
    load(path, assets).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(BAD_INPUT)
    })
}

fn print_table(s: &Summary) {
    println!("{} · policy {} · seed {} · {} ticks of {} s", s.scenario, s.policy, s.seed, s.ticks, s.dt_s);
    println!(
        "{:>5} {:>8} {:>9} {:>7} {:>8} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "agent", "role", "sensor_s", "high_s", "dev_m", "sensor", "compute", "radio", "total", "batt_%"
    );
    for a in &s.agents {
        println!(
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
    let e = &s.energy_mwh;
    println!("energy mWh: sensor {:.1} · compute {:.1} · radio {:.2} · total {:.1}", e.sensor, e.compute, e.radio, e.total);
    let fmt = |v: Option<f32>| v.map_or("none within 50 m".to_string(), |v| format!("{v:.2} m"));
    println!(
        "collisions {} · min clearance {} · min separation {} · destination {}",
        s.collisions,
        fmt(s.min_clearance_m),
        fmt(s.min_separation_m),
        if s.reached_destination { "reached" } else { "NOT reached" }
    );
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { BAD_INPUT } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let assets = cli.assets.unwrap_or_else(default_assets_dir);
    match cli.command {
        Command::Validate { scenario } => match load_or_report(&scenario, &assets) {
            Ok(loaded) => {
                println!(
                    "{}: ok ({} agents, {} obstacles, {} s)",
                    scenario.display(),
                    loaded.scenario.swarm.agents,
                    loaded.scenario.obstacles.len(),
                    loaded.scenario.duration_s
                );
                ExitCode::SUCCESS
            }
            Err(code) => code,
        },
        Command::Run { scenario, out, policy, seed, record_every, quiet } => {
            let mut loaded = match load_or_report(&scenario, &assets) {
                Ok(l) => l,
                Err(code) => return code,
            };
            if let Some(n) = record_every {
                if n == 0 {
                    eprintln!("error: --record-every must be at least 1");
                    return ExitCode::from(BAD_INPUT);
                }
                loaded.scenario.output.record_every_ticks = n;
            }
            let policy = policy.as_deref().and_then(Policy::from_name);
            let out = out.unwrap_or_else(|| Path::new("runs").join(&loaded.scenario.name));
            let mut sim = Simulation::new(&loaded, policy, seed);
            sim.run();
            let summary = sim.summary();
            let outputs = match sim.outputs() {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("error: cannot serialise outputs: {e}");
                    return ExitCode::FAILURE;
                }
            };
            if let Err(e) = write_outputs(&out, &outputs) {
                eprintln!("error: cannot write {}: {e}", out.display());
                return ExitCode::FAILURE;
            }
            if !quiet {
                print_table(&summary);
                println!("wrote {}/{{summary.json, agents.csv, events.jsonl}}", out.display());
            }
            ExitCode::SUCCESS
        }
    }
}
