//! The `ecoswarm` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;

/// Prints a line to stdout; a closed pipe (`ecoswarm … | head`) is not an error worth a panic.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}
use ecoswarm::experiments::CaseResult;
use ecoswarm::prelude::*;
use ecoswarm::sim::RunEnd;

#[derive(Parser)]
#[command(name = "ecoswarm", version, about = "Energy-aware leader–follower drone swarm simulator")]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Folder holding `hardware/<profile>.ron` (default: the crate's `assets/`, or $ECOSWARM_ASSETS).
    #[arg(long, global = true)]
    assets: Option<PathBuf>,
    /// Worker threads for the stages' parallel loops (outputs are the same bytes for any count).
    #[arg(long, global = true, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=256))]
    threads: u32,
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
        /// Also draw trajectories, separation and energy (PNG and SVG).
        #[arg(long)]
        plots: bool,
        /// Also write replay.html, a self-contained page that plays the run.
        #[arg(long)]
        replay: bool,
    },
    /// Check a scenario file: exit 0, or exit 2 with the error.
    Validate { scenario: PathBuf },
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
    },
    /// The swarm-depth experiment: trees of depth 1 to --max-depth through a scenario, adaptive and
    /// always-on; writes depth.csv and depth.json (energy saved, collisions, end-to-end latency).
    Depth {
        /// Base scenario (its tree spacing, hop latency, obstacles and mission are kept).
        #[arg(default_value = "scenarios/scale/tree_depth3.ron")]
        scenario: PathBuf,
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(2..=16))]
        branching: u32,
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=8))]
        max_depth: u32,
        #[arg(long, default_value = "runs/depth")]
        out: PathBuf,
        #[arg(long)]
        quiet: bool,
    },
    /// Seeded random obstacle fields (static and moving) with random fault mixes, each flown under
    /// every policy; prints the table and writes stress.csv and stress.json.
    Stress {
        #[arg(long, default_value_t = 20)]
        runs: u32,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The mission the fields are put in (the swarm, its start and destination are kept).
        #[arg(long, default_value = "scenarios/paper/static.ron")]
        scenario: PathBuf,
        #[arg(long, default_value = "runs/stress")]
        out: PathBuf,
        #[arg(long)]
        quiet: bool,
    },
    /// Run a parameter sweep (grid or seeded random sample) on the local cores; one results.csv
    /// row per run, resumable (finished runs are skipped on a rerun).
    Sweep {
        sweep: PathBuf,
        #[arg(long, default_value = "runs/sweep")]
        out: PathBuf,
        /// Run only shard I of N (runs whose number is I modulo N), e.g. a Slurm array task.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
        /// Simulations at once (default: the machine's cores).
        #[arg(long)]
        jobs: Option<usize>,
        #[arg(long)]
        quiet: bool,
    },
    /// Combine the results.csv of sweep shards into OUT/results.csv.
    Merge {
        out: PathBuf,
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
    /// Run the paper's six Figure 8 cases and Figure 9; write reproduce.json, reproduce.csv, fig9.csv.
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "runs/reproduce")]
        out: PathBuf,
        /// Folder with static.ron and dynamic_s{1,2,3}.ron (default: the crate's scenarios/paper).
        #[arg(long)]
        scenarios: Option<PathBuf>,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
    },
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
    say!("{} · policy {} · seed {} · {} ticks of {} s", s.scenario, s.policy, s.seed, s.ticks, s.dt_s);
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

