//! Experiments built from whole runs: the paper's Figure 8 cases and Figure 9, the swarm-depth
//! sweep, the stress test of random fields, the crossing suite, and the crowded bench world. Not imported by
//! any simulation stage.

mod crossing;
mod crowd;
mod depth;
mod endurance;
mod fig9;
mod reproduce;
mod stress;

pub use crossing::{Approach, CrossingRow, fly_suite, load_case, suite};
pub use crowd::{crowd_paper_world, split_into_swarms};
pub use depth::{DepthReport, DepthRow, depth_sweep};
pub use endurance::{DEFAULT_LEADERSHIPS, EnduranceReport, EnduranceRow, RotationModel, Saving, endurance, leadership_name};
pub use fig9::{Fig9Row, SPEED_FACTORS, figure9};
pub use reproduce::{CaseResult, PaperCase, Reproduction, paper_cases, reproduce, reproduce_csv, run_case};
pub use stress::{FieldInfo, POLICIES, PolicyTotals, StressReport, StressRow, random_field, stress};

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::policy::Policy;
use crate::scenario::{Assets, LoadedScenario, ScenarioError, load, load_bundled};
use crate::sim::{RunEnd, Simulation};
use crate::telemetry::Summary;

/// Loads the paper's `<file>` (`static.ron`, …) from `scenarios_dir`, or the bundled
/// `scenarios/paper/<file>` when `None`.
pub fn load_paper(scenarios_dir: Option<&Path>, file: &str, assets: &Assets) -> Result<LoadedScenario, ScenarioError> {
    match scenarios_dir {
        Some(dir) => load(&dir.join(file), assets),
        None => load_bundled(&format!("scenarios/paper/{file}"), assets),
    }
}

/// A request to stop an experiment, asked between runs and between ticks (the CLI raises it on
/// Ctrl-C). What finished is kept; the run under way is dropped.
#[derive(Debug, Clone, Copy, Default)]
pub struct Stop(Option<&'static AtomicBool>);

impl Stop {
    /// Nobody stops it.
    pub fn never() -> Self {
        Stop(None)
    }

    /// Stops once `flag` is set.
    pub fn on(flag: &'static AtomicBool) -> Self {
        Stop(Some(flag))
    }

    /// Whether a stop was asked for.
    pub fn requested(&self) -> bool {
        self.0.is_some_and(|f| f.load(Ordering::Relaxed))
    }
}

/// Runs a loaded scenario to the end under `policy` and summarises it.
pub fn run_to_end(loaded: &LoadedScenario, policy: Policy) -> Summary {
    run_unless_stopped(loaded, policy, Stop::never()).expect("a run nobody stops ends")
}

/// As `run_to_end`, or `None` if `stop` was asked for before the run ended.
pub fn run_unless_stopped(loaded: &LoadedScenario, policy: Policy, stop: Stop) -> Option<Summary> {
    if stop.requested() {
        return None;
    }
    let mut sim = Simulation::new(loaded, Some(policy), None);
    match sim.run_until(|_| stop.requested()) {
        RunEnd::Interrupted => None,
        _ => Some(sim.summary()),
    }
}
