//! The neighbour pairs of this tick's poses, found once after Move for the separation metrics
//! and the next tick's separation keeping.

use bevy_ecs::prelude::*;

use super::{METRIC_RADIUS_M, ObstacleContact, SafetyLedger};
use crate::agent::{AgentId, Pose, SwarmParams};
use crate::spatial::{NeighbourPairs, SEPARATION_CELL_M, SMALL_SWARM, for_each_near_pair};
use crate::time::SimClock;

/// Squared distance below which a pair can change the separation metric, m²: the run's closest
/// so far, within 50 m in small swarms and the grid's cell in larger ones.
pub(super) fn metric_reach_m2(ledger: &SafetyLedger, agents: usize) -> f32 {
    let radius = if agents <= SMALL_SWARM { METRIC_RADIUS_M } else { SEPARATION_CELL_M };
    ledger.min_separation_m.map_or(radius * radius, |m| (m * m).min(radius * radius))
}

/// Lists every pair of agents that the separation metric, a contact (two body radii) or
/// separation keeping (`min_separation`, when the grid's cell reaches it) can need, through the
/// uniform grid (every pair in small swarms).
pub(crate) fn find_neighbour_pairs(
    clock: Res<SimClock>,
    swarm: Res<SwarmParams>,
    ledger: Res<SafetyLedger>,
    agents: Query<(&AgentId, &Pose), With<ObstacleContact>>,
    mut near: ResMut<NeighbourPairs>,
) {
    let agents_xy: Vec<(u32, glam::Vec2)> = agents.iter().map(|(id, pose)| (id.0, pose.position)).collect();
    let small = agents_xy.len() <= SMALL_SWARM;
    let touch = swarm.body_radius;
    let push_m2 = if swarm.min_separation <= SEPARATION_CELL_M || small { swarm.min_separation * swarm.min_separation } else { 0.0 };
    let reach_m2 = metric_reach_m2(&ledger, agents_xy.len()).max(4.0 * touch * touch).max(push_m2);
    let near = &mut *near;
    near.pairs.clear();
    for_each_near_pair(&agents_xy, SEPARATION_CELL_M, |a, b, delta| {
        if delta.length_squared() <= reach_m2 {
            near.pairs.push((a, b, delta));
        }
    });
    near.complete_m2 = if small { reach_m2 } else { reach_m2.min(SEPARATION_CELL_M * SEPARATION_CELL_M) };
    near.ids = agents_xy.iter().map(|p| p.0 as usize).max().unwrap_or(0) + 1;
    near.agents = agents_xy.len();
    near.for_tick = Some(clock.tick);
}
