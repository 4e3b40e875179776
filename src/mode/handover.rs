//! A rotating leadership's handover (beyond the paper: its future work), a radio handshake and
//! never a teleport. In `AdaptSystems::Handover`, once per tick and swarm:
//!
//! 1. When the rule (`leadership.rs`) says so, its formation is settled (every follower of its
//!    own within `SETTLED_M` of its slot) and its destination is far enough for the old leader
//!    to rejoin before the turn (`rejoin_reach_m`), the leader offers the role to its own
//!    follower with the most battery left (ties: lowest id).
//! 2. The candidate, on the offer, switches its sensor on (`taking_over`, which
//!    `apply_sensing_policy` answers) and acknowledges.
//! 3. The leader, on the acknowledgement, sends the go; the candidate, on the go, becomes the
//!    leader (it leads and broadcasts from then on, as an elected successor does).
//! 4. The old leader, on hearing the new leader's first broadcast, stands down: it switches its
//!    sensor off (the policy does, now that it follows), takes the candidate's old slot, and the
//!    followers re-parent (its own to the new leader, the candidate's to it).
//!
//! Every message crosses the channel (latency, the loss probability, a silenced radio) and is
//! paid for in airtime. An offer or a go not answered within a round trip plus
//! `RETRY_TICKS` is sent again, up to `MAX_TRIES` times; then the handover fails, the candidate
//! switches its sensor off and the leader leads on (offering again after
//! `RETRY_AFTER_FAILURE_S`). So a swarm always has a sensing leader: the old one senses until the
//! new one is leading and sensing. Once the candidate has the go, the old leader waits for its
//! broadcast without a deadline (each tick is another chance to hear one). Under a burst channel
//! the handshake draws its losses at the independent loss rate of the good state.

use bevy_ecs::prelude::*;

use super::leadership::{Rotation, due};
use super::{AdaptState, Dynamic, LeaderLink, Mode, ModeChanged};
use crate::agent::{AgentId, Devices, Pose, Velocity};
use crate::comms::{Airwaves, Channel, RadioLedger, RadioParams, RelayedRecently};
use crate::energy::{EnergyLedger, PowerParams, agent_energy, battery_left_pct};
use crate::faults::Health;
use crate::formation::{Broadcaster, FormationSlot};
use crate::frames::{LeaderEstimate, ObstacleMotion, TranslatedDetections};
use crate::rng::Purpose;
use crate::scenario::Leadership;
use crate::time::SimClock;

/// Payload of each handshake message (sender id, receiver id, kind, time), bytes.
pub const HANDOVER_BYTES: u32 = 12;
/// Ticks an offer or a go waits beyond its round trip before it is sent again.
pub const RETRY_TICKS: u64 = 5;
/// Offers (and gos) sent before a handover fails.
pub const MAX_TRIES: u32 = 5;
/// After a failed handover the leader offers again no sooner than this, s.
pub const RETRY_AFTER_FAILURE_S: f64 = 10.0;
/// A leader offers the role only while every one of its own followers is within this of its
/// slot, m: not in a turn, nor while the formation re-forms after a handover.
pub const SETTLED_M: f32 = 3.0;

/// A handover ended. Written by `hand_over_leadership`.
#[derive(Message, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Handover {
    /// `to` leads; `from` follows it.
    Completed { from: AgentId, to: AgentId },
    /// `leader` leads on; `candidate` follows again.
    Failed { leader: AgentId, candidate: AgentId },
}

/// One side of a handshake.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Party {
    entity: Entity,
    id: AgentId,
}

/// Where a swarm's handover stands.
#[derive(Debug, Clone, Copy)]
enum Step {
    /// No handover under way; the next offer no sooner than `not_before_s`.
    Idle { not_before_s: f64 },
    /// Offer `try_no` went at `sent_tick`; the candidate acknowledged at `ack_tick`.
    Offered { leader: Party, candidate: Party, try_no: u32, sent_tick: u64, ack_tick: Option<u64> },
    /// Go `try_no` went at `sent_tick`; the candidate took the lead at `promoted_tick`, leaving
    /// its slot (`offset` m, `depth`) and whether others followed it.
    Going { leader: Party, candidate: Party, try_no: u32, sent_tick: u64, promoted: Option<Promotion> },
}

