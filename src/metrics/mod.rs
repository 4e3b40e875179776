//! Safety and formation metrics, in the Account stage: clearance to obstacle surfaces,
//! separation between agents (every pair in swarms of up to 64, a uniform grid beyond), contacts, and the
//! deviation from the slot that avoidance causes.

use bevy_ecs::prelude::*;
use glam::Vec2;

use crate::agent::{AgentId, Devices, Pose, Role, SwarmParams};
use crate::avoidance::Steering;
use crate::formation::FormationSlot;
use crate::frames::{LeaderEstimate, TranslatedDetections};
use crate::geometry::point_segment_distance;
use crate::mode::Mode;
use crate::obstacles::ObstacleIndex;
use crate::schedule::{SimPlugin, SimSystems};
use crate::script::Destinations;
use crate::sensing::SensorState;
use crate::spatial::NeighbourPairs;
use crate::time::SimClock;

mod neighbours;

/// Clearance is measured exactly below this distance, and separation too in small swarms, m.
pub const METRIC_RADIUS_M: f32 = 50.0;

/// Swarm-wide safety figures. Written by `measure_safety`.
#[derive(Resource, Debug, Clone, Default)]
pub struct SafetyLedger {
    /// Closest approach of any agent centre to any obstacle surface, m (`None`: never within 50 m).
    pub min_clearance_m: Option<f32>,
    /// Closest approach of two agent centres, m (`None`: never within 50 m).
    pub min_separation_m: Option<f32>,
    /// Contacts begun: an agent touching an obstacle or another agent (body radius).
    pub collisions: u64,
    /// The part of `collisions` between two agents (the rest are with obstacles).
    pub agent_collisions: u64,
    /// Near misses begun: an agent's centre within `safe_distance/2` of an obstacle surface
    /// without touching it.
    pub near_misses: u64,
    /// Follower-seconds spent within `safe_distance` of an obstacle surface with the sensor off, s.
    pub danger_sensor_off_s: f64,
    /// Agent pairs (ids) in contact last tick, sorted.
    agent_contacts: Vec<(u32, u32)>,
}

impl SafetyLedger {
    /// Agent pairs (ids, lower first) in contact on the last tick measured, sorted.
    pub fn agent_contacts(&self) -> &[(u32, u32)] {
        &self.agent_contacts
    }
}

/// Whether an agent touched an obstacle last tick, and whether it was in a near miss (part of
/// its [`SafetyRecord`], written by `measure_safety`).
#[derive(Debug, Clone, Copy, Default)]
pub struct ObstacleContact(pub bool, pub bool);

/// An agent's own safety record: its obstacle contact (written by `measure_safety`) and the
/// deviation its avoidance caused (written by `track_deviation`; the two run in that order in
/// Account). One component, not two: one column of change ticks, 20 bytes of data either way.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct SafetyRecord {
    pub contact: ObstacleContact,
    pub deviation: DeviationLedger,
}

/// A contact began.
#[derive(Message, Debug, Clone, Copy)]
pub struct Collision {
    pub agent: AgentId,
    /// The other agent, or `None` for an obstacle.
    pub other: Option<AgentId>,
}

/// End-to-end latency of the coordinates followers heard, by depth in the formation: the age of
/// the root leader's scan behind each fresh translation of obstacle coordinates. Written by `measure_latency`.
#[derive(Resource, Debug, Clone, Default)]
pub struct LatencyLedger {
    /// Set by `spawn`.
    pub swarms: crate::agent::SwarmRanges,
    /// By swarm, then at index `depth − 1`: (sum of latencies s, translations counted, largest
    /// latency s).
    pub by_swarm: Vec<Vec<(f64, u64, f64)>>,
}

