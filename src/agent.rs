//! The few components every stage shares.

use bevy_ecs::prelude::*;
use glam::Vec2;

/// Agent number as the paper gives it: the leader is 1, followers 2, 3, … in slot order.
/// Written by `spawn`; the key of every per-agent random stream and of every output row.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct AgentId(pub u32);

pub use crate::scenario::SwarmRanges;

/// Leader (keeps its sensor on, broadcasts) or follower: not a component of its own, but what
/// the agent's `Mode` says ([`crate::mode::Mode::role`]), so the two cannot disagree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Leader,
    Follower,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Role::Leader => "leader",
            Role::Follower => "follower",
        }
    }
}

/// True pose: position (m, world) and heading (rad, counter-clockwise from +x).
/// Written only by `integrate_poses` (Move). An agent's own estimate of it is off by
/// `faults::Health`'s position error under a `GpsDrift` fault; the leader ranges the truth.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: Vec2,
    pub heading: f32,
}

/// Ground velocity, m/s, world frame. Written by `integrate_poses` (Move).
#[derive(Component, Debug, Clone, Copy, Default, PartialEq)]
pub struct Velocity(pub Vec2);

/// The device entities an agent carries, its own: no two agents share a device. Written by
/// `spawn`, and immutable (no query can change it).
#[derive(Component, Debug, Clone, Copy)]
#[component(immutable)]
pub struct Devices {
    pub sensor: Entity,
    pub radio: Entity,
}

/// On a device entity: the agent that carries it. Written by `spawn`.
#[derive(Component, Debug, Clone, Copy)]
pub struct MountedOn(pub Entity);

/// Motion limits and formation parameters shared by the swarm. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct SwarmParams {
    /// Leader's constant ground speed, m/s.
    pub cruise_speed: f32,
    /// Followers' speed limit, m/s.
    pub max_speed: f32,
    /// Turn-rate limit, rad/s.
    pub max_turn_rate: f32,
    /// Paper's `safe_dist`: free width an agent can pass through, m.
    pub safe_distance: f32,
    /// Body radius for contact tests, m.
    pub body_radius: f32,
    /// Followers push away from agents closer than this, m.
    pub min_separation: f32,
    /// Slot-keeping gain, 1/s.
    pub slot_gain: f32,
    /// Arrival radius of the leader at the destination, m.
    pub arrival_radius: f32,
}

impl From<&crate::scenario::Scenario> for SwarmParams {
    /// The scenario's `swarm` airframe and formation gains (`max_speed` defaults to 1.5 × cruise).
    fn from(s: &crate::scenario::Scenario) -> Self {
        SwarmParams {
            cruise_speed: s.swarm.cruise_speed_m_s,
            max_speed: s.swarm.max_speed_m_s.unwrap_or(1.5 * s.swarm.cruise_speed_m_s),
            max_turn_rate: s.swarm.max_turn_rate_deg_s.to_radians(),
            safe_distance: s.swarm.safe_distance_m,
            body_radius: s.swarm.body_radius_m,
            min_separation: s.swarm.min_separation_m,
            slot_gain: s.swarm.slot_gain_per_s,
            arrival_radius: s.swarm.arrival_radius_m,
        }
    }
}