/// What a candidate left when it took the lead.
#[derive(Debug, Clone, Copy)]
struct Promotion {
    tick: u64,
    slot: FormationSlot,
    relayed: bool,
}

/// Every swarm's handover. Inserted by `spawn`; written by `hand_over_leadership`.
#[derive(Resource, Debug, Clone)]
pub struct Handovers {
    rule: Leadership,
    /// By swarm: the rule's memory and the handshake's step.
    by_swarm: Vec<(Rotation, Step)>,
    /// Candidates whose sensor is on for a handover (read by `apply_sensing_policy`).
    taking_over: Vec<AgentId>,
    /// Old leaders and when they stood down, within the last `timeout_s`: their link to the new
    /// leader counts from then (read by `update_leader_links`).
    stood_down: Vec<(Entity, f64)>,
    completed: u64,
    failed: u64,
}

impl Default for Handovers {
    fn default() -> Self {
        Self { rule: Leadership::Fixed, by_swarm: Vec::new(), taking_over: Vec::new(), stood_down: Vec::new(), completed: 0, failed: 0 }
    }
}

impl Handovers {
    /// The scenario's leadership rule for each of its swarms.
    pub fn new(s: &crate::scenario::Scenario) -> Self {
        let swarms = s.swarms().len();
        Self { rule: s.leadership, by_swarm: vec![(Rotation::new(s.leadership), Step::Idle { not_before_s: 0.0 }); swarms], ..Self::default() }
    }

    /// Whether `id` has its sensor on to take over the lead.
    pub fn is_taking_over(&self, id: AgentId) -> bool {
        !self.taking_over.is_empty() && self.taking_over.contains(&id)
    }

    /// When `agent` stood down from leading, s (its leader link counts from then).
    pub fn stood_down_s(&self, agent: Entity) -> Option<f64> {
        self.stood_down.iter().rev().find(|s| s.0 == agent).map(|s| s.1)
    }

    /// Handovers (completed, failed) so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.completed, self.failed)
    }
}

type Agent<'a> = (
    Entity,
    &'a AgentId,
    &'a Health,
    &'a Pose,
    &'a Velocity,
    &'a Devices,
    &'a EnergyLedger,
    &'a mut Mode,
    Option<&'a mut FormationSlot>,
    Option<&'a LeaderLink>,
    Has<Broadcaster>,
    Option<&'a LeaderEstimate>,
);

/// The state of one swarm this tick: its leader, and its leader's followers that could take
/// over, with the battery each has left (per cent).
struct Standing {
    leader: (Party, f64),
    best: Option<(Party, f64)>,
}

/// How far the formation flies while an old leader rejoins, m: from the front to the
/// candidate's old slot under it, twice the candidate's offset `offset_m`, at what its top speed
/// has over the cruise speed. A leader nearer its destination than this does not offer the role:
/// the new leader would turn for the destination while the old one is still crossing the
/// formation, and fly into it (it holds its course through its own followers). Handing over in a
/// patrol's corner gave such a contact. Infinite without a speed margin.
pub fn rejoin_reach_m(offset_m: f32, cruise_m_s: f32, max_m_s: f32) -> f32 {
    let margin = max_m_s - cruise_m_s;
    if margin <= 0.0 { f32::INFINITY } else { cruise_m_s * 2.0 * offset_m / margin }
}

