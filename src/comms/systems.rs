//! The Broadcast stage.

use bevy_ecs::prelude::*;

use std::sync::Arc;

use super::{Airwaves, Channel, Inbox, LeaderBroadcast, RadioLedger, RadioParams, RelayedRecently, ScanReport};
use crate::agent::{AgentId, Devices, MountedOn, Pose, Role, Velocity};
use crate::formation::Broadcaster;
use crate::formation::FormationSlot;
use crate::frames::{LeaderEstimate, TranslatedDetections};
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::Detections;
use crate::time::SimClock;

/// Each broadcaster whose radio is not silenced puts its pose, velocity and detections on the
/// air and pays the airtime: the leader its own fresh scan, a sub-leader (a tree's inner
/// follower) what it translated last tick, relayed in its own frame — one tick per hop plus
/// the channel's per-hop latency.
#[allow(clippy::type_complexity)]
pub(crate) fn broadcast_leader_state(
    clock: Res<SimClock>,
    channel: Res<Channel>,
    mut air: ResMut<Airwaves>,
    mut broadcasters: Query<
        (
            Entity,
            &AgentId,
            &crate::mode::Mode,
            &Pose,
            &Velocity,
            &Devices,
            &crate::faults::Health,
            Option<&TranslatedDetections>,
            Option<&LeaderEstimate>,
            Option<&mut RelayedRecently>,
        ),
        With<Broadcaster>,
    >,
    detections: Query<&Detections>,
    radio: Res<RadioParams>,
    radios: super::OwnRadios,
) {
    // Each broadcaster writes only its own relay memory and pays the airtime on its own radio: a
    // loop over them on every thread, each piece's broadcasts in its own list.
    let mut parts: Vec<Vec<LeaderBroadcast>> = Vec::new();
    let rows = broadcasters.iter().len();
    let runs = broadcasters.contiguous_iter_mut().expect("a dense query").map(crate::parallel::IntoRows::into_rows);
    crate::parallel::run_pieces_into(rows, crate::parallel::PARALLEL_MIN_ITEMS, runs, &mut parts, Vec::clear, |sent, run| {
        let (entities, ids, roles, poses, velocities, devices, healths, translations, heard, mut recent) = run;
        for row in 0..entities.len() {
            let (entity, id, role, pose, carried, health) = (entities[row], &ids[row], &roles[row], &poses[row], &devices[row], &healths[row]);
            // A lost agent's radio is silent (an `AgentLoss` is a silence too; a landed one is not).
            if channel.is_silent(*id, clock.t_s) || health.is_lost() {
                continue;
            }
            let (translated, heard) = (translations.map(|t| &t[row]), heard.map(|h| &h[row]));
            let report = match (role.role(), translated) {
                (Role::Leader, _) => {
                    Arc::new(own_scan(detections.get(carried.sensor).ok().filter(|d| d.tick == Some(clock.stamp())), pose, clock.t_s))
                }
                (Role::Follower, Some(TranslatedDetections { tick: Some(k), heard: Some(heard), .. })) if u64::from(*k) + 1 == clock.tick => {
                    if health.position_error == glam::Vec2::ZERO { heard.clone() } else { Arc::new(heard.relayed_with_error(health.position_error)) }
                }
                (Role::Follower, _) => Arc::new(ScanReport { origin_s: clock.t_s, seen_from: pose.position, ..Default::default() }),
            };
            let b = LeaderBroadcast {
                from: *id,
                from_entity: entity,
                position: pose.position,
                heading: pose.heading,
                formation_heading: match (role.role(), heard) {
                    (Role::Follower, Some(h)) if h.heard.is_some() => h.formation_heading,
                    _ => pose.heading,
                },
                velocity: velocities[row].0,
                bytes: LeaderBroadcast::payload_bytes(report.detections.len()),
                report,
            };
            if let Some(recent) = recent.as_deref_mut().map(|r| &mut r[row])
                && !b.report.detections.is_empty()
            {
                recent.entries.push_back(b.report.clone());
                while recent.entries.len() > air.latency_ticks as usize + 3 {
                    recent.entries.pop_front();
                }
            }
            // A broadcast that does not fit in its radio's airtime this tick is not sent.
            // SAFETY: each broadcaster (a row of this loop) asks for its radio once.
            let fits = unsafe { radios.of(entity, carried.radio) }
                .is_some_and(|(mut ledger, _)| ledger.try_send(&radio, b.bytes, clock.tick, channel.airtime_budget_s));
            if fits {
                sent.push(b);
            }
        }
    });
    let mut sent: Vec<LeaderBroadcast> = parts.into_iter().flatten().collect();
    // Each table's rows are in id order, but the tables come in no set order (a leader's may
    // come after its relays'): a stable sort merges such runs in linear time where an unstable
    // one sorts them afresh. Ids are unique, so the order is the same.
    sent.sort_by_key(|b| b.from);
    air.send(sent);
}

