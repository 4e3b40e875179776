//! `ecoswarm sweep SWEEP.ron`: many runs of one base scenario over a grid or a seeded random
//! sample of parameter values, one `results.csv` row per run; resumable, and shardable across
//! machines (`--shard I/N`, then `ecoswarm merge`).
//!
//! A parameter names a scenario field by its dotted path as the scenario file spells it
//! (`radio.loss_probability`, `swarm.agents`, `swarm.formation.Tree.branching`, `seed`), or
//! `policy` (`adaptive`, `always-on`, `leader-triggered`). Runs are numbered in the order of the
//! grid (the last parameter varying fastest) or of the sample; a run's number, its values and
//! its results do not depend on how many runs, shards or threads there are.

mod folder;
mod spec;

pub use folder::{MergeReport, SweepManifest, merge};

/// What the sweep part of the reference says before its sections.
const REFERENCE_PREAMBLE: &str = "
# Sweep file reference

A sweep is one RON file, `Sweep(name: \"…\", base: \"../paper/static.ron\", parameters: […])`,
run by `ecoswarm sweep`: its base scenario flown once per combination (or sample) of the
parameters' values, each parameter setting one field of the base by its path.
";

/// The whole reference `ecoswarm schema` prints and `docs/scenario.md` holds: the scenario
/// file, the hardware profile, and the sweep file.
pub fn reference_markdown() -> String {
    let schema = serde_json::to_value(schemars::schema_for!(SweepSpec)).unwrap_or(serde_json::Value::Null);
    crate::scenario::reference::markdown() + REFERENCE_PREAMBLE + &crate::scenario::reference::sections("Sweep", &schema)
}
pub use spec::{LoadedSweep, Parameter, SampleMode, SweepSpec, SweepValue, load_sweep, load_sweep_with_base};

use std::collections::BTreeMap;
use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::experiments::Stop;
use crate::policy::Policy;
use crate::scenario::{LoadedScenario, Scenario, validate};

/// One run of a sweep: its number and the value of each parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPlan {
    pub run: usize,
    pub values: Vec<(String, SweepValue)>,
}

/// Every run of `spec`, in run order.
pub fn plan(spec: &SweepSpec) -> Vec<RunPlan> {
    match spec.mode {
        SampleMode::Grid => {
            let mut runs: Vec<Vec<(String, SweepValue)>> = vec![Vec::new()];
            for p in &spec.parameters {
                let values = p.grid_values();
                runs = runs.into_iter().flat_map(|r| values.iter().map(move |v| [r.clone(), vec![(p.path.clone(), v.clone())]].concat())).collect();
            }
            runs.into_iter().enumerate().map(|(run, values)| RunPlan { run, values }).collect()
        }
        SampleMode::Random { samples, seed } => (0..samples as usize)
            .map(|run| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (run as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                let values = spec.parameters.iter().map(|p| (p.path.clone(), p.sample(&mut rng))).collect();
                RunPlan { run, values }
            })
            .collect(),
    }
}

/// The runs of shard `index` of `count` (run number modulo `count`).
pub fn shard(plan: Vec<RunPlan>, index: usize, count: usize) -> Vec<RunPlan> {
    plan.into_iter().filter(|r| r.run % count.max(1) == index).collect()
}

/// `base` with a run's values set; `Err` names the parameter that does not fit.
pub fn apply(base: &LoadedScenario, run: &RunPlan) -> Result<(LoadedScenario, Policy), String> {
    let mut value = serde_json::to_value(&base.scenario).map_err(|e| e.to_string())?;
    let mut policy = base.scenario.policy;
    for (path, v) in &run.values {
        if path == "policy" {
            policy = match v {
                SweepValue::Text(name) => Policy::from_name(name).ok_or_else(|| format!("policy: unknown {name:?}"))?,
                other => return Err(format!("policy: {other:?} is not a policy name")),
            };
            continue;
        }
        *field_at(&mut value, path)? = v.to_json();
    }
    let scenario: Scenario = serde_json::from_value(value).map_err(|e| format!("run {}: {e}", run.run))?;
    validate(&scenario).map_err(|p| format!("run {}: {}: {}", run.run, p.field, p.message))?;
    crate::scenario::validate_links(&scenario, base.hardware.radio.range_m).map_err(|p| format!("run {}: {}: {}", run.run, p.field, p.message))?;
    let mut loaded = base.clone();
    loaded.scenario = scenario;
    Ok((loaded, policy))
}