/// Runs every swarm's handover one tick on (see the module's steps).
#[allow(clippy::too_many_arguments)]
pub(crate) fn hand_over_leadership(
    mut commands: Commands,
    clock: Res<SimClock>,
    channel: Res<Channel>,
    air: Res<Airwaves>,
    destinations: Res<crate::script::Destinations>,
    swarm: Res<crate::agent::SwarmParams>,
    params: Res<super::ModeParams>,
    mut handovers: ResMut<Handovers>,
    power: Res<PowerParams>,
    mut agents: Query<Agent>,
    radio: Res<RadioParams>,
    mut radios: Query<&mut RadioLedger>,
    mut ended: MessageWriter<Handover>,
    mut mode_changes: MessageWriter<ModeChanged>,
    mut replies: ResMut<crate::cross_check::RepliesInFlight>,
) {
    if handovers.rule == Leadership::Fixed {
        return;
    }
    let (tick, t_s) = (clock.tick, clock.t_s);
    let hop = u64::from(air.latency_ticks).max(1);
    // A stand-down older than the timeout can no longer keep a link alive: forgotten.
    handovers.stood_down.retain(|&(_, at)| t_s - at <= params.timeout_s + 1e-9);
    // Only a swarm that may offer now needs its standing (two passes over the agents).
    let may_offer = handovers.by_swarm.iter().any(|(_, step)| matches!(step, Step::Idle { not_before_s } if t_s >= not_before_s - 1e-9));
    let standings = if may_offer {
        standings(&clock, (&swarm, &power), &destinations, &agents, &radios, handovers.by_swarm.len())
    } else {
        (0..handovers.by_swarm.len()).map(|_| None).collect()
    };
    let rule = handovers.rule;
    for (k, standing) in standings.into_iter().enumerate() {
        let (mut rotation, step) = handovers.by_swarm[k];
        let alive = |p: Party| agents.get(p.entity).is_ok_and(|a| !a.2.is_lost());
        // A message from `from` to `to` sent at `sent`: heard unless the sender is silenced or
        // the channel loses it (one draw per message, keyed by receiver and send tick).
        let heard = |from: Party, to: Party, sent: u64, purpose: Purpose| {
            !channel.is_silent(from.id, sent as f64 / f64::from(clock.ticks_per_second)) && !channel.lost(to.id, sent, purpose, false)
        };
        let mut send = |from: Party| {
            if let Ok(devices) = agents.get(from.entity).map(|a| *a.5)
                && let Ok(mut ledger) = radios.get_mut(devices.radio)
            {
                ledger.try_send(&radio, HANDOVER_BYTES, tick, channel.airtime_budget_s);
            }
        };
        let next = match step {
            Step::Idle { not_before_s } => match standing {
                Some(Standing { leader: (leader, leader_pct), best: Some((candidate, best_pct)) })
                    if t_s >= not_before_s - 1e-9 && due(rule, &mut rotation, leader_pct, best_pct, t_s) =>
                {
                    send(leader);
                    Step::Offered { leader, candidate, try_no: 1, sent_tick: tick, ack_tick: None }
                }
                _ => step,
            },
            Step::Offered { leader, candidate, .. } | Step::Going { leader, candidate, promoted: None, .. }
                if !alive(leader) || !alive(candidate) =>
            {
                Step::Idle { not_before_s: t_s + RETRY_AFTER_FAILURE_S }
            }
            Step::Offered { leader, candidate, try_no, sent_tick, ack_tick } => {
                let mut ack_tick = ack_tick;
                if tick == sent_tick + hop && heard(leader, candidate, sent_tick, Purpose::HandoverOffer) {
                    if !handovers.taking_over.contains(&candidate.id) {
                        handovers.taking_over.push(candidate.id);
                    }
                    send(candidate);
                    ack_tick = Some(tick);
                }
                match ack_tick {
                    Some(a) if tick == a + hop && heard(candidate, leader, a, Purpose::HandoverAck) => {
                        send(leader);
                        Step::Going { leader, candidate, try_no: 1, sent_tick: tick, promoted: None }
                    }
                    _ if tick >= sent_tick + 2 * hop + RETRY_TICKS => {
                        if try_no < MAX_TRIES {
                            send(leader);
                            Step::Offered { leader, candidate, try_no: try_no + 1, sent_tick: tick, ack_tick: None }
                        } else {
                            Step::Idle { not_before_s: t_s + RETRY_AFTER_FAILURE_S }
                        }
                    }
                    _ => Step::Offered { leader, candidate, try_no, sent_tick, ack_tick },
                }
            }
            Step::Going { leader, candidate, try_no, sent_tick, promoted: None } => {
                if tick == sent_tick + hop && heard(leader, candidate, sent_tick, Purpose::HandoverGo) {
                    let promotion = promote((&mut commands, &mut replies), &mut agents, candidate, tick, &mut mode_changes);
                    Step::Going { leader, candidate, try_no, sent_tick, promoted: promotion }
                } else if tick >= sent_tick + 2 * hop + RETRY_TICKS {
                    if try_no < MAX_TRIES {
                        send(leader);
                        Step::Going { leader, candidate, try_no: try_no + 1, sent_tick: tick, promoted: None }
                    } else {
                        Step::Idle { not_before_s: t_s + RETRY_AFTER_FAILURE_S }
                    }
                } else {
                    step
                }
            }
            Step::Going { leader, candidate, promoted: Some(p), .. } => {
                // The new leader broadcasts from the tick after it took the lead.
                let sent = tick.checked_sub(hop).filter(|&b| b > p.tick);
                if !alive(leader) {
                    Step::Idle { not_before_s: t_s }
                } else if sent.is_some_and(|b| heard(candidate, leader, b, Purpose::HandoverHeard)) {
                    stand_down(&mut commands, &mut agents, leader, candidate, p, &mut mode_changes);
                    handovers.stood_down.push((leader.entity, t_s));
                    rotation.since_s = t_s;
                    ended.write(Handover::Completed { from: leader.id, to: candidate.id });
                    handovers.completed += 1;
                    Step::Idle { not_before_s: t_s }
                } else {
                    step
                }
            }
        };
        // However a handshake ended, its candidate no longer takes over; one that ended without
        // the candidate leading failed.
        if let (Step::Offered { candidate, .. } | Step::Going { candidate, .. }, Step::Idle { .. }) = (step, next) {
            handovers.taking_over.retain(|&c| c != candidate.id);
        }
        if let (Step::Offered { leader, candidate, .. } | Step::Going { leader, candidate, promoted: None, .. }, Step::Idle { .. }) = (step, next) {
            ended.write(Handover::Failed { leader: leader.id, candidate: candidate.id });
            handovers.failed += 1;
        }
        handovers.by_swarm[k] = (rotation, next);
    }
}

