//! Formation shapes: which agent each follower follows and where its slot sits in that
//! agent's frame.
//!
//! A frame has x forward along the heading and y to the left. Agent ids follow the paper: the
//! leader is 1, followers 2, 3, … in slot order.

use bevy_ecs::prelude::*;
use glam::Vec2;

mod slots;
pub use slots::{FormationSpec, Slot, slot_positions, slots, tree_depth};

/// A follower's place in the formation. Written by `spawn`; read by translation and guidance.
#[derive(Component, Debug, Clone, Copy)]
pub struct FormationSlot {
    /// The agent this follower follows (the leader, or a sub-leader in a tree).
    pub leader: Entity,
    /// Offset of the slot in the followed agent's frame (x forward, y left), m.
    pub offset: Vec2,
    /// Hops from the root leader: 1 for its own followers.
    pub depth: u32,
}

/// On an agent that others follow: it broadcasts every tick. Written by `spawn`.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct Broadcaster;

/// The last lookup and what it gave. Followers are spawned in slot order, so the followers of
/// one agent come one after another in a query: a lookup keyed by their parent (or by the
/// broadcast they heard from it) serves the whole run of siblings.
#[derive(Debug, Clone, Copy)]
pub struct SiblingRun<K, V>(Option<(K, V)>);

impl<K, V> Default for SiblingRun<K, V> {
    fn default() -> Self {
        Self(None)
    }
}

impl<K: PartialEq + Copy, V: Copy> SiblingRun<K, V> {
    /// What `look_up` gives for `key`: worked out again only when the key changes.
    pub fn get(&mut self, key: K, look_up: impl FnOnce() -> V) -> V {
        match self.0 {
            Some((k, v)) if k == key => v,
            _ => {
                let v = look_up();
                self.0 = Some((key, v));
                v
            }
        }
    }
}

/// Slot keeping: the followed agent's velocity fed forward plus a proportional pull to the slot,
/// limited to `max_speed` (m/s). `reference` is the slot in world frame.
pub fn keeping_velocity(position: Vec2, reference: Vec2, leader_velocity: Vec2, gain_per_s: f32, max_speed: f32) -> Vec2 {
    (leader_velocity + (reference - position) * gain_per_s).clamp_length_max(max_speed)
}

/// Straight to `destination` at `cruise_speed`, stopping within `arrival_radius` (m).
pub fn homing_velocity(position: Vec2, destination: Vec2, cruise_speed: f32, arrival_radius: f32) -> Vec2 {
    let to = destination - position;
    if to.length() <= arrival_radius { Vec2::ZERO } else { to.normalize() * cruise_speed }
}
