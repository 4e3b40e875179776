//! What a follower knows when its sensing policy decides.

use glam::Vec2;

use crate::frames::{ObstacleMap, ObstacleMotion};
use crate::geometry::point_hull_distance;
use crate::mode::Mode;

/// One follower at one tick, as it knows itself: nothing here is ground truth. World frame, m,
/// m/s, s. Built by `apply_sensing_policy` (Adapt) from the follower's components, after this
/// tick's broadcast, translation and cross-check.
pub struct FollowerView<'a> {
    pub agent: u32,
    /// Time of this tick, s.
    pub t_s: f64,
    /// Its mode since last tick (`LowConscious`, `HighConscious`, or `SelfLeader` if its link
    /// just came back).
    pub mode: Mode,
    pub sensor_on: bool,
    /// Its position, heading (rad) and velocity.
    pub position: Vec2,
    pub heading: f32,
    pub velocity: Vec2,
    /// Its slot as last translated from the leader's pose (the paper's `ref.coords`).
    pub slot: Vec2,
    /// Its obstacle map: the leader's detections translated into its frame, and its own.
    pub map: &'a ObstacleMap,
    /// Obstacles it follows from the leader's reports, with their estimated motion.
    pub motion: &'a ObstacleMotion,
    /// Detections in the leader's latest broadcast.
    pub translated_count: u32,
    /// The leader's latest broadcast reports a moving obstacle.
    pub any_reported_moving: bool,
    /// The paper's threat test (Algorithm 6, lines 3–5), asked only while `Dynamic` is set: a
    /// reported moving obstacle whose closest approach comes within `safe_distance_m` at a
    /// distance to impact within the sensor's range.
    pub threatened: bool,
    /// The cross-check found its translation wrong within the last `release_s`.
    pub mismatched: bool,
    /// Its path ahead crosses space no leader has seen free (`mode.sense_unseen_path`).
    pub unseen_ahead: bool,
    /// A moving obstacle it follows is within sensor range (asked only while `Dynamic` is set).
    pub moving_in_range: bool,
    /// Its sensor's range, m, and the swarm's safe distance, m.
    pub sensor_range_m: f32,
    pub safe_distance_m: f32,
    /// Quiet time before the paper's rule turns a sensor off, s.
    pub release_s: f64,
    pub(crate) busy: &'a (dyn Fn() -> bool + Sync),
    pub(crate) battery: &'a (dyn Fn() -> f64 + Sync),
    pub(crate) heard: &'a (dyn Fn() -> Option<f64> + Sync),
}

impl FollowerView<'_> {
    /// Whether its own sensor (if on) or the leader's reports still show something moving, or
    /// new, to watch. Worked out when asked.
    pub fn sensor_busy(&self) -> bool {
        (self.busy)()
    }

    /// Its battery left, per cent of capacity. Worked out when asked.
    pub fn battery_pct(&self) -> f64 {
        (self.battery)()
    }

    /// Since it last heard its leader, s (`None`: never). Worked out when asked.
    pub fn heard_age_s(&self) -> Option<f64> {
        (self.heard)().map(|heard_s| self.t_s - heard_s)
    }

    /// Distance from it to the nearest obstacle on its map, m (0 inside one; `None`: none
    /// mapped).
    pub fn nearest_obstacle_m(&self) -> Option<f32> {
        self.map.obstacles.iter().map(|o| point_hull_distance(self.position, &o.hull)).min_by(f32::total_cmp)
    }
}

/// What the paper's rule keeps for a follower between ticks. Read and written by its policy.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Memory {
    /// `Dynamic`: the leader's cross-check declared the environment dynamic (Set-Dynamic). The
    /// paper's rule clears it once nothing moving is near.
    pub dynamic: bool,
    /// Since when a high-conscious follower has had nothing to watch, s.
    pub quiet_since_s: Option<f64>,
}
