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

/// Model lines for A = 1, 2, 3, 5, the paper's points, and one run per scenario and factor, from
/// `scenarios_dir` (bundled when `None`); `Ok(None)` if `stop` ended it.
pub fn figure9(
    scenarios_dir: Option<&Path>,
    assets: &Assets,
    stop: Stop,
    mut progress: impl FnMut(&Fig9Row),
) -> Result<Option<Vec<Fig9Row>>, ScenarioError> {
    let mut rows = Vec::new();
    let sensor_w = 8.0;
    for a in [1u32, 2, 3, 5] {
        for step in 0..=20 {
            let t = f64::from(step) * 5.0;
            rows.push(Fig9Row {
                kind: "model",
                agents_high: a,
                avg_high_s: t,
                sensor_mwh: 1000.0 + f64::from(a) * sensor_w * t / 3.6,
                label: format!("A={a}"),
            });
        }
    }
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
    Ok(Some(rows))
}
