//! Neighbour beacons: how an agent knows its neighbours without its sensor. Every agent's radio
//! sends a short beacon (its id, believed position and velocity, and the send time) every
//! `radio.beacon_period_s`, staggered by id; every agent in radio range hears it. Agent–agent
//! avoidance (`avoidance/neighbours.rs`) reads the latest beacon of each neighbour,
//! dead-reckoned to now. The airtime is counted in the sender's `RadioLedger`, so beacons are
//! in the radio energy. Beacons are not lost to the channel: a neighbour within avoidance reach
//! (metres) is far inside radio range (100 m), and a beacon is repeated every period.

use bevy_ecs::prelude::*;
use glam::Vec2;

use super::{Channel, RadioLedger, RadioParams};
use crate::agent::{AgentId, Devices, Pose, Velocity};
use crate::mode::Mode;
use crate::time::SimClock;

/// Beacon payload: id (4 B), position (2 × 4 B), velocity (2 × 4 B), send time (4 B), role and
/// state flags (1 B).
pub const BEACON_BYTES: u32 = 25;

/// What one beacon said: believed position m and velocity m/s (world), sent in tick
/// `sent_tick` (a [`SimClock::stamp`]; 24 bytes, 40 with the send time as `f64`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beacon {
    pub position: Vec2,
    pub velocity: Vec2,
    pub sent_tick: u32,
    /// The sender is its swarm's leader.
    pub leads: bool,
    /// The sender is turning on the spot: its last commanded heading is a right angle or more
    /// from its heading, so it flies little or nothing in the coming step (`kinematics` flies
    /// `speed · cos(turn left)`) and cannot take a share of any avoidance.
    pub turning: bool,
}

impl Beacon {
    /// Where the sender is at the start of `clock`'s tick, dead-reckoned from the beacon, m. A
    /// beacon of this very tick is `+0` s old (`t_s − time_of(stamp)` is `t_s − t_s`, `+0` for
    /// any finite time), without the division that gives back an older tick's time.
    pub fn position_at(&self, clock: &SimClock) -> Vec2 {
        let age_s = if self.sent_now(clock) { 0.0 } else { clock.t_s - clock.time_of(self.sent_tick) };
        self.position + self.velocity * age_s as f32
    }

    /// Whether it was sent in `clock`'s tick.
    pub fn sent_now(&self, clock: &SimClock) -> bool {
        self.sent_tick == clock.stamp()
    }
}

/// The latest beacon heard from each agent, indexed by agent id (`None`: never heard, or the
/// agent is lost). Written by `send_beacons` (Broadcast); read by the Avoid stage.
#[derive(Resource, Debug, Default)]
pub struct Beacons {
    pub by_id: Vec<Option<Beacon>>,
    /// Ticks between two beacons of one agent (0: beacons off). Set by `spawn`.
    pub period_ticks: u32,
}

impl Beacons {
    /// Beacons every `radio.beacon_period_s` (at least one tick; 0 turns them off).
    pub fn new(s: &crate::scenario::Scenario) -> Self {
        let period = s.radio.beacon_period_s;
        let period_ticks = if period <= 0.0 { 0 } else { ((period * s.ticks_per_second as f32).round() as u32).max(1) };
        // A slot for every agent id from the start (ids run from 1 to the agent count).
        let slots = if period_ticks == 0 { 0 } else { s.agent_count() as usize + 1 };
        Self { by_id: vec![None; slots], period_ticks }
    }

    /// The latest beacon of agent `id`.
    pub fn of(&self, id: u32) -> Option<&Beacon> {
        self.by_id.get(id as usize).and_then(Option::as_ref)
    }

    /// Whether agent `id` sends a beacon at `tick`.
    pub fn sends(&self, id: u32, tick: u64) -> bool {
        self.period_ticks > 0 && (tick + u64::from(id)).is_multiple_of(u64::from(self.period_ticks))
    }
}

/// Each agent that is due and whose radio works (not lost, not silenced) sends its beacon from
/// the pose Move gave it last tick, paying the airtime; a lost agent's beacon is forgotten.
pub(crate) fn send_beacons(
    clock: Res<SimClock>,
    channel: Res<Channel>,
    mut beacons: ResMut<Beacons>,
    agents: Query<(&AgentId, &Mode, &Pose, &Velocity, &crate::avoidance::Steering, &crate::faults::Health, &Devices)>,
    radio: Res<RadioParams>,
    mut radios: Query<&mut RadioLedger>,
) {
    if beacons.period_ticks == 0 {
        return;
    }
    let rows = crate::parallel::runs(&agents).flat_map(|(ids, roles, poses, velocities, steerings, healths, devices)| {
        ids.iter().zip(roles).zip(poses).zip(velocities).zip(steerings).zip(healths).zip(devices)
    });
    for ((((((id, role), pose), velocity), steering), health), devices) in rows {
        let slot = id.0 as usize;
        if beacons.by_id.len() <= slot {
            beacons.by_id.resize(slot + 1, None);
        }
        if health.is_lost() {
            beacons.by_id[slot] = None;
            continue;
        }
        if !beacons.sends(id.0, clock.tick) || channel.is_silent(*id, clock.t_s) {
            continue;
        }
        let Ok(mut ledger) = radios.get_mut(devices.radio) else { continue };
        if ledger.try_send(&radio, BEACON_BYTES, clock.tick, channel.airtime_budget_s) {
            beacons.by_id[slot] = Some(Beacon {
                position: pose.position + health.position_error,
                velocity: velocity.0,
                sent_tick: clock.stamp(),
                leads: *role == Mode::Leader,
                turning: crate::geometry::wrap_angle(steering.heading - pose.heading).abs() >= std::f32::consts::FRAC_PI_2,
            });
        }
    }
}
