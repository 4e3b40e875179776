//! The Broadcast stage.

use bevy_ecs::prelude::*;

use super::{Airwaves, Channel, Inbox, LeaderBroadcast, Outbox, Radio, RadioLedger};
use crate::agent::{AgentId, Devices, Pose, Role, Velocity};
use crate::formation::Broadcaster;
use crate::formation::FormationSlot;
use crate::frames::{LeaderEstimate, TranslatedDetection, TranslatedDetections, edge_to_world};
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::Detection;
use crate::sensing::Detections;
use crate::time::SimClock;

/// Each broadcaster whose radio is not silenced puts its pose, velocity and detections on the
/// air and pays the airtime: the leader its own fresh scan, a sub-leader (a tree's inner
/// follower) what it translated last tick, relayed in its own frame — one tick per hop.
#[allow(clippy::type_complexity)]
pub fn broadcast_leader_state(
    clock: Res<SimClock>,
    channel: Res<Channel>,
    mut air: ResMut<Airwaves>,
    mut broadcasters: Query<
        (Entity, &AgentId, &Role, &Pose, &Velocity, &Devices, Option<&TranslatedDetections>, Option<&LeaderEstimate>, &mut Outbox),
        With<Broadcaster>,
    >,
    detections: Query<&Detections>,
    mut radios: Query<(&Radio, &mut RadioLedger)>,
) {
    air.broadcasts.clear();
    let mut sent: Vec<(LeaderBroadcast, Entity)> = Vec::new();
    for (entity, id, role, pose, vel, devices, translated, heard, mut outbox) in &mut broadcasters {
        outbox.this_tick = None;
        if channel.is_silent(*id, clock.t_s) {
            continue;
        }
        let list: Vec<Detection> = match (role, translated) {
            (Role::Leader, _) => {
                detections.get(devices.sensor).ok().filter(|d| d.tick == Some(clock.tick)).map(|d| d.list.clone()).unwrap_or_default()
            }
            (Role::Follower, Some(t)) if t.tick.is_some_and(|k| k + 1 == clock.tick) => t.list.iter().map(relayed).collect(),
            (Role::Follower, _) => Vec::new(),
        };
        let b = LeaderBroadcast {
            from: *id,
            from_entity: entity,
            position: pose.position,
            heading: pose.heading,
            formation_heading: match (role, heard) {
                (Role::Follower, Some(h)) if h.heard_s.is_some() => h.formation_heading,
                _ => pose.heading,
            },
            velocity: vel.0,
            bytes: LeaderBroadcast::payload_bytes(list.len()),
            world: list.iter().map(|d| [d.right, d.nearest, d.left].map(|e| edge_to_world(pose.position, pose.heading, e))).collect(),
            detections: list,
        };
        sent.push((b, devices.radio));
    }
    sent.sort_by_key(|(b, _)| b.from);
    for (b, radio_entity) in &sent {
        if let Ok((radio, mut ledger)) = radios.get_mut(*radio_entity) {
            ledger.send(radio, b.bytes);
        }
    }
    air.broadcasts = sent.into_iter().map(|(b, _)| b).collect();
    for (index, b) in air.broadcasts.iter().enumerate() {
        if let Ok((.., mut outbox)) = broadcasters.get_mut(b.from_entity) {
            outbox.this_tick = Some(index);
        }
    }
}

/// A translated detection as a relay sends it on: the same edges, now in the relay's frame.
fn relayed(t: &TranslatedDetection) -> Detection {
    Detection {
        right: t.right,
        left: t.left,
        nearest: t.nearest,
        points: 0,
        right_clipped: t.right_clipped,
        left_clipped: t.left_clipped,
        track: t.track,
        moving: t.moving,
    }
}

/// The medium: a follower hears the agent it follows when within the range of both radios
/// and the channel does not lose the message (Algorithm 4's random transfer failure).
pub fn deliver_broadcasts(
    clock: Res<SimClock>,
    channel: Res<Channel>,
    air: Res<Airwaves>,
    followers: Query<(&AgentId, &Pose, &FormationSlot, &Devices)>,
    senders: Query<(&Outbox, &Devices)>,
    mut radios: Query<(&Radio, &mut Inbox, &mut RadioLedger)>,
) {
    for (id, pose, slot, devices) in &followers {
        let in_range = senders.get(slot.leader).ok().and_then(|(outbox, sender)| {
            let i = outbox.this_tick?;
            let tx_range = radios.get(sender.radio).map_or(0.0, |(r, ..)| r.range_m);
            let rx_range = radios.get(devices.radio).map_or(0.0, |(r, ..)| r.range_m);
            (pose.position.distance(air.broadcasts[i].position) <= tx_range.min(rx_range)).then_some(i)
        });
        if let Ok((_, mut inbox, mut ledger)) = radios.get_mut(devices.radio) {
            let heard = in_range.filter(|_| {
                let lost = channel.lost(*id, clock.tick, crate::rng::Purpose::RadioLoss);
                ledger.messages_lost += u64::from(lost);
                !lost
            });
            inbox.this_tick = heard;
            if heard.is_some() {
                inbox.last_heard_s = Some(clock.t_s);
                ledger.messages_heard += 1;
            }
        }
    }
}

/// The radio medium, in the Broadcast stage.
pub struct CommsPlugin;

impl SimPlugin for CommsPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<Airwaves>();
        world.init_resource::<Channel>();
        stages.add(SimSystems::Broadcast, (broadcast_leader_state, deliver_broadcasts).chain());
    }
}