/// Each swarm's leader (the lowest-id leader not lost) and its own follower with the most
/// battery left (ties: lowest id) among those that hear it and follow, with the battery each has
/// left (per cent); no follower while any of the leader's own is farther than `SETTLED_M` from
/// its slot, or while the leader is within the best follower's `rejoin_reach_m` of its
/// destination.
fn standings(
    clock: &SimClock,
    (swarm, power): (&crate::agent::SwarmParams, &PowerParams),
    destinations: &crate::script::Destinations,
    agents: &Query<Agent>,
    radios: &Query<&mut RadioLedger>,
    swarms: usize,
) -> Vec<Option<Standing>> {
    let ranges = &destinations.swarms;
    let pct = |devices: &Devices, ledger: &EnergyLedger| battery_left_pct(&agent_energy(clock, ledger, power, radios.get(devices.radio).ok()), power);
    let mut leaders: Vec<Option<(Party, f64)>> = vec![None; swarms];
    // Each leader's distance from its destination, m.
    let mut to_go = vec![0.0f32; swarms];
    for (entity, id, health, pose, _, devices, ledger, mode, ..) in agents.iter() {
        let k = ranges.of(id.0);
        if *mode == Mode::Leader && !health.is_lost() && leaders[k].is_none_or(|(p, _)| *id < p.id) {
            leaders[k] = Some((Party { entity, id: *id }, pct(devices, ledger)));
            to_go[k] = pose.position.distance(destinations.of(*id).current);
        }
    }
    let mut best: Vec<Option<(Party, f64, f32)>> = vec![None; swarms];
    let mut settled = vec![true; swarms];
    for (entity, id, health, pose, _, devices, ledger, mode, slot, link, _, estimate) in agents.iter() {
        let k = ranges.of(id.0);
        let (Some(slot), Some((leader, _))) = (slot, leaders[k]) else { continue };
        if slot.leader != leader.entity || health.is_lost() {
            continue;
        }
        if estimate.is_none_or(|e| e.reference.distance(pose.position) > SETTLED_M) {
            settled[k] = false;
        }
        if !link.is_some_and(|l| l.alive) || *mode == Mode::SelfLeader {
            continue;
        }
        let left = pct(devices, ledger);
        if best[k].is_none_or(|(b, most, _)| left > most || (left == most && *id < b.id)) {
            best[k] = Some((Party { entity, id: *id }, left, slot.offset.length()));
        }
    }
    let clear_of_turns = |k: usize, offset_m: f32| to_go[k] > rejoin_reach_m(offset_m, swarm.cruise_speed, swarm.max_speed);
    (0..swarms)
        .map(|k| {
            let best = best[k].filter(|&(_, _, offset)| settled[k] && clear_of_turns(k, offset)).map(|(p, left, _)| (p, left));
            leaders[k].map(|leader| Standing { leader, best })
        })
        .collect()
}

