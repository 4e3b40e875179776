//! The `ecoswarm` command line: the options (clap) and which subcommand runs; each subcommand
//! lives in its own file under `cli/`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use ecoswarm::prelude::*;

mod cli;

use cli::{CliError, Context};

#[derive(Parser)]
#[command(name = "ecoswarm", version, about = "Energy-aware leader–follower drone swarm simulator")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Folder holding `hardware/<profile>.ron` (default: $ECOSWARM_ASSETS, else the profiles built into ecoswarm).
    #[arg(long, global = true)]
    assets: Option<PathBuf>,
    /// Threads for the stages' parallel loops: the one running the schedule and K − 1 workers beside it (outputs are the same bytes for any count).
    #[arg(long, global = true, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=256))]
    threads: u32,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario and write summary.json, agents.csv, events.jsonl and agents_summary.csv.
    Run {
        /// A scenario file, or a bundled one by name (paper/static, scale/deep_tree, …).
        scenario: PathBuf,
        /// Output folder (default: runs/<scenario name>-<policy>/).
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
        /// How the per-tick rows are written: agents.csv, or agents.parquet (the same columns and types).
        #[arg(long, value_parser = ["csv", "parquet"], default_value = "csv")]
        rows: String,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// Also draw trajectories, separation and energy (PNG and SVG).
        #[arg(long)]
        plots: bool,
        /// Also write replay.html, a self-contained page that plays the run.
        #[arg(long)]
        replay: bool,
        /// Write into an output folder that holds files ecoswarm did not write.
        #[arg(long)]
        force: bool,
    },
    /// Check a scenario or sweep file: exit 0, or exit 2 with file:line:col: field: message.
    Validate { scenario: PathBuf },
    /// Print the reference of scenario files, hardware profiles and sweep files (every field:
    /// type, unit, default, allowed range) as Markdown, as in docs/scenario.md.
    Schema {
        /// Print the JSON Schema instead.
        #[arg(long)]
        json: bool,
    },
    /// Time the static paper world with many followers; print one JSON line.
    Bench {
        /// Followers (besides the leader).
        #[arg(long, default_value_t = 10_000)]
        followers: u32,
        /// tree:B (branching B), line, v or grid.
        #[arg(long, default_value = "tree:4")]
        formation: String,
        /// Ticks to time.
        #[arg(long, default_value_t = 100)]
        ticks: u64,
        #[arg(long, value_parser = ["adaptive", "always-on"], default_value = "adaptive")]
        policy: String,
        /// Give every sensor a 360° sweep of this many rays.
        #[arg(long)]
        rays: Option<u32>,
        /// Split the followers into this many swarms side by side, each with its own leader.
        #[arg(long, default_value_t = 1)]
        swarms: u32,
        /// The like-for-like preset for ARGoS's foot-bot figures: every agent senses (always-on)
        /// with a 24-ray sweep and sends a beacon every tick, robots on a 1 m grid (1 per m²),
        /// 8.5 cm body radius as a foot-bot's.
        #[arg(long, conflicts_with_all = ["formation", "policy", "rays"])]
        compare_argos: bool,
        /// How agents avoid: `velocity-obstacles` (the scenario's own: ORCA on movers and, over
        /// neighbour beacons, between agents) or `headings` (Algorithm 7 on movers too, the
        /// fixed separation push between agents, no beacons), to time what the first costs.
        #[arg(long, value_parser = ["velocity-obstacles", "headings"], default_value = "velocity-obstacles")]
        avoidance: String,
    },
    /// The swarm-depth experiment: trees of depth 1 to --max-depth through a scenario, adaptive and
    /// always-on; writes depth.csv and depth.json (energy saved, collisions, end-to-end latency).
    Depth {
        /// Base scenario (its tree spacing, hop latency, obstacles and mission are kept; default:
        /// the bundled scale/tree_depth3).
        scenario: Option<PathBuf>,
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(2..=16))]
        branching: u32,
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=8))]
        max_depth: u32,
        #[arg(long, default_value = "runs/depth")]
        out: PathBuf,
        #[arg(long)]
        quiet: bool,
        #[arg(long)]
        force: bool,
    },
    /// Mission life: a patrol flown under each leadership rule and each sensing policy until the
    /// first battery is empty (--to-the-end: every battery); writes endurance.csv and
    /// endurance.json (mission life, handovers, energy by component, the rotation model line) and
    /// the pictures battery.png and mission_life.png (with SVGs).
    Endurance {
        /// The patrol (default: the bundled endurance/patrol_v3).
        scenario: Option<PathBuf>,
        /// A leadership rule to fly, as the scenario writes it (repeat for several; default:
        /// Fixed, RotateBelow(90), RotateEvery(600), RotateBelowRelative(5)).
        #[arg(long, value_parser = cli::endurance::parse_leadership)]
        leadership: Vec<ecoswarm::scenario::Leadership>,
        /// Count propulsion (on: the bundled multirotor profile unless the scenario's has it;
        /// off: not counted). Default: as the scenario's hardware profile says.
        #[arg(long, value_parser = ["on", "off"])]
        propulsion: Option<String>,
        /// Fly until every battery is empty (the loss of the swarm), not only the first.
        #[arg(long)]
        to_the_end: bool,
        /// Runs flown at once.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        #[arg(long, default_value = "runs/endurance")]
        out: PathBuf,
        #[arg(long)]
        quiet: bool,
        #[arg(long)]
        force: bool,
    },
    /// The crossing suite (scenarios/crossing/: movers crossing, meeting and overtaking each
    /// follower of a V3, a V5 and a line) under every policy; prints the table, writes crossing.csv.
    Crossing {
        #[arg(long, default_value = "runs/crossing")]
        out: PathBuf,
        /// Write the suite's scenario files into DIR instead of flying them.
        #[arg(long)]
        write_scenarios: Option<PathBuf>,
        #[arg(long)]
        quiet: bool,
        #[arg(long)]
        force: bool,
    },
    /// Seeded random obstacle fields (static and moving) with random fault mixes, each flown under
    /// every policy; prints the table and writes stress.csv and stress.json.
    Stress {
        #[arg(long, default_value_t = 20)]
        runs: u32,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The mission the fields are put in (the swarm, its start and destination are kept;
        /// default: the bundled paper/static).
        #[arg(long)]
        scenario: Option<PathBuf>,
        #[arg(long, default_value = "runs/stress")]
        out: PathBuf,
        #[arg(long)]
        quiet: bool,
        #[arg(long)]
        force: bool,
    },
    /// Run a parameter sweep (grid or seeded random sample) on the local cores; one results.csv
    /// row per run, resumable (finished runs are skipped on a rerun).
    Sweep {
        sweep: PathBuf,
        #[arg(long, default_value = "runs/sweep")]
        out: PathBuf,
        /// Run only shard I of N (runs whose number is I modulo N), e.g. a Slurm array task.
        #[arg(long, value_parser = cli::sweep::parse_shard)]
        shard: Option<(usize, usize)>,
        /// Simulations at once (default: the machine's cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Keep each run's own outputs (summary.json, agents.csv, events.jsonl,
        /// agents_summary.csv) in OUT/runs/<run>/.
        #[arg(long)]
        keep_runs: bool,
        #[arg(long)]
        quiet: bool,
    },
    /// Combine sweep shards into OUT/results.csv: every shard of one sweep, every run present.
    Merge {
        out: PathBuf,
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Write what there is, marked `"partial": true` in OUT/merge.json with the missing runs.
        #[arg(long)]
        allow_partial: bool,
        #[arg(long)]
        quiet: bool,
    },
    /// Run the paper's six Figure 8 cases and Figure 9; write reproduce.json, reproduce.csv, fig9.csv.
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "runs/reproduce")]
        out: PathBuf,
        /// Folder with static.ron and dynamic_s{1,2,3}.ron (default: the bundled paper scenarios).
        #[arg(long)]
        scenarios: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        #[arg(long)]
        force: bool,
    },
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { cli::BAD_INPUT } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let ctx = Context { assets: Assets::resolve(cli.assets.clone()) };
    cli::catch_interrupts();
    ecoswarm::sim::init_threads(cli.threads as usize);
    match dispatch(cli.command, cli.threads, &ctx) {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError { code, message }) => {
            if !message.is_empty() {
                if code == cli::INTERRUPTED_EXIT {
                    eprintln!("{message}");
                } else {
                    eprintln!("error: {message}");
                }
            }
            ExitCode::from(code)
        }
    }
}