/// `reproduce.csv`: one row per case; sensor-on seconds for agents 1 to 5 (empty where the
/// case has no such agent or the paper states none).
fn reproduce_csv(cases: &[CaseResult]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> =
        ["case", "paper_mwh", "sensor_mwh", "difference_pct", "compute_mwh", "radio_mwh", "total_mwh", "collisions"].map(String::from).to_vec();
    for a in 1..=5 {
        header.push(format!("on_s_{a}"));
        header.push(format!("paper_on_s_{a}"));
    }
    w.write_record(&header)?;
    for c in cases {
        let mut row = vec![
            c.case.to_string(),
            c.paper_mwh.to_string(),
            format!("{:.3}", c.sensor_mwh),
            format!("{:.2}", c.difference_pct),
            format!("{:.3}", c.compute_mwh),
            format!("{:.3}", c.radio_mwh),
            format!("{:.3}", c.total_mwh),
            c.collisions.to_string(),
        ];
        for a in 1..=5 {
            let key = a.to_string();
            row.push(c.sensor_on_s.get(&key).map_or(String::new(), |v| format!("{v:.1}")));
            row.push(c.paper_sensor_on_s.get(&key).map_or(String::new(), |v| format!("{v:.1}")));
        }
        w.write_record(&row)?;
    }
    w.into_inner().map_err(|e| csv::Error::from(std::io::Error::other(e.to_string())))
}

fn run_reproduce(out: &Path, scenarios: &Path, assets: &Path, quiet: bool) -> ExitCode {
    let fig9_runs = 3 * ecoswarm::experiments::SPEED_FACTORS.len();
    let bar = cli::progress::bar((ecoswarm::experiments::paper_cases().len() + fig9_runs) as u64, "reproduce", quiet);
    let report = |c: &CaseResult| {
        bar.inc(1);
        if !quiet {
            let on: Vec<String> = c
                .sensor_on_s
                .iter()
                .filter(|(id, _)| id.as_str() != "1")
                .map(|(id, t)| {
                    let paper = c.paper_sensor_on_s.get(id).map_or("-".to_string(), |p| format!("{p:.0}"));
                    format!("{id}:{t:.1}/{paper}")
                })
                .collect();
            bar.suspend(|| {
                say!(
                    "{:<17} paper {:>6.0}  ours {:>7.1} mWh ({:+5.1}%)  total {:>7.1}  collisions {}  followers on s (ours/paper) {}",
                    c.case,
                    c.paper_mwh,
                    c.sensor_mwh,
                    c.difference_pct,
                    c.total_mwh,
                    c.collisions,
                    on.join(" ")
                )
            });
        }
    };
    let cases = match ecoswarm::experiments::reproduce(scenarios, assets, report) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(BAD_INPUT);
        }
    };
    let fig9 = match ecoswarm::experiments::figure9(scenarios, assets, |_| bar.inc(1)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(BAD_INPUT);
        }
    };
    let json = serde_json::to_vec_pretty(&serde_json::json!({ "cases": cases }));
    let csv = reproduce_csv(&cases);
    let fig9_csv = ecoswarm::telemetry::csv_bytes(&fig9);
    let (Ok(mut json), Ok(csv), Ok(fig9_csv)) = (json, csv, fig9_csv) else {
        eprintln!("error: cannot serialise the reproduction");
        return ExitCode::FAILURE;
    };
    json.push(b'\n');
    if let Err(e) = ecoswarm::telemetry::write_files(out, &[("reproduce.csv", &csv), ("fig9.csv", &fig9_csv), ("reproduce.json", &json)]) {
        eprintln!("error: cannot write {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    if let Err(e) = ecoswarm::plots::plot_figure8(out, &cases).and_then(|_| ecoswarm::plots::plot_figure9(out, &fig9)) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    if !quiet {
        say!("wrote {}/{{reproduce.json, reproduce.csv, fig9.csv, fig8.png/svg, fig9.png/svg}}", out.display());
    }
    ExitCode::SUCCESS
}

