//! The six cases of the paper's Figure 8 (`shared/paper/figures.md`), run and set beside the
//! paper's numbers.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use super::{Stop, load_paper, run_unless_stopped};
use crate::policy::Policy;
use crate::scenario::{Assets, ScenarioError};

/// One case as the paper reports it.
#[derive(Debug, Clone, Copy)]
pub struct PaperCase {
    pub case: &'static str,
    pub file: &'static str,
    pub policy: Policy,
    /// Sensor energy of all nodes, mWh (Figure 8).
    pub paper_mwh: f64,
    /// Sensor-on seconds the paper states, by agent id.
    pub paper_on_s: &'static [(u32, f64)],
}

/// The six cases, in Figure 8's order.
pub fn paper_cases() -> Vec<PaperCase> {
    let static_file = "static.ron";
    vec![
        PaperCase {
            case: "always-on",
            file: static_file,
            policy: Policy::AlwaysOn,
            paper_mwh: 3000.0,
            paper_on_s: &[(1, 450.0), (2, 450.0), (3, 450.0)],
        },
        PaperCase { case: "leader-triggered", file: static_file, policy: Policy::LeaderTriggered, paper_mwh: 1595.0, paper_on_s: &[(1, 450.0)] },
        PaperCase {
            case: "adaptive-static",
            file: static_file,
            policy: Policy::Adaptive,
            paper_mwh: 1000.0,
            paper_on_s: &[(1, 450.0), (2, 0.0), (3, 0.0)],
        },
        PaperCase {
            case: "dynamic-s1",
            file: "dynamic_s1.ron",
            policy: Policy::Adaptive,
            paper_mwh: 1083.0,
            paper_on_s: &[(1, 450.0), (2, 0.0), (3, 37.0)],
        },
        PaperCase {
            case: "dynamic-s2",
            file: "dynamic_s2.ron",
            policy: Policy::Adaptive,
            paper_mwh: 1234.0,
            paper_on_s: &[(1, 450.0), (2, 68.0), (3, 37.0)],
        },
        PaperCase {
            case: "dynamic-s3",
            file: "dynamic_s3.ron",
            policy: Policy::Adaptive,
            paper_mwh: 1506.0,
            paper_on_s: &[(1, 450.0), (2, 68.0), (3, 37.0), (4, 65.0), (5, 57.0)],
        },
    ]
}

/// One case's result beside the paper's.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    pub case: &'static str,
    pub scenario: String,
    pub policy: &'static str,
    pub paper_mwh: f64,
    /// Sensor energy of all nodes, mWh.
    pub sensor_mwh: f64,
    /// (ours − paper) / paper × 100.
    pub difference_pct: f64,
    pub compute_mwh: f64,
    pub radio_mwh: f64,
    /// Sensor + compute + radio, mWh.
    pub total_mwh: f64,
    pub collisions: u64,
    pub reached_destination: bool,
    /// Seconds each agent's sensor was on, by agent id.
    pub sensor_on_s: BTreeMap<String, f64>,
    /// The seconds the paper states, by agent id.
    pub paper_sensor_on_s: BTreeMap<String, f64>,
}

/// Runs one case from `scenarios_dir` (bundled when `None`); `Ok(None)` if stopped.
pub fn run_case(case: &PaperCase, scenarios_dir: Option<&Path>, assets: &Assets, stop: Stop) -> Result<Option<CaseResult>, ScenarioError> {
    let loaded = load_paper(scenarios_dir, case.file, assets)?;
    let Some(s) = run_unless_stopped(&loaded, case.policy, stop) else { return Ok(None) };
    Ok(Some(CaseResult {
        case: case.case,
        scenario: s.scenario.clone(),
        policy: case.policy.name(),
        paper_mwh: case.paper_mwh,
        sensor_mwh: s.energy_mwh.sensor,
        difference_pct: (s.energy_mwh.sensor - case.paper_mwh) / case.paper_mwh * 100.0,
        compute_mwh: s.energy_mwh.compute,
        radio_mwh: s.energy_mwh.radio,
        total_mwh: s.energy_mwh.total,
        collisions: s.collisions,
        reached_destination: s.reached_destination,
        sensor_on_s: s.agents.iter().map(|a| (a.id.to_string(), a.sensor_on_s)).collect(),
        paper_sensor_on_s: case.paper_on_s.iter().map(|(id, t)| (id.to_string(), *t)).collect(),
    }))
}

/// The cases run, and those a stop left undone.
#[derive(Debug, Clone, Serialize)]
pub struct Reproduction {
    pub complete: bool,
    pub cases: Vec<CaseResult>,
    pub not_done: Vec<&'static str>,
}

/// Runs all six cases; `progress` is called after each. A `stop` ends it between ticks.
pub fn reproduce(
    scenarios_dir: Option<&Path>,
    assets: &Assets,
    stop: Stop,
    mut progress: impl FnMut(&CaseResult),
) -> Result<Reproduction, ScenarioError> {
    let mut cases = Vec::new();
    let mut not_done = Vec::new();
    for c in paper_cases() {
        match run_case(&c, scenarios_dir, assets, stop)? {
            Some(r) if not_done.is_empty() => {
                progress(&r);
                cases.push(r);
            }
            _ => not_done.push(c.case),
        }
    }
    Ok(Reproduction { complete: not_done.is_empty(), cases, not_done })
}

/// `reproduce.csv`: one row per case; sensor-on seconds for agents 1 to 5 (empty where the
/// case has no such agent or the paper states none).
pub fn reproduce_csv(cases: &[CaseResult]) -> std::io::Result<Vec<u8>> {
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
    w.into_inner().map_err(|e| std::io::Error::other(e.to_string()))
}
