//! Collision avoidance (Algorithm 7) on each agent's obstacle map, after guidance toward the
//! slot (followers) or the destination (leader and self-leaders).

mod alg7;
pub mod neighbours;
pub mod orca;
pub(crate) mod systems;
pub mod walls;

pub use alg7::{AvoidParams, Decision, GapDecision, ObstacleView, Plan, Side, gap_decision, plan_heading};
pub use systems::{AvoidSettings, AvoidanceChanged, AvoidancePlugin, AvoidanceState, SeparationPush, Steering};