/// The field a parameter path names in the scenario's JSON form: keys joined by `.`, list
/// entries by `[k]` (`more_swarms[0].agents`, `obstacles[1].at.x`), as validation errors name them.
fn field_at<'a>(value: &'a mut serde_json::Value, path: &str) -> Result<&'a mut serde_json::Value, String> {
    let mut slot = value;
    for part in path.split('.') {
        let (key, mut indices) = part.split_once('[').map_or((part, ""), |(k, rest)| (k, rest));
        slot = slot.get_mut(key).ok_or_else(|| format!("{path}: the scenario has no field {key:?}"))?;
        while !indices.is_empty() {
            let (k, rest) = indices.split_once(']').ok_or_else(|| format!("{path}: unclosed [ in {part:?}"))?;
            let k: usize = k.parse().map_err(|_| format!("{path}: {k:?} is not a list index"))?;
            let len = slot.as_array().map(Vec::len);
            slot = slot.get_mut(k).ok_or_else(|| match len {
                Some(n) => format!("{path}: {key} has {n} entries, not {}", k + 1),
                None => format!("{path}: {key} is not a list"),
            })?;
            indices = rest.strip_prefix('[').unwrap_or(rest);
        }
    }
    Ok(slot)
}

/// One `results.csv` row: the run, one column per swept parameter, what it gave, and what it
/// was (the hash of the scenario it flew, the ecoswarm version).
#[derive(Debug, Clone, PartialEq)]
pub struct ResultRow {
    pub run: usize,
    /// Each swept parameter's value as the sweep wrote it, by path, in the sweep's order; a swept
    /// `policy` is the `policy` column.
    pub parameters: Vec<(String, String)>,
    pub policy: String,
    pub collisions: u64,
    pub near_misses: u64,
    pub danger_sensor_off_s: f64,
    pub sensor_mwh: f64,
    pub total_mwh: f64,
    pub reached_destination: bool,
    pub min_clearance_m: Option<f32>,
    /// FNV-1a 64 of the run's scenario and hardware profile as flown (its parameters applied).
    pub scenario_hash: String,
    pub ecoswarm_version: String,
}

/// `results.csv`'s columns after the parameters.
const FIGURE_COLUMNS: [&str; 10] = [
    "policy",
    "collisions",
    "near_misses",
    "danger_sensor_off_s",
    "sensor_mwh",
    "total_mwh",
    "reached_destination",
    "min_clearance_m",
    "scenario_hash",
    "ecoswarm_version",
];

impl ResultRow {
    fn header(&self) -> Vec<String> {
        std::iter::once("run".to_string()).chain(self.parameters.iter().map(|p| p.0.clone())).chain(FIGURE_COLUMNS.map(String::from)).collect()
    }

    fn record(&self) -> Vec<String> {
        let mut r = vec![self.run.to_string()];
        r.extend(self.parameters.iter().map(|p| p.1.clone()));
        r.extend([
            self.policy.clone(),
            self.collisions.to_string(),
            self.near_misses.to_string(),
            self.danger_sensor_off_s.to_string(),
            self.sensor_mwh.to_string(),
            self.total_mwh.to_string(),
            self.reached_destination.to_string(),
            self.min_clearance_m.map_or(String::new(), |m| m.to_string()),
            self.scenario_hash.clone(),
            self.ecoswarm_version.clone(),
        ]);
        r
    }