/// A leader's report of its own scan this tick (empty when it did not scan).
fn own_scan(scan: Option<&Detections>, pose: &Pose, t_s: f64) -> ScanReport {
    let detections = scan.map(|d| d.list.clone()).unwrap_or_default();
    ScanReport {
        world: detections.iter().map(|d| [d.right, d.nearest, d.left].map(|e| e.to_world(pose.position, pose.heading))).collect(),
        detections,
        seen_from: pose.position,
        origin_s: t_s,
    }
}

/// The medium: a follower hears the agent it follows when the broadcast arriving this tick
/// (after latency and jitter) was sent within the range of both radios and the channel does not
/// lose it (Algorithm 4's random transfer failure, or a Gilbert–Elliott burst).
pub(crate) fn deliver_broadcasts(
    clock: Res<SimClock>,
    channel: Res<Channel>,
    air: Res<Airwaves>,
    followers: Query<(&AgentId, &Pose, &FormationSlot)>,
    senders: Query<&AgentId>,
    radio: Res<RadioParams>,
    mut radios: Query<(&MountedOn, &mut Inbox, &mut RadioLedger)>,
) {
    // Each radio writes only its own inbox and ledger, and every draw is keyed by receiver and
    // tick: the same on any number of threads. The sender's id is looked up once per run of
    // siblings (per batch).
    crate::parallel::for_each_chunk!(mut radios, init = crate::formation::SiblingRun::default, |sender, (mounts, inboxes, ledgers)| {
        for ((mount, inbox), ledger) in mounts.iter().zip(inboxes.iter_mut()).zip(ledgers.iter_mut()) {
            let Ok((id, pose, slot)) = followers.get(mount.0) else { continue };
            let from = sender.get(slot.leader, || senders.get(slot.leader).ok().copied());
            // Both radios are built the same: the link reaches as far as either does.
            let in_range = from.and_then(|sender_id| {
                let (age, i) = air.arriving(&channel, *id, sender_id, clock.tick)?;
                (pose.position.distance(air.sent_ago(age)[i as usize].position) <= radio.range_m).then_some((age, i))
            });
            inbox.burst_bad = channel.next_burst_state(*id, clock.tick, inbox.burst_bad);
            let bad = inbox.burst_bad;
            let heard = in_range.filter(|_| {
                let lost = channel.lost(*id, clock.tick, crate::rng::Purpose::RadioLoss, bad);
                ledger.messages_lost += u32::from(lost);
                !lost
            });
            inbox.this_tick = heard;
            if heard.is_some() {
                inbox.last_heard = Some(clock.stamp());
                ledger.messages_heard += 1;
            }
        }
    });
}

/// The radio medium, in the Broadcast stage.
pub struct CommsPlugin;

impl SimPlugin for CommsPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<Airwaves>();
        world.init_resource::<Channel>();
        world.init_resource::<super::Beacons>();
        stages.add(SimSystems::Broadcast, (broadcast_leader_state, deliver_broadcasts, super::send_beacons).chain());
    }
}
