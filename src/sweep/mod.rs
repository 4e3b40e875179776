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
pub use spec::{LoadedSweep, Parameter, SampleMode, SweepSpec, SweepValue, load_sweep, load_sweep_with_base};

use std::collections::BTreeMap;
use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::experiments::{Stop, run_unless_stopped};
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

/// One `results.csv` row.
#[derive(Debug, Clone, Serialize, serde::Deserialize, PartialEq)]
pub struct ResultRow {
    pub run: usize,
    /// `path=value` of each parameter, `;`-separated.
    pub parameters: String,
    pub policy: String,
    pub collisions: u64,
    pub near_misses: u64,
    pub danger_sensor_off_s: f64,
    pub sensor_mwh: f64,
    pub total_mwh: f64,
    pub reached_destination: bool,
    pub min_clearance_m: Option<f32>,
}

/// Flies one planned run; `Ok(None)` if `stop` ended it first.
pub fn run_one(base: &LoadedScenario, run: &RunPlan, stop: Stop) -> Result<Option<ResultRow>, String> {
    let (loaded, policy) = apply(base, run)?;
    let Some(s) = run_unless_stopped(&loaded, policy, stop) else { return Ok(None) };
    Ok(Some(ResultRow {
        run: run.run,
        parameters: run.values.iter().map(|(p, v)| format!("{p}={v}")).collect::<Vec<_>>().join(";"),
        policy: policy.name().into(),
        collisions: s.collisions,
        near_misses: s.near_misses,
        danger_sensor_off_s: s.danger_sensor_off_s,
        sensor_mwh: s.energy_mwh.sensor,
        total_mwh: s.energy_mwh.total,
        reached_destination: s.reached_destination,
        min_clearance_m: s.min_clearance_m,
    }))
}

/// The rows of a `results.csv`, by run (empty if there is none yet).
pub fn read_results(path: &Path) -> Result<BTreeMap<usize, ResultRow>, String> {
    if !path.exists() {
        return Ok(BTreeMap::new());
    }
    let mut rows = BTreeMap::new();
    let mut reader = csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    for row in reader.deserialize::<ResultRow>() {
        let row = row.map_err(|e| format!("{}: {e}", path.display()))?;
        rows.insert(row.run, row);
    }
    Ok(rows)
}

/// Writes `rows` (in run order) to `dir/results.csv` atomically.
pub fn write_results(dir: &Path, rows: &BTreeMap<usize, ResultRow>) -> Result<(), String> {
    let bytes = crate::telemetry::csv_bytes(rows.values()).map_err(|e| e.to_string())?;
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

/// Runs every planned run not yet in `dir/results.csv` on `jobs` threads, adding each row as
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
    stop: Stop,
    mut progress: impl FnMut(usize, usize),
) -> Result<SweepProgress, String> {
    manifest.claim(dir)?;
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
            let (todo, next) = (&todo, &next);
            scope.spawn(move || {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(run) = todo.get(k) else { break };
                    if stop.requested() || tx.send(run_one(base, run, stop)).is_err() {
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