/// The candidate takes the lead, as an elected successor to the root does: it leads, broadcasts
/// and flies to the destination (its sensor is on already). `None` if it cannot (no slot).
fn promote(
    (commands, replies): (&mut Commands, &mut crate::cross_check::RepliesInFlight),
    agents: &mut Query<Agent>,
    candidate: Party,
    tick: u64,
    mode_changes: &mut MessageWriter<ModeChanged>,
) -> Option<Promotion> {
    let (entity, id, _, _, _, _, _, mut mode, slot, _, relayed, _) = agents.get_mut(candidate.entity).ok()?;
    let slot = *slot?;
    mode_changes.write(ModeChanged { agent: *id, from: *mode, to: Mode::Leader });
    *mode = Mode::Leader;
    commands.entity(entity).remove::<(FormationSlot, LeaderLink, LeaderEstimate)>().insert(Broadcaster);
    replies.withdraw(entity);
    Some(Promotion { tick, slot, relayed })
}

/// The old leader stands down into the candidate's old slot under it; its own followers follow
/// the new leader, and the candidate's followers follow it.
fn stand_down(
    commands: &mut Commands,
    agents: &mut Query<Agent>,
    leader: Party,
    candidate: Party,
    p: Promotion,
    mode_changes: &mut MessageWriter<ModeChanged>,
) {
    let moves: Vec<(Entity, Entity)> = agents
        .iter()
        .filter_map(|(e, .., slot, _, _, _)| match slot {
            Some(s) if s.leader == leader.entity && e != candidate.entity => Some((e, candidate.entity)),
            Some(s) if s.leader == candidate.entity => Some((e, leader.entity)),
            _ => None,
        })
        .collect();
    for (follower, to) in moves {
        if let Ok((.., Some(mut slot), _, _, _)) = agents.get_mut(follower) {
            slot.leader = to;
        }
    }
    let Ok((_, _, _, &new_pose, &new_velocity, ..)) = agents.get(candidate.entity) else { return };
    let Ok((entity, id, _, pose, _, _, _, mut mode, ..)) = agents.get_mut(leader.entity) else { return };
    mode_changes.write(ModeChanged { agent: *id, from: *mode, to: Mode::LowConscious });
    *mode = Mode::LowConscious;
    let estimate = LeaderEstimate {
        position: new_pose.position,
        heading: new_pose.heading,
        formation_heading: new_pose.heading,
        velocity: new_velocity.0,
        heard: None,
        reference: pose.position,
    };
    let mut e = commands.entity(entity);
    e.insert((
        FormationSlot { leader: candidate.entity, ..p.slot },
        LeaderLink { alive: true },
        estimate,
        TranslatedDetections::default(),
        ObstacleMotion::default(),
        Dynamic::default(),
        AdaptState::default(),
    ));
    if p.relayed {
        e.insert(RelayedRecently::default());
    } else {
        e.remove::<Broadcaster>();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_old_leader_rejoins_over_twice_the_offset_at_the_speed_margin() {
        // The paper's V: 28.3 m offsets, cruise 1.5 m/s, top 2.25 m/s: 113 m flown meanwhile.
        let reach = rejoin_reach_m(20.0 * std::f32::consts::SQRT_2, 1.5, 2.25);
        assert!((reach - 113.1).abs() < 0.1, "{reach}");
        assert!(rejoin_reach_m(10.0, 1.5, 1.5).is_infinite());
    }
}
