//! Formation shapes: where each follower's slot sits in its leader's frame.
//!
//! The leader's frame has x forward along its heading and y to its left. Agent ids follow the
//! paper: the leader is 1, followers 2, 3, … in slot order.

use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::scenario::FormationSpec;

/// A follower's place in the formation. Written by `spawn`; read by translation and guidance.
#[derive(Component, Debug, Clone, Copy)]
pub struct FormationSlot {
    /// The agent this follower follows.
    pub leader: Entity,
    /// Offset of the slot in the leader's frame (x forward, y left), m.
    pub offset: Vec2,
}

/// Slot offsets of `followers` followers in the leader's frame, in agent-id order (2, 3, …).
pub fn slot_offsets(formation: &FormationSpec, followers: usize) -> Vec<Vec2> {
    (0..followers)
        .map(|k| {
            let rank = (k / 2 + 1) as f32;
            let side = if k % 2 == 0 { 1.0 } else { -1.0 };
            match formation {
                FormationSpec::V { back_m, lateral_m } => Vec2::new(-rank * back_m, side * rank * lateral_m),
                FormationSpec::Line { spacing_m } => Vec2::new(0.0, side * rank * spacing_m),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn v_puts_agent_2_left_and_agent_3_right() {
        let s = slot_offsets(&FormationSpec::V { back_m: 20.0, lateral_m: 15.0 }, 4);
        assert_eq!(s, vec![Vec2::new(-20.0, 15.0), Vec2::new(-20.0, -15.0), Vec2::new(-40.0, 30.0), Vec2::new(-40.0, -30.0)]);
    }

    #[test]
    fn line_alternates_sides() {
        let s = slot_offsets(&FormationSpec::Line { spacing_m: 5.0 }, 3);
        assert_eq!(s, vec![Vec2::new(0.0, 5.0), Vec2::new(0.0, -5.0), Vec2::new(0.0, 10.0)]);
    }
}

/// Slot keeping: the leader's velocity fed forward plus a proportional pull to the slot,
/// limited to `max_speed` (m/s). `reference` is the slot in world frame.
pub fn keeping_velocity(position: Vec2, reference: Vec2, leader_velocity: Vec2, gain_per_s: f32, max_speed: f32) -> Vec2 {
    (leader_velocity + (reference - position) * gain_per_s).clamp_length_max(max_speed)
}

/// Straight to `destination` at `cruise_speed`, stopping within `arrival_radius` (m).
pub fn homing_velocity(position: Vec2, destination: Vec2, cruise_speed: f32, arrival_radius: f32) -> Vec2 {
    let to = destination - position;
    if to.length() <= arrival_radius { Vec2::ZERO } else { to.normalize() * cruise_speed }
}
