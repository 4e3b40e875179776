//! Experiments built from whole runs: the paper's Figure 8 cases and Figure 9, the swarm-depth
//! sweep, the stress test of random fields, and the crowded bench world. Not imported by
//! any simulation stage.

mod crowd;
mod depth;
mod fig9;
mod reproduce;
mod stress;

pub use crowd::{crowd_paper_world, split_into_swarms};
pub use depth::{DepthRow, depth_sweep};
pub use fig9::{Fig9Row, SPEED_FACTORS, figure9};
pub use reproduce::{CaseResult, PaperCase, paper_cases, reproduce, run_case};
pub use stress::{FieldInfo, POLICIES, PolicyTotals, StressReport, StressRow, random_field, stress};

use std::path::Path;

use crate::policy::Policy;
use crate::scenario::{LoadedScenario, ScenarioError, load};
use crate::sim::Simulation;
use crate::telemetry::Summary;

/// Loads `scenarios/paper/<file>` from `scenarios_dir`.
pub fn load_paper(scenarios_dir: &Path, file: &str, assets: &Path) -> Result<LoadedScenario, ScenarioError> {
    load(&scenarios_dir.join(file), assets)
}

/// Runs a loaded scenario to the end under `policy` and summarises it.
pub fn run_to_end(loaded: &LoadedScenario, policy: Policy) -> Summary {
    let mut sim = Simulation::new(loaded, Some(policy), None);
    sim.run();
    sim.summary()
}
