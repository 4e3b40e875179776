//! The Adapt stage.

use bevy_ecs::prelude::*;

use super::{LeaderLink, Mode, ModeChanged, SensorSwitched};
use crate::agent::{AgentId, Devices};
use crate::comms::Inbox;
use crate::frames::TranslatedDetections;
use crate::policy::Policy;
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::SensorState;
use crate::time::SimClock;

/// Policy and fail-safe parameters. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct ModeParams {
    pub policy: Policy,
    /// Algorithm 5's `Timeout`, s.
    pub timeout_s: f64,
}

/// `Lead_is_Alive`: heard within `timeout_s` (Algorithm 5, lines 2 and 9). A follower that has
/// never heard its leader counts from the start of the mission.
pub fn update_leader_links(
    clock: Res<SimClock>,
    params: Res<ModeParams>,
    inboxes: Query<&Inbox>,
    mut links: Query<(&Devices, &mut LeaderLink)>,
) {
    for (devices, mut link) in &mut links {
        let last = inboxes
            .get(devices.radio)
            .ok()
            .and_then(|i| i.last_heard_s)
            .unwrap_or(0.0);
        let alive = clock.t_s - last <= params.timeout_s + 1e-9;
        if link.alive != alive {
            link.alive = alive;
        }
    }
}

/// Sets each follower's mode and sensor from the policy:
/// - `always-on`: sensor on, high-conscious, all mission;
/// - `leader-triggered` (paper ref. [17]): sensor on while the leader's latest broadcast
///   carries any detection (an obstacle within range in its ±30° field of view);
/// - `adaptive` (the paper): low-conscious with the sensor off; the threat test of Algorithm 6
///   belongs to the dynamic-environment stage. In all three a dead leader link makes the
///   follower its own leader with its sensor on (Algorithm 5, lines 8–11), and a link that
///   comes back returns it to following with the sensor off (lines 3–6).
pub fn apply_sensing_policy(
    params: Res<ModeParams>,
    mut followers: Query<(
        &AgentId,
        &LeaderLink,
        &Devices,
        &TranslatedDetections,
        &mut Mode,
    )>,
    mut sensors: Query<&mut SensorState>,
    mut mode_changes: MessageWriter<ModeChanged>,
    mut switches: MessageWriter<SensorSwitched>,
) {
    for (id, link, devices, translated, mut mode) in &mut followers {
        let (next, sensor_on) = if !link.alive {
            (Mode::SelfLeader, true)
        } else {
            match params.policy {
                Policy::AlwaysOn => (Mode::HighConscious, true),
                Policy::LeaderTriggered => {
                    let leader_sees = !translated.list.is_empty();
                    (
                        if leader_sees {
                            Mode::HighConscious
                        } else {
                            Mode::LowConscious
                        },
                        leader_sees,
                    )
                }
                Policy::Adaptive => (Mode::LowConscious, false),
            }
        };
        if *mode != next {
            mode_changes.write(ModeChanged {
                agent: *id,
                from: *mode,
                to: next,
            });
            *mode = next;
        }
        if let Ok(mut sensor) = sensors.get_mut(devices.sensor) {
            if sensor.on != sensor_on {
                sensor.on = sensor_on;
                switches.write(SensorSwitched {
                    agent: *id,
                    on: sensor_on,
                });
            }
        }
    }
}

/// Mode and sensor switching, in the Adapt stage.
pub struct ModePlugin;

impl SimPlugin for ModePlugin {
    fn build(&self, world: &mut World, schedule: &mut bevy_ecs::schedule::Schedule) {
        bevy_ecs::message::MessageRegistry::register_message::<ModeChanged>(world);
        bevy_ecs::message::MessageRegistry::register_message::<SensorSwitched>(world);
        schedule.add_systems(
            (update_leader_links, apply_sensing_policy)
                .chain()
                .in_set(SimSystems::Adapt),
        );
    }
}
