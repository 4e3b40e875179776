//! Collision avoidance (Algorithm 7) on each agent's obstacle map, after guidance toward the
//! slot (followers) or the destination (leader and self-leaders).

mod alg7;
mod deferred;
pub mod neighbours;
pub mod orca;
pub(crate) mod systems;
pub mod walls;

pub use alg7::{AvoidParams, Decision, GapDecision, ObstacleView, Plan, Side, gap_decision, plan_heading};
pub use systems::{AvoidSettings, AvoidanceChanged, AvoidancePlugin, AvoidanceState, SeparationPush, Steering};

/// The airframe the avoidance unit tests fly: 1.5 m/s cruise, 2 m/s top, 1 rad/s turn,
/// safe_distance 10 m, body radius 0.5 m, and `min_separation_m` apart.
#[cfg(test)]
pub(crate) fn test_swarm(min_separation_m: f32) -> crate::agent::SwarmParams {
    crate::agent::SwarmParams {
        cruise_speed: 1.5,
        max_speed: 2.0,
        max_turn_rate: 1.0,
        safe_distance: 10.0,
        body_radius: 0.5,
        min_separation: min_separation_m,
        slot_gain: 0.3,
        arrival_radius: 3.0,
    }
}