fn run_depth(loaded: &LoadedScenario, branching: u32, max_depth: u32, out: &Path, quiet: bool) -> ExitCode {
    // The experiment reshapes one swarm; beside others it would measure their interference too.
    if !loaded.scenario.more_swarms.is_empty() {
        eprintln!(
            "error: {}: more_swarms: depth flies one swarm, and this scenario has {}; remove more_swarms to sweep the first",
            loaded.path.display(),
            loaded.scenario.swarms().len()
        );
        return ExitCode::from(BAD_INPUT);
    }
    let bar = cli::progress::bar(u64::from(max_depth), "depth", quiet);
    let rows = ecoswarm::experiments::depth_sweep(loaded, branching, max_depth, |d| bar.set_position(u64::from(d - 1)));
    bar.finish_and_clear();
    let (Ok(csv_bytes), Ok(json_bytes)) = (ecoswarm::telemetry::csv_bytes(&rows), serde_json::to_vec_pretty(&rows)) else {
        eprintln!("error: cannot serialise the depth table");
        return ExitCode::FAILURE;
    };
    if let Err(e) = ecoswarm::telemetry::write_files(out, &[("depth.csv", &csv_bytes), ("depth.json", &json_bytes)]) {
        eprintln!("error: {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    if !quiet {
        say!(
            "{:>5} {:>9} {:>12} {:>12} {:>8} {:>10} {:>10} {:>9} {:>12}",
            "depth",
            "followers",
            "adaptive_mWh",
            "always_mWh",
            "saved_%",
            "coll_adapt",
            "coll_alway",
            "sensing",
            "latency_s"
        );
        for r in &rows {
            say!(
                "{:>5} {:>9} {:>12.1} {:>12.1} {:>8.1} {:>10} {:>10} {:>9} {:>12.2}",
                r.depth,
                r.followers,
                r.adaptive_sensor_mwh,
                r.always_on_sensor_mwh,
                r.sensor_energy_saved_pct,
                r.adaptive_collisions,
                r.always_on_collisions,
                r.followers_sensing,
                r.deepest_latency_max_s
            );
        }
        say!("wrote {}/depth.csv and depth.json", out.display());
    }
    ExitCode::SUCCESS
}

fn run_stress(loaded: &LoadedScenario, runs: u32, seed: u64, out: &Path, quiet: bool) -> ExitCode {
    let bar = cli::progress::bar(u64::from(runs), "stress", quiet);
    let report = ecoswarm::experiments::stress(loaded, runs, seed, |k| bar.set_position(u64::from(k)));
    bar.finish_and_clear();
    let (Ok(csv_bytes), Ok(json_bytes)) = (ecoswarm::telemetry::csv_bytes(&report.rows), serde_json::to_vec_pretty(&report)) else {
        eprintln!("error: cannot serialise the stress table");
        return ExitCode::FAILURE;
    };
    if let Err(e) = ecoswarm::telemetry::write_files(out, &[("stress.csv", &csv_bytes), ("stress.json", &json_bytes)]) {
        eprintln!("error: {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    // Each field as a scenario file, to fly it again with `ecoswarm run`.
    for (run, field) in report.fields.iter().enumerate() {
        let text = ron::ser::to_string_pretty(field, ron::ser::PrettyConfig::default()).unwrap_or_default();
        if let Err(e) = ecoswarm::telemetry::write_files(&out.join("fields"), &[(&format!("field-{run}.ron"), text.as_bytes())]) {
            eprintln!("error: {}: {e}", out.display());
            return ExitCode::FAILURE;
        }
    }
    if !quiet {
        say!("{runs} random fields from seed {seed}, each under every policy");
        say!(
            "{:<17} {:>5} {:>10} {:>14} {:>11} {:>16} {:>15}",
            "policy",
            "runs",
            "collisions",
            "runs_collided",
            "near_misses",
            "danger_off_s",
            "sensor_mWh"
        );
        for t in &report.totals {
            say!(
                "{:<17} {:>5} {:>10} {:>14} {:>11} {:>16.1} {:>15.1}",
                t.policy,
                t.runs,
                t.collisions,
                t.runs_with_collisions,
                t.near_misses,
                t.danger_sensor_off_s,
                t.mean_sensor_mwh
            );
        }
        if report.adaptive_worse_on.is_empty() {
            say!("adaptive collided on no field where always-on did not");
        } else {
            say!("adaptive collided where always-on did not on fields {:?}", report.adaptive_worse_on);
        }
        say!("wrote {}/stress.csv, stress.json and fields/field-K.ron", out.display());
    }
    ExitCode::SUCCESS
}

/// `I/N` with I < N.
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or("expected I/N, e.g. 0/4")?;
    let (i, n): (usize, usize) = (i.parse().map_err(|_| "I is not a number")?, n.parse().map_err(|_| "N is not a number")?);
    if n == 0 || i >= n { Err(format!("shard {i}/{n}: need 0 ≤ I < N")) } else { Ok((i, n)) }
}

fn run_sweep_command(sweep: &Path, out: &Path, shard: Option<(usize, usize)>, jobs: Option<usize>, assets: &Path, quiet: bool) -> ExitCode {
    let spec = match ecoswarm::sweep::load_sweep(sweep) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(BAD_INPUT);
        }
    };
    let base_path = sweep.parent().unwrap_or(Path::new(".")).join(&spec.base);
    let base = match load_or_report(&base_path, assets) {
        Ok(l) => l,
        Err(code) => return code,
    };
    let mut runs = ecoswarm::sweep::plan(&spec);
    let total = runs.len();
    if let Some((i, n)) = shard {
        runs = ecoswarm::sweep::shard(runs, i, n);
    }
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let bar = cli::progress::bar(runs.len() as u64, "sweep", quiet);
    let result = ecoswarm::sweep::run_sweep(&base, &runs, out, jobs, |done, todo| {
        bar.set_length(todo as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    match result {
        Ok(flown) => {
            if !quiet {
                say!(
                    "{}: {} runs in this shard of {total}; {flown} flown, {} already done; {}/results.csv",
                    spec.name,
                    runs.len(),
                    runs.len() - flown,
                    out.display()
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(BAD_INPUT)
        }
    }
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
    let assets = cli.assets.clone().unwrap_or_else(default_assets_dir);
    // The first Ctrl-C stops a run between ticks, and its outputs are still written.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed));
    ecoswarm::sim::init_threads(cli.threads as usize);
    match cli.command {
        Command::Validate { scenario } => match load_or_report(&scenario, &assets) {
            Ok(loaded) => {
                say!(
                    "{}: ok ({} agents in {} swarm(s), {} obstacles, {} s)",
                    scenario.display(),
                    loaded.scenario.agent_count(),
                    loaded.scenario.swarms().len(),
                    loaded.scenario.obstacles.len(),
                    loaded.scenario.duration_s
                );
                ExitCode::SUCCESS
            }
            Err(code) => code,
        },
        Command::Bench { followers, formation, ticks, policy, rays, swarms } => {
            let args = cli::bench::BenchArgs {
                followers,
                formation,
                ticks,
                threads: cli.threads,
                policy: Policy::from_name(&policy).unwrap_or_default(),
                rays,
                swarms,
            };
            let scenarios = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper");
            match cli::bench::run(&args, &scenarios, &assets) {
                Ok(report) => match serde_json::to_string(&report) {
                    Ok(line) => {
                        say!("{line}");
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("error: {e}");
                        ExitCode::FAILURE
                    }
                },
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(BAD_INPUT)
                }
            }
        }
        Command::Sweep { sweep, out, shard, jobs, quiet } => run_sweep_command(&sweep, &out, shard, jobs, &assets, quiet),
        Command::Merge { out, shards } => {
            let inputs: Vec<&Path> = shards.iter().map(PathBuf::as_path).collect();
            match ecoswarm::sweep::merge(&out, &inputs) {
                Ok(n) => {
                    say!("merged {n} runs from {} shards into {}/results.csv", shards.len(), out.display());
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::Stress { runs, seed, scenario, out, quiet } => {
            let loaded = match load_or_report(&scenario, &assets) {
                Ok(l) => l,
                Err(code) => return code,
            };
            run_stress(&loaded, runs, seed, &out, quiet)
        }
        Command::Depth { scenario, branching, max_depth, out, quiet } => {
            let loaded = match load_or_report(&scenario, &assets) {
                Ok(l) => l,
                Err(code) => return code,
            };
            run_depth(&loaded, branching, max_depth, &out, quiet)
        }
        Command::Reproduce { out, scenarios, quiet } => {
            let scenarios = scenarios.unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper"));
            run_reproduce(&out, &scenarios, &assets, quiet)
        }
        Command::Run { scenario, out, policy, seed, record_every, quiet, plots, replay } => {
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
            let bar = cli::progress::bar(sim.total_ticks(), "ticks", quiet);
            // agents.csv goes to disk as the run goes; rows stay in memory only for the
            // pictures and the replay, which draw from them.
            let mut spool = match ecoswarm::telemetry::RowSpool::create(&out) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: cannot write {}: {e}", out.display());
                    return ExitCode::FAILURE;
                }
            };
            let mut kept: Vec<ecoswarm::telemetry::AgentRow> = Vec::new();
            let end = sim.run_streaming(
                |k| {
                    if k % 50 == 0 {
                        bar.set_position(k);
                    }
                    interrupted()
                },
                |rows| {
                    if plots || replay {
                        kept.extend_from_slice(rows);
                    }
                    spool.write(rows)
                },
            );
            bar.finish_and_clear();
            let end = match end.and_then(|end| spool.finish().map(|_| end)) {
                Ok(end) => end,
                Err(e) => {
                    eprintln!("error: cannot write {}/agents.csv: {e}", out.display());
                    return ExitCode::FAILURE;
                }
            };
            let summary = sim.summary();
            let recorder = &mut *sim.world.resource_mut::<ecoswarm::telemetry::Recorder>();
            recorder.rows = kept;
            let (events, summary_bytes) = match (ecoswarm::telemetry::events_jsonl(&recorder.events), ecoswarm::telemetry::summary_json(&summary)) {
                (Ok(e), Ok(s)) => (e, s),
                (Err(e), _) | (_, Err(e)) => {
                    eprintln!("error: cannot serialise outputs: {e}");
                    return ExitCode::FAILURE;
                }
            };
            // The summary last, as `write_outputs` does.
            if let Err(e) = ecoswarm::telemetry::write_files(&out, &[("events.jsonl", &events), ("summary.json", &summary_bytes)]) {
                eprintln!("error: cannot write {}: {e}", out.display());
                return ExitCode::FAILURE;
            }
            let recorder = sim.world.resource::<ecoswarm::telemetry::Recorder>();
            if plots {
                let data = ecoswarm::plots::RunPlotData { scenario: &loaded, rows: &recorder.rows, summary: &summary };
                if let Err(e) = ecoswarm::plots::plot_run(&out, &data) {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            }
            if replay {
                let page = ecoswarm::replay::replay_html(&loaded, recorder, &summary);
                if let Err(e) = ecoswarm::telemetry::write_files(&out, &[("replay.html", page.as_bytes())]) {
                    eprintln!("error: cannot write {}: {e}", out.display());
                    return ExitCode::FAILURE;
                }
            }
            if !quiet {
                print_table(&summary);
                say!("wrote {}/{{summary.json, agents.csv, events.jsonl}}", out.display());
            }
            match end {
                RunEnd::Completed => ExitCode::SUCCESS,
                RunEnd::Interrupted => {
                    eprintln!(
                        "interrupted after {} of {} ticks: {} holds the partial run (\"complete\": false)",
                        summary.ticks,
                        sim.total_ticks(),
                        out.display()
                    );
                    ExitCode::from(130)
                }
                RunEnd::NumericalFailure { .. } => {
                    eprintln!("error: {end}; {} holds the run up to it (\"complete\": false)", out.display());
                    ExitCode::FAILURE
                }
            }
        }
    }
}

static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether SIGINT (Ctrl-C) arrived; the run loops check it between ticks.
fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed)
}