fn dispatch(command: Command, threads: u32, ctx: &Context) -> Result<(), CliError> {
    match command {
        Command::Run { scenario, out, policy, seed, record_every, rows, quiet, plots, replay, force } => {
            let policy = policy.as_deref().and_then(Policy::from_name);
            let rows = if rows == "parquet" { ecoswarm::telemetry::RowFormat::Parquet } else { ecoswarm::telemetry::RowFormat::Csv };
            cli::run::run(cli::run::RunArgs { scenario, out, policy, seed, record_every, rows, quiet, plots, replay, force }, ctx)
        }
        Command::Validate { scenario } => cli::validate::run(&scenario, ctx),
        Command::Schema { json } => {
            let text = if json {
                serde_json::to_string_pretty(&ecoswarm::scenario::reference::json_schema()).map_err(CliError::failure)? + "\n"
            } else {
                ecoswarm::sweep::reference_markdown()
            };
            print!("{text}");
            Ok(())
        }
        Command::Bench { followers, formation, ticks, policy, rays, swarms, compare_argos, avoidance } => {
            let policy = Policy::from_name(&policy).unwrap_or_default();
            let mut args = if compare_argos {
                cli::bench::BenchArgs::argos(followers, ticks, threads, swarms)
            } else {
                cli::bench::BenchArgs { followers, formation, ticks, threads, policy, rays, swarms, argos: false, by_headings: false }
            };
            args.by_headings = avoidance == "headings";
            let report = cli::bench::run(&args, &ctx.assets).map_err(CliError::input)?;
            let line = serde_json::to_string(&report).map_err(CliError::failure)?;
            cli::say!("{line}");
            Ok(())
        }
        Command::Depth { scenario, branching, max_depth, out, quiet, force } => {
            cli::depth::run(cli::depth::DepthArgs { scenario, branching, max_depth, out, quiet, force }, ctx)
        }
        Command::Endurance { scenario, leadership, propulsion, to_the_end, jobs, out, quiet, force } => {
            let propulsion = propulsion.map(|p| p == "on");
            cli::endurance::run(cli::endurance::EnduranceArgs { scenario, leadership, propulsion, to_the_end, jobs, out, quiet, force }, ctx)
        }
        Command::Crossing { out, write_scenarios, quiet, force } => {
            cli::crossing::run(cli::crossing::CrossingArgs { out, write_scenarios, quiet, force }, ctx)
        }
        Command::Stress { runs, seed, scenario, out, quiet, force } => {
            cli::stress::run(cli::stress::StressArgs { runs, seed, scenario, out, quiet, force }, ctx)
        }
        Command::Sweep { sweep, out, shard, jobs, keep_runs, quiet } => {
            cli::sweep::run(cli::sweep::SweepArgs { sweep, out, shard, jobs, keep_runs, quiet }, ctx)
        }
        Command::Merge { out, shards, allow_partial, quiet } => cli::sweep::merge(&out, &shards, allow_partial, quiet),
        Command::Reproduce { out, scenarios, quiet, force } => {
            cli::reproduce::run(cli::reproduce::ReproduceArgs { out, scenarios, quiet, force }, ctx)
        }
    }
}
