//! The Broadcast stage.

use bevy_ecs::prelude::*;

use super::{Airwaves, Channel, Inbox, LeaderBroadcast, LossRng, Radio, RadioLedger};
use crate::agent::{AgentId, Devices, Pose, Role, Velocity};
use crate::formation::FormationSlot;
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::Detections;
use crate::time::SimClock;

/// Each leader whose radio is not silenced puts its pose, velocity and fresh detections on the
/// air and pays the airtime.
pub fn broadcast_leader_state(
    clock: Res<SimClock>,
    channel: Res<Channel>,
    mut air: ResMut<Airwaves>,
    leaders: Query<(Entity, &AgentId, &Role, &Pose, &Velocity, &Devices)>,
    detections: Query<&Detections>,
    mut radios: Query<(&Radio, &mut RadioLedger)>,
) {
    air.broadcasts.clear();
    let mut sent: Vec<LeaderBroadcast> = leaders
        .iter()
        .filter(|(_, id, role, ..)| **role == Role::Leader && !channel.is_silent(**id, clock.t_s))
        .map(|(entity, id, _, pose, vel, devices)| {
            let list = detections.get(devices.sensor).ok().filter(|d| d.tick == Some(clock.tick)).map(|d| d.list.clone()).unwrap_or_default();
            LeaderBroadcast {
                from: *id,
                from_entity: entity,
                position: pose.position,
                heading: pose.heading,
                velocity: vel.0,
                bytes: LeaderBroadcast::payload_bytes(list.len()),
                detections: list,
            }
        })
        .collect();
    sent.sort_by_key(|b| b.from);
    for b in &sent {
        let Ok((.., devices)) = leaders.get(b.from_entity) else { continue };
        if let Ok((radio, mut ledger)) = radios.get_mut(devices.radio) {
            ledger.send(radio, b.bytes);
        }
    }
    air.broadcasts = sent;
}

/// The medium: a follower hears its own leader's broadcast when within the range of both
/// radios and the channel does not lose it (one loss draw per message in range).
pub fn deliver_broadcasts(
    clock: Res<SimClock>,
    channel: Res<Channel>,
    air: Res<Airwaves>,
    followers: Query<(&Pose, &FormationSlot, &Devices)>,
    leader_radios: Query<&Devices>,
    mut radios: Query<(&Radio, &mut Inbox, &mut RadioLedger, &mut LossRng)>,
) {
    for (pose, slot, devices) in &followers {
        let in_range = air.from_leader(slot.leader).filter(|&i| {
            let b = &air.broadcasts[i];
            let tx_range = leader_radios.get(b.from_entity).ok().and_then(|d| radios.get(d.radio).ok()).map_or(0.0, |(r, ..)| r.range_m);
            let rx_range = radios.get(devices.radio).map_or(0.0, |(r, ..)| r.range_m);
            pose.position.distance(b.position) <= tx_range.min(rx_range)
        });
        if let Ok((_, mut inbox, mut ledger, mut rng)) = radios.get_mut(devices.radio) {
            let heard = in_range.filter(|_| {
                let lost = channel.lost(&mut rng);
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
