//! The neighbour pairs of this tick's poses, found once after Move for the separation metrics
//! and the next tick's separation keeping.

use bevy_ecs::prelude::*;

use super::{METRIC_RADIUS_M, SafetyLedger, SafetyRecord};
use crate::agent::{AgentId, Pose, SwarmParams};
use crate::spatial::{NeighbourPairs, SEPARATION_CELL_M, SMALL_SWARM};
use crate::time::SimClock;

/// The smallest grid cell, m: below it the cells outnumber the agents of any real formation.
const MIN_CELL_M: f32 = 1.0;

/// Squared distance below which a pair can change the separation metric, m²: the run's closest
/// so far, within 50 m in small swarms and the grid's cell in larger ones.
pub(super) fn metric_reach_m2(ledger: &SafetyLedger, agents: usize) -> f32 {
    let radius = if agents <= SMALL_SWARM { METRIC_RADIUS_M } else { SEPARATION_CELL_M };
    ledger.min_separation_m.map_or(radius * radius, |m| (m * m).min(radius * radius))
}

/// Lists every pair of agents that the separation metric, a contact (two body radii),
/// separation keeping (`min_separation`) or agent–agent avoidance (`agent_reach_m`, when beacons
/// are on) can need, through the uniform grid (every pair in small swarms; in larger ones up to
/// the grid's cell), into the lists `NeighbourPairs` keeps.
pub(crate) fn find_neighbour_pairs(
    clock: Res<SimClock>,
    swarm: Res<SwarmParams>,
    ledger: Res<SafetyLedger>,
    beacons: Res<crate::comms::Beacons>,
    agents: Query<(&AgentId, &Pose), With<SafetyRecord>>,
    mut near: ResMut<NeighbourPairs>,
) {
    let mut agents_xy: Vec<(u32, glam::Vec2)> = Vec::with_capacity(agents.iter().len());
    agents_xy.extend(crate::parallel::runs(&agents).flat_map(|(ids, poses)| ids.iter().zip(poses).map(|(id, pose)| (id.0, pose.position))));
    let small = agents_xy.len() <= SMALL_SWARM;
    let touch = swarm.body_radius;
    let push_m2 = if swarm.min_separation <= SEPARATION_CELL_M || small { swarm.min_separation * swarm.min_separation } else { 0.0 };
    let avoid = crate::avoidance::neighbours::agent_reach_m(&swarm);
    // The metric, contacts and separation keeping need the close pairs; avoidance the pairs
    // within its reach.
    let close_m2 = metric_reach_m2(&ledger, agents_xy.len()).max(4.0 * touch * touch).max(push_m2);
    let avoid_m2 = if beacons.period_ticks > 0 && (avoid <= SEPARATION_CELL_M || small) { avoid * avoid } else { f32::NEG_INFINITY };
    let near = &mut *near;
    // A crowd denser than the cell needs walks only the cells its reach needs: the grid finds
    // every pair closer than its cell.
    let cell_m = close_m2.max(avoid_m2).sqrt().clamp(MIN_CELL_M, SEPARATION_CELL_M);
    let ids = agents_xy.iter().map(|p| p.0 as usize).max().unwrap_or(0) + 1;
    near.find(&agents_xy, ids, cell_m, (close_m2, avoid_m2));
    near.complete_m2 = if small { close_m2 } else { close_m2.min(cell_m * cell_m) };
    near.for_tick = Some(clock.tick);
}
