//! The scenario timeline: the clock, the destination schedule, obstacle motion (in `obstacles`).

use bevy_ecs::message::{MessageRegistry, message_update_system};
use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::schedule::{ScriptSystems, SimPlugin};
use crate::time::{SimClock, advance_clock};

/// Where the leader is going. `current` is written by `update_destination` (Script).
#[derive(Resource, Debug, Clone)]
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

/// The destination moved (scripted at run time).
#[derive(Message, Debug, Clone, Copy)]
pub struct DestinationMoved {
    pub to: Vec2,
}

/// Applies the destination timeline.
pub fn update_destination(clock: Res<SimClock>, mut destination: ResMut<Destination>, mut moved: MessageWriter<DestinationMoved>) {
    let next = destination.at(clock.t_s);
    if next != destination.current {
        destination.current = next;
        moved.write(DestinationMoved { to: next });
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