    /// A row of a `results.csv` whose `header` names the parameters between `run` and `policy`.
    fn parse(header: &csv::StringRecord, record: &csv::StringRecord) -> Result<Self, String> {
        let at = |name: &str| header.iter().position(|h| h == name).ok_or_else(|| format!("no {name} column"));
        let field = |name: &str| -> Result<&str, String> { record.get(at(name)?).ok_or_else(|| format!("a row has no {name}")) };
        fn num<T: std::str::FromStr>(name: &str, v: &str) -> Result<T, String> {
            v.parse().map_err(|_| format!("{name}: {v:?} is not a number"))
        }
        let policy_at = at("policy")?;
        if at("run")? != 0 || header.len() != policy_at + FIGURE_COLUMNS.len() {
            return Err(format!("columns {:?} are not run, the parameters, then {}", header.iter().collect::<Vec<_>>(), FIGURE_COLUMNS.join(", ")));
        }
        let parameters = (1..policy_at).map(|k| (header[k].to_string(), record.get(k).unwrap_or_default().to_string())).collect();
        let clearance = field("min_clearance_m")?;
        Ok(ResultRow {
            run: num("run", field("run")?)?,
            parameters,
            policy: field("policy")?.to_string(),
            collisions: num("collisions", field("collisions")?)?,
            near_misses: num("near_misses", field("near_misses")?)?,
            danger_sensor_off_s: num("danger_sensor_off_s", field("danger_sensor_off_s")?)?,
            sensor_mwh: num("sensor_mwh", field("sensor_mwh")?)?,
            total_mwh: num("total_mwh", field("total_mwh")?)?,
            reached_destination: field("reached_destination")? == "true",
            min_clearance_m: if clearance.is_empty() { None } else { Some(num("min_clearance_m", clearance)?) },
            scenario_hash: field("scenario_hash")?.to_string(),
            ecoswarm_version: field("ecoswarm_version")?.to_string(),
        })
    }
}

/// FNV-1a 64 of `bytes`, as 16 hex digits.
pub(crate) fn fingerprint(bytes: &[u8]) -> String {
    format!("{:016x}", bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)))
}

/// Flies one planned run; `Ok(None)` if `stop` ended it first. With `keep`, the run's own
/// output files go to `keep/<run>/`.
pub fn run_one(base: &LoadedScenario, run: &RunPlan, stop: Stop, keep: Option<&Path>) -> Result<Option<ResultRow>, String> {
    let (loaded, policy) = apply(base, run)?;
    if stop.requested() {
        return Ok(None);
    }
    let mut sim = crate::sim::Simulation::new(&loaded, Some(policy), None);
    if sim.run_until(|_| stop.requested()) == crate::sim::RunEnd::Interrupted {
        return Ok(None);
    }
    let s = sim.summary();
    if let Some(dir) = keep {
        let dir = dir.join(run.run.to_string());
        let outputs = sim.outputs().map_err(|e| e.to_string())?;
        crate::telemetry::write_outputs(&dir, &outputs).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let flown = serde_json::to_string(&(&loaded.scenario, &loaded.hardware)).map_err(|e| e.to_string())?;
    Ok(Some(ResultRow {
        run: run.run,
        parameters: run.values.iter().filter(|(p, _)| p != "policy").map(|(p, v)| (p.clone(), v.to_string())).collect(),
        policy: policy.name().into(),
        collisions: s.collisions,
        near_misses: s.near_misses,
        danger_sensor_off_s: s.danger_sensor_off_s,
        sensor_mwh: s.energy_mwh.sensor,
        total_mwh: s.energy_mwh.total,
        reached_destination: s.reached_destination,
        min_clearance_m: s.min_clearance_m,
        scenario_hash: fingerprint(flown.as_bytes()),
        ecoswarm_version: env!("CARGO_PKG_VERSION").to_string(),
    }))
}

/// The rows of a `results.csv`, by run (empty if there is none yet).
pub fn read_results(path: &Path) -> Result<BTreeMap<usize, ResultRow>, String> {
    if !path.exists() {
        return Ok(BTreeMap::new());
    }
    let mut rows = BTreeMap::new();
    let mut reader = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let header = reader.headers().map_err(|e| format!("{}: {e}", path.display()))?.clone();
    for (k, record) in reader.records().enumerate() {
        let record = record.map_err(|e| format!("{}: {e}", path.display()))?;
        let row = ResultRow::parse(&header, &record).map_err(|e| format!("{}: row {}: {e}", path.display(), k + 1))?;
        rows.insert(row.run, row);
    }
    Ok(rows)
}

/// Writes `rows` (in run order) to `dir/results.csv` atomically (a header alone when there are
/// none: the parameters' columns come from the rows).
pub fn write_results(dir: &Path, rows: &BTreeMap<usize, ResultRow>) -> Result<(), String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| e.to_string();
    match rows.values().next() {
        Some(first) => w.write_record(first.header()).map_err(io)?,
        None => w.write_record(std::iter::once("run").chain(FIGURE_COLUMNS)).map_err(io)?,
    }
    for row in rows.values() {
        w.write_record(row.record()).map_err(io)?;
    }
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    crate::telemetry::write_files(dir, &[("results.csv", &bytes)]).map_err(|e| format!("{}: {e}", dir.display()))
}