impl LatencyLedger {
    /// Every swarm together, by depth.
    pub fn merged(&self) -> Vec<(f64, u64, f64)> {
        let mut all: Vec<(f64, u64, f64)> = Vec::new();
        for by_depth in &self.by_swarm {
            if all.len() < by_depth.len() {
                all.resize(by_depth.len(), (0.0, 0, 0.0));
            }
            for (a, d) in all.iter_mut().zip(by_depth) {
                *a = (a.0 + d.0, a.1 + d.1, a.2.max(d.2));
            }
        }
        all
    }
}

/// Adds this tick's fresh translations to the latency ledger.
pub(crate) fn measure_latency(
    clock: Res<SimClock>,
    mut ledger: ResMut<LatencyLedger>,
    followers: Query<(&crate::agent::AgentId, &FormationSlot, &TranslatedDetections)>,
) {
    let ledger = &mut *ledger;
    for (id, slot, translated) in &followers {
        if translated.tick != Some(clock.stamp()) || translated.count == 0 {
            continue;
        }
        let swarm = ledger.swarms.of(id.0);
        if ledger.by_swarm.len() <= swarm {
            ledger.by_swarm.resize(swarm + 1, Vec::new());
        }
        let by_depth = &mut ledger.by_swarm[swarm];
        let depth = slot.depth.max(1) as usize;
        if by_depth.len() < depth {
            by_depth.resize(depth, (0.0, 0, 0.0));
        }
        let latency = clock.t_s - translated.origin_s;
        let entry = &mut by_depth[depth - 1];
        *entry = (entry.0 + latency, entry.1 + 1, entry.2.max(latency));
    }
}

fn min_opt(a: Option<f32>, b: f32) -> Option<f32> {
    Some(a.map_or(b, |a| a.min(b)))
}

/// What one agent's clearance probe found this tick (`measure_safety`): the clearance, m, and
/// whether it newly touched an obstacle, newly came within half `safe_dist`, and was a follower
/// within `safe_dist` with its sensor off.
struct Clearance {
    agent: AgentId,
    clearance_m: f32,
    touched: bool,
    near_miss: bool,
    danger: bool,
}

/// Clearance, separation and contacts of this tick's poses.
#[allow(clippy::type_complexity)]
pub(crate) fn measure_safety(
    clock: Res<SimClock>,
    swarm: Res<SwarmParams>,
    index: Res<ObstacleIndex>,
    mut ledger: ResMut<SafetyLedger>,
    near: Res<NeighbourPairs>,
    mut agents: Query<(&AgentId, &Pose, &Mode, &Devices, &mut SafetyRecord)>,
    sensors: Query<&SensorState>,
    mut collisions: MessageWriter<Collision>,
) {
    let touch = swarm.body_radius;
    // Only a clearance under safe_dist counts an event, and one under the run's minimum changes
    // that minimum: nothing farther needs to be searched for. Each batch of agents probes as far
    // as the least of that minimum and what the batch found so far, never under safe_dist, so
    // an event is found whatever the batches; each agent writes only its own contact state, and
    // the clearances found are folded in below, in id order.
    let start_probe_m = ledger.min_clearance_m.unwrap_or(f32::INFINITY).clamp(swarm.safe_distance, METRIC_RADIUS_M);
    let found = crate::parallel::Gathered::default();
    crate::parallel::for_each_chunk!(mut agents, init = || (found.batch(), start_probe_m), |(found, probe_m), chunk| {
        let (ids, poses, roles, devices, records) = chunk;
        for ((((id, pose), role), devices), record) in ids.iter().zip(poses).zip(roles).zip(devices).zip(records.iter_mut()) {
            let contact = &mut record.contact;
            let Some(c) = index.clearance(pose.position, *probe_m) else {
                *contact = ObstacleContact(false, false);
                continue;
            };
            *probe_m = probe_m.min(c).max(swarm.safe_distance);
            let now = c < touch;
            let near = !now && c < 0.5 * swarm.safe_distance;
            let danger = role.role() == Role::Follower && c < swarm.safe_distance && !sensors.get(devices.sensor).is_ok_and(|s| s.on);
            found.push(Clearance { agent: *id, clearance_m: c, touched: now && !contact.0, near_miss: near && !contact.1, danger });
            *contact = ObstacleContact(now, near);
        }
    });
    for f in &found.sorted_by_key(|f| f.agent) {
        ledger.min_clearance_m = min_opt(ledger.min_clearance_m, f.clearance_m);
        if f.touched {
            ledger.collisions += 1;
            collisions.write(Collision { agent: f.agent, other: None });
        }
        ledger.near_misses += u64::from(f.near_miss);
        if f.danger {
            ledger.danger_sensor_off_s += clock.dt_s;
        }
    }
    let metric_m2 = neighbours::metric_reach_m2(&ledger, near.agents);
    let contact_m2 = 4.0 * touch * touch;
    // Each thread walks its own run of the pairs; the least distance is the same whatever the
    // runs, and the contacts are sorted below.
    let runs = near.close_pairs().runs();
    let found = crate::parallel::map_each(runs, |run| {
        let (mut closest_m2, mut contacts) = (f32::INFINITY, Vec::new());
        for &(a, b) in run.iter().flat_map(|part| part.iter()) {
            let d2 = near.offset((a, b)).length_squared();
            if d2 <= metric_m2 {
                closest_m2 = closest_m2.min(d2);
            }
            if d2 < contact_m2 {
                contacts.push((a.min(b), a.max(b)));
            }
        }
        (closest_m2, contacts)
    });
    let closest_m2 = found.iter().map(|f| f.0).fold(f32::INFINITY, f32::min);
    let mut contacts: Vec<(u32, u32)> = found.into_iter().flat_map(|f| f.1).collect();
    if closest_m2.is_finite() {
        ledger.min_separation_m = min_opt(ledger.min_separation_m, closest_m2.sqrt());
    }
    contacts.sort_unstable();
    for &(a, b) in &contacts {
        if ledger.agent_contacts.binary_search(&(a, b)).is_err() {
            ledger.collisions += 1;
            ledger.agent_collisions += 1;
            collisions.write(Collision { agent: AgentId(a), other: Some(AgentId(b)) });
        }
    }
    ledger.agent_contacts = contacts;
}

