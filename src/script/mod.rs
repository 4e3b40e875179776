//! The scenario timeline: the clock, the destination schedule, obstacle motion (in `obstacles`).

use bevy_ecs::message::{MessageRegistry, message_update_system};
use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::agent::{AgentId, SwarmRanges};
use crate::schedule::{ScriptSystems, SimPlugin};
use crate::time::{SimClock, advance_clock};

/// Where one swarm's leader is going. `current` is written by `update_destination` (Script).
#[derive(Debug, Clone)]
pub struct Destination {
    pub current: Vec2,
    /// (t_s, position m) in time order; the first at t = 0.
    pub schedule: Vec<(f64, Vec2)>,
}

impl Destination {
    /// The destination in force at `t_s`.
    pub fn at(&self, t_s: f64) -> Vec2 {
        self.schedule.iter().rev().find(|(t, _)| *t <= t_s + 1e-9).map_or(self.schedule[0].1, |(_, p)| *p)
    }

    /// The last destination of the mission.
    pub fn last(&self) -> Vec2 {
        self.schedule[self.schedule.len() - 1].1
    }
}

/// Every swarm's destination, in swarm order (the scenario's `swarm`, then `more_swarms`).
/// Inserted by `spawn`; `current` written by `update_destination`.
#[derive(Resource, Debug, Clone)]
pub struct Destinations {
    pub swarms: SwarmRanges,
    /// By swarm.
    pub by_swarm: Vec<Destination>,
}

impl Destinations {
    /// Where agent `id`'s swarm is going.
    pub fn of(&self, id: AgentId) -> &Destination {
        &self.by_swarm[self.swarms.of(id.0)]
    }
}

/// A swarm's destination moved (scripted at run time).
#[derive(Message, Debug, Clone, Copy)]
pub struct DestinationMoved {
    /// Swarm number, from 1 (the scenario's `swarm`).
    pub swarm: u32,
    pub to: Vec2,
}

/// Applies each swarm's destination timeline.
pub(crate) fn update_destination(clock: Res<SimClock>, mut destinations: ResMut<Destinations>, mut moved: MessageWriter<DestinationMoved>) {
    for (k, destination) in destinations.by_swarm.iter_mut().enumerate() {
        let next = destination.at(clock.t_s);
        if next != destination.current {
            destination.current = next;
            moved.write(DestinationMoved { swarm: k as u32 + 1, to: next });
        }
    }
}

/// Clock, message buffers and destination, first in the Script stage.
pub struct ScriptPlugin;

impl SimPlugin for ScriptPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        MessageRegistry::register_message::<DestinationMoved>(world);
        stages.add_script(ScriptSystems::Clock, (advance_clock, message_update_system).chain());
        stages.add_script(ScriptSystems::Timeline, update_destination);
    }
}

impl From<&crate::scenario::Scenario> for Destinations {
    /// Every swarm's destination schedule, starting at its first waypoint.
    fn from(s: &crate::scenario::Scenario) -> Self {
        Destinations {
            swarms: s.swarm_ranges(),
            by_swarm: s
                .swarms()
                .iter()
                .map(|l| Destination {
                    current: Vec2::new(l.destination[0].x, l.destination[0].y),
                    schedule: l.destination.iter().map(|w| (w.t_s, Vec2::new(w.x, w.y))).collect(),
                })
                .collect(),
        }
    }
}
