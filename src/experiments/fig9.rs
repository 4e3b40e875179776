//! Figure 9: the swarm's sensor energy against the average time its high-conscious agents
//! stay high-conscious. The paper's model is `E = 1000 mWh + A · P_sensor · t̄_high` for `A`
//! agents high-conscious `t̄_high` on average; the points come from runs of the dynamic
//! scenarios with their moving obstacles sped up or slowed down.

use std::path::Path;

use serde::Serialize;

use super::{Stop, load_paper, run_unless_stopped};
use crate::policy::Policy;
use crate::scenario::{Assets, ScenarioError};

/// One row of `fig9.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct Fig9Row {
    /// `model` (the paper's line), `paper` (its three dynamic cases) or `run` (ours).
    pub kind: &'static str,
    /// Agents high-conscious.
    pub agents_high: u32,
    /// Their average high-conscious time, s.
    pub avg_high_s: f64,
    /// Sensor energy of the swarm, mWh.
    pub sensor_mwh: f64,
    /// Which run: scenario and obstacle-speed factor.
    pub label: String,
}

/// Obstacle speed factors the runs sweep.
pub const SPEED_FACTORS: [f64; 5] = [0.75, 0.9, 1.0, 1.2, 1.5];

/// Model lines (A = 1, 2, 3, 5 and every other A that occurs), the paper's points, and one run per
/// scenario and factor, from
/// `scenarios_dir` (bundled when `None`); `Ok(None)` if `stop` ended it.
pub fn figure9(
    scenarios_dir: Option<&Path>,
    assets: &Assets,
    stop: Stop,
    mut progress: impl FnMut(&Fig9Row),
) -> Result<Option<Vec<Fig9Row>>, ScenarioError> {
    let mut rows = Vec::new();
    for (a, t, e, label) in [(1, 37.0, 1083.0, "S1"), (2, 52.5, 1234.0, "S2"), (4, 56.75, 1506.0, "S3")] {
        rows.push(Fig9Row { kind: "paper", agents_high: a, avg_high_s: t, sensor_mwh: e, label: label.into() });
    }
    for file in ["dynamic_s1.ron", "dynamic_s2.ron", "dynamic_s3.ron"] {
        let base = load_paper(scenarios_dir, file, assets)?;
        for factor in SPEED_FACTORS {
            let mut loaded = base.clone();
            for o in &mut loaded.scenario.obstacles {
                for w in &mut o.path {
                    w.t_s /= factor;
                }
            }
            let Some(s) = run_unless_stopped(&loaded, Policy::Adaptive, stop) else { return Ok(None) };
            let high: Vec<f64> = s.agents.iter().filter(|a| a.role == "follower" && a.high_conscious_s > 0.0).map(|a| a.high_conscious_s).collect();
            let avg = if high.is_empty() { 0.0 } else { high.iter().sum::<f64>() / high.len() as f64 };
            let row = Fig9Row {
                kind: "run",
                agents_high: high.len() as u32,
                avg_high_s: avg,
                sensor_mwh: s.energy_mwh.sensor,
                label: format!("{}×{factor}", s.scenario),
            };
            progress(&row);
            rows.push(row);
        }
    }
    // A model line for A = 1, 2, 3, 5 and for every other A that a paper case or a run has.
    let mut lines: Vec<u32> = [1, 2, 3, 5].into_iter().chain(rows.iter().map(|r| r.agents_high)).filter(|&a| a > 0).collect();
    lines.sort_unstable();
    lines.dedup();
    let model = lines.into_iter().flat_map(|a| (0..=20).map(move |step| model_point(a, f64::from(step) * 5.0)));
    Ok(Some(model.chain(rows).collect()))
}

/// The paper's model: the leader's 1000 mWh and `a` followers' sensors (8 W) on for `t_s` each.
fn model_point(a: u32, t_s: f64) -> Fig9Row {
    Fig9Row { kind: "model", agents_high: a, avg_high_s: t_s, sensor_mwh: 1000.0 + f64::from(a) * 8.0 * t_s / 3.6, label: format!("A={a}") }
}