/// Deviation caused by avoidance, per agent (part of its [`SafetyRecord`], written by
/// `track_deviation`).
#[derive(Debug, Clone, Copy, Default)]
pub struct DeviationLedger {
    /// An avoidance episode is under way (begun by a bypass, ended back in the slot).
    pub active: bool,
    /// Any avoidance manoeuvre happened.
    pub deviated: bool,
    pub episodes: u32,
    /// Largest distance from the slot (followers) or from the straight course (leader and
    /// self-leaders) during an episode, m.
    pub max_deviation_m: f32,
    /// Where the current episode began, m.
    start: Vec2,
}

/// An avoidance episode ended with the agent back in its slot or on its course.
#[derive(Message, Debug, Clone, Copy)]
pub struct DeviationEnded {
    pub agent: AgentId,
    pub max_deviation_m: f32,
}

/// Opens an episode when Algorithm 7 overrides guidance and closes it when the path is clear
/// and the agent is within `rejoin_tolerance_m` of its slot (or course).
pub(crate) fn track_deviation(
    destinations: Res<Destinations>,
    tolerance: Res<RejoinTolerance>,
    mut agents: Query<(&AgentId, &Mode, &Pose, &Steering, Option<&LeaderEstimate>, &mut SafetyRecord)>,
    mut ended: MessageWriter<DeviationEnded>,
) {
    // Each agent writes only its own record; the episodes that ended are told in id order
    // (events are ordered by agent).
    let done = crate::parallel::Gathered::default();
    crate::parallel::for_each_chunk!(mut agents, init = || done.batch(), |done, (ids, roles, poses, steerings, references, records)| {
        for (row, record) in records.iter_mut().enumerate() {
            let (id, pose) = (ids[row], &poses[row]);
            let dev = &mut record.deviation;
            let avoiding = steerings[row].avoidance.decision.is_avoiding();
            if avoiding && !dev.active {
                dev.active = true;
                dev.deviated = true;
                dev.episodes += 1;
                dev.start = pose.position;
            }
            if !dev.active {
                continue;
            }
            let off = match (roles[row].role(), references) {
                (Role::Follower, Some(r)) => pose.position.distance(r[row].reference),
                _ => point_segment_distance(pose.position, dev.start, destinations.of(id).current),
            };
            dev.max_deviation_m = dev.max_deviation_m.max(off);
            if !avoiding && off <= tolerance.0 {
                dev.active = false;
                done.push(DeviationEnded { agent: id, max_deviation_m: dev.max_deviation_m });
            }
        }
    });
    ended.write_batch(done.sorted_by_key(|d| d.agent));
}