/// How far a sweep got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepProgress {
    /// Runs flown this time.
    pub flown: usize,
    /// Runs found done in `results.csv` and skipped.
    pub already_done: usize,
    /// Runs not done because a stop was asked for (0 when the sweep finished).
    pub not_done: usize,
}

/// Runs every planned run not yet in `dir/results.csv` on `jobs` threads (with `keep_runs`,
/// each run's own output files in `dir/runs/<run>/`), adding each row as
/// it finishes (the file is rewritten atomically, in run order, after every run). The folder's
/// `sweep.json` (`manifest`) is written first, or checked on a resume. Calls
/// `progress(done, todo)`. A `stop` ends it between ticks: the runs under way are dropped and
/// the folder stays resumable.
pub fn run_sweep(
    base: &LoadedScenario,
    manifest: &SweepManifest,
    runs: &[RunPlan],
    dir: &Path,
    jobs: usize,
    keep_runs: bool,
    stop: Stop,
    mut progress: impl FnMut(usize, usize),
) -> Result<SweepProgress, String> {
    manifest.claim(dir)?;
    let keep = keep_runs.then(|| dir.join("runs"));
    let mut rows = read_results(&dir.join("results.csv"))?;
    let todo: Vec<&RunPlan> = runs.iter().filter(|r| !rows.contains_key(&r.run)).collect();
    for r in &todo {
        apply(base, r)?;
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel::<Result<Option<ResultRow>, String>>();
    let mut first_error = None;
    let mut flown = 0;
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1).min(todo.len().max(1)) {
            let tx = tx.clone();
            let (todo, next, keep) = (&todo, &next, keep.as_deref());
            scope.spawn(move || {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(run) = todo.get(k) else { break };
                    if stop.requested() || tx.send(run_one(base, run, stop, keep)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for result in rx {
            match result {
                Ok(Some(row)) => {
                    rows.insert(row.run, row);
                    flown += 1;
                    if let Err(e) = write_results(dir, &rows) {
                        first_error.get_or_insert(e);
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
            progress(flown, todo.len());
        }
    });
    if rows.is_empty() {
        write_results(dir, &rows)?;
    }
    first_error.map_or(Ok(SweepProgress { flown, already_done: runs.len() - todo.len(), not_done: todo.len() - flown }), Err)
}

/// A random draw in `[lo, hi)`.
pub(crate) fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    if hi > lo { rng.random_range(lo..hi) } else { lo }
}
