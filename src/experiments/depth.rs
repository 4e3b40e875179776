//! The swarm-depth experiment: the same mission flown by trees of depth 1, 2, …, with a latency
//! on every hop; sensor energy saved against always-on sensing, collisions, and the end-to-end
//! latency of the coordinates at the deepest level.

use serde::Serialize;

use super::{Stop, run_unless_stopped};
use crate::policy::Policy;
use crate::scenario::{FormationSpec, LoadedScenario};

/// One depth's figures.
#[derive(Debug, Clone, Serialize)]
pub struct DepthRow {
    pub depth: u32,
    pub followers: u32,
    pub adaptive_sensor_mwh: f64,
    pub always_on_sensor_mwh: f64,
    /// `1 − adaptive / always-on`, %.
    pub sensor_energy_saved_pct: f64,
    pub adaptive_collisions: u64,
    pub always_on_collisions: u64,
    /// The part of the collisions between two agents (the rest are with obstacles).
    pub adaptive_agent_collisions: u64,
    pub always_on_agent_collisions: u64,
    /// The radio range flown, m: the base's, or the tree's longest link (rounded up to 10 m)
    /// where the base's would leave a follower out of reach of the agent it follows.
    pub radio_range_m: f32,
    /// Followers whose sensor was ever on (adaptive).
    pub followers_sensing: usize,
    /// Age of the root leader's scan when the deepest level translated it, s (adaptive).
    pub deepest_latency_mean_s: f64,
    pub deepest_latency_max_s: f64,
}

/// The experiment's rows, and whether every depth asked for was flown.
#[derive(Debug, Clone, Serialize)]
pub struct DepthReport {
    /// False if it was stopped: `rows` holds the depths that finished, `not_done` the rest.
    pub complete: bool,
    pub not_done: Vec<u32>,
    pub rows: Vec<DepthRow>,
}

/// `base` flown as a tree of `branching` and each depth 1 to `max_depth` (the base's heading must
/// be 0°, east). The arena is widened west (everything in it moved east) when needed so that the
/// tree's last row starts at least 10 m inside it, and the radio's range raised to the tree's
/// longest link when that is beyond it (reported per row); the mission is otherwise the base's.
/// A `stop` ends it between ticks; the depth under way is dropped.
pub fn depth_sweep(base: &LoadedScenario, branching: u32, max_depth: u32, stop: Stop, mut progress: impl FnMut(u32)) -> DepthReport {
    let spacing = match base.scenario.swarm.formation {
        FormationSpec::Tree { spacing_m, .. } => spacing_m,
        _ => 6.0,
    };
    let mut rows = Vec::new();
    for depth in 1..=max_depth {
        let row = {
            progress(depth);
            let followers: u32 = (1..=depth).map(|d| branching.pow(d)).sum();
            let mut loaded = base.clone();
            let swarm = &mut loaded.scenario.swarm;
            swarm.formation = FormationSpec::Tree { branching, spacing_m: spacing };
            swarm.agents = followers + 1;
            let rearmost = crate::formation::slot_positions(&swarm.formation, followers as usize).iter().map(|p| p.x).fold(0.0, f32::min);
            // Room for the last row: the world widens west, so the leader meets the obstacles
            // where the base's leader does (moving only the swarm would start it on them).
            let room = (10.0 - rearmost - swarm.start.x).max(0.0);
            loaded.scenario.widen_west(room);
            // A quadtree's longest link (a root's rear children) doubles with each level.
            let longest =
                crate::formation::slots(&loaded.scenario.swarm.formation, followers as usize).iter().map(|s| s.offset.length()).fold(0.0, f32::max);
            let base_range = loaded.scenario.radio.range_m.unwrap_or(base.hardware.radio.range_m);
            if longest > base_range {
                loaded.scenario.radio.range_m = Some((longest / 10.0).ceil() * 10.0);
            }
            let radio_range_m = loaded.scenario.radio.range_m.unwrap_or(base_range);
            loaded.scenario.name = format!("{}-depth{depth}", base.scenario.name);
            let Some(adaptive) = run_unless_stopped(&loaded, Policy::Adaptive, stop) else { break };
            let Some(always_on) = run_unless_stopped(&loaded, Policy::AlwaysOn, stop) else { break };
            let deepest = adaptive.latency_by_depth.last();
            DepthRow {
                depth,
                followers,
                adaptive_sensor_mwh: adaptive.energy_mwh.sensor,
                always_on_sensor_mwh: always_on.energy_mwh.sensor,
                sensor_energy_saved_pct: 100.0 * (1.0 - adaptive.energy_mwh.sensor / always_on.energy_mwh.sensor),
                adaptive_collisions: adaptive.collisions,
                always_on_collisions: always_on.collisions,
                adaptive_agent_collisions: adaptive.agent_collisions,
                always_on_agent_collisions: always_on.agent_collisions,
                radio_range_m,
                followers_sensing: adaptive.agents.iter().filter(|a| a.role == "follower" && a.sensor_on_s > 0.0).count(),
                deepest_latency_mean_s: deepest.map_or(0.0, |l| l.mean_s),
                deepest_latency_max_s: deepest.map_or(0.0, |l| l.max_s),
            }
        };
        rows.push(row);
    }
    let not_done: Vec<u32> = (rows.len() as u32 + 1..=max_depth).collect();
    DepthReport { complete: not_done.is_empty(), not_done, rows }
}