/// Distance from the slot within which an agent has rejoined, m. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct RejoinTolerance(pub f32);

/// Safety and deviation metrics, in the Account stage.
pub struct MetricsPlugin;

impl SimPlugin for MetricsPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<SafetyLedger>();
        world.init_resource::<LatencyLedger>();
        world.init_resource::<NeighbourPairs>();
        bevy_ecs::message::MessageRegistry::register_message::<Collision>(world);
        bevy_ecs::message::MessageRegistry::register_message::<DeviationEnded>(world);
        stages.add(SimSystems::Account, (neighbours::find_neighbour_pairs, measure_safety, track_deviation, measure_latency).chain());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bevy_ecs::system::RunSystemOnce;
    use rand::{RngExt, SeedableRng};

    use super::neighbours::find_neighbour_pairs;
    use crate::avoidance::SeparationPush;
    use crate::avoidance::systems::push_apart;

    /// The push that the next tick's `push_apart` works out from the neighbour pairs found after
    /// Move equals what it finds through its own grid on the same poses, in a crowd too large
    /// for all pairs.
    #[test]
    fn the_neighbour_pairs_give_the_push_the_grid_would() {
        let mut world = World::new();
        world.insert_resource(SwarmParams {
            cruise_speed: 1.5,
            max_speed: 2.0,
            max_turn_rate: 1.0,
            safe_distance: 10.0,
            body_radius: 0.25,
            min_separation: 2.0,
            slot_gain: 0.3,
            arrival_radius: 3.0,
        });
        world.insert_resource(SimClock::new(10, 10));
        world.init_resource::<ObstacleIndex>();
        world.init_resource::<SafetyLedger>();
        world.init_resource::<SeparationPush>();
        world.init_resource::<NeighbourPairs>();
        world.init_resource::<crate::comms::Beacons>();
        bevy_ecs::message::MessageRegistry::register_message::<Collision>(&mut world);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let sensor = world.spawn(SensorState { on: false }).id();
        for id in 1..=300u32 {
            let position = Vec2::new(rng.random_range(0.0..60.0), rng.random_range(0.0..40.0));
            world.spawn((
                AgentId(id),
                Pose { position, heading: 0.0 },
                if id == 1 { Mode::Leader } else { Mode::LowConscious },
                Devices { sensor, radio: sensor },
                SafetyRecord::default(),
            ));
        }
        world.run_system_once(find_neighbour_pairs).unwrap();
        world.run_system_once(measure_safety).unwrap();
        assert_eq!(world.resource::<NeighbourPairs>().for_tick, Some(0));
        world.resource_mut::<SimClock>().tick = 1;
        world.run_system_once(push_apart).unwrap();
        let from_pairs = world.resource::<SeparationPush>().by_id.clone();
        assert!(from_pairs.iter().filter(|p| **p != Vec2::ZERO).count() > 20, "the test needs close pairs");
        world.resource_mut::<NeighbourPairs>().for_tick = None;
        world.run_system_once(push_apart).unwrap();
        let own = &world.resource::<SeparationPush>().by_id;
        assert_eq!(own.len(), from_pairs.len());
        for (a, b) in own.iter().zip(&from_pairs) {
            assert!((*a - *b).length() < 1e-5, "{a} vs {b}");
        }
    }
}
