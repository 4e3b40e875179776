//! The Adapt stage.

use bevy_ecs::prelude::*;

use super::{Dynamic, LeaderLink, Mode, ModeChanged, SensorSwitched, decide, threat};
use crate::agent::{AgentId, Devices, Pose, SwarmParams, Velocity};
use crate::avoidance::AvoidSettings;
use crate::comms::{Inbox, RadioLedger};
use crate::energy::{EnergyLedger, PowerParams};
use crate::faults::SensorFault;
use crate::frames::{LeaderEstimate, ObstacleMap, ObstacleMotion, TranslatedDetections};
use crate::policy::{FollowerView, Memory, Observation, Observations, SensingRule};
use crate::schedule::{AdaptSystems, SimPlugin};
use crate::sensing::{COVERAGE_CELL_M, Coverage, RangingParams, SensorState, Tracks, WatchTracks};
use crate::time::SimClock;

/// The sensing rule's and fail-safes' parameters. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct ModeParams {
    /// Algorithm 5's `Timeout`, s.
    pub timeout_s: f64,
    /// Quiet time before a high-conscious follower turns its sensor off, s.
    pub release_s: f64,
    /// Sense while the path ahead crosses space no leader has seen free.
    pub sense_unseen_path: bool,
}

impl ModeParams {
    /// The scenario's `mode` section.
    pub fn new(s: &crate::scenario::Scenario) -> Self {
        ModeParams { timeout_s: f64::from(s.mode.timeout_s), release_s: f64::from(s.mode.release_s), sense_unseen_path: s.mode.sense_unseen_path }
    }
}

/// Since when a high-conscious follower's own sensor has seen nothing moving in range
/// (written by `apply_sensing_policy`), and its last cross-check mismatch.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct AdaptState {
    pub quiet_since_s: Option<f64>,
    /// The tick the cross-check last found this follower's translation wrong in
    /// ([`SimClock::stamp`]; written by `take_set_dynamic`, Adapt).
    pub mismatch_tick: Option<u32>,
}

/// `Lead_is_Alive`: heard within `timeout_s` (Algorithm 5, lines 2 and 9). A follower that has
/// never heard its leader counts from the start of the mission, an old leader from when it stood
/// down.
pub(crate) fn update_leader_links(
    clock: Res<SimClock>,
    params: Res<ModeParams>,
    handovers: Res<super::Handovers>,
    inboxes: Query<&Inbox>,
    mut links: Query<(Entity, &Devices, &mut LeaderLink)>,
) {
    // Each follower writes only its own link: the same on any number of threads.
    crate::parallel::for_each_chunk!(mut links, |(entities, devices, links)| {
        for ((&entity, devices), link) in entities.iter().zip(devices).zip(links.iter_mut()) {
            let heard = inboxes.get(devices.radio).ok().and_then(|i| i.last_heard).map_or(0.0, |k| clock.time_of(k));
            // An old leader that stood down counts from then (a handover, `handover.rs`).
            let last = handovers.stood_down_s(entity).map_or(heard, |t| heard.max(t));
            link.alive = clock.t_s - last <= params.timeout_s + 1e-9;
        }
    });
}

/// Whether a moving obstacle at `centre` (radius m) moving at `v_obs` has not been passed yet by
/// an agent at `pose` moving at `v_agent`: its closest approach is still ahead and it is within
/// `range_m`, or it is still within `1.5 · safe_dist + radius`.
fn not_yet_passed(pose: &Pose, v_agent: glam::Vec2, centre: glam::Vec2, v_obs: glam::Vec2, radius: f32, range_m: f32, safe_m: f32) -> bool {
    let r = centre - pose.position;
    let closing = r.dot(v_obs - v_agent) < 0.0;
    (closing && r.length() <= range_m) || r.length() < 1.5 * safe_m + radius
}

/// What the follower's own sensor shows: an obstacle in range too new for its motion to be
/// known, or a moving one not yet passed (followed out of view by dead reckoning).
fn own_sensor_busy(tracks: &Tracks, pose: &Pose, velocity: glam::Vec2, range_m: f32, safe_m: f32, t_s: f64) -> bool {
    tracks.list.iter().any(|t| {
        let seen_now = (t.latest.t_s - t_s).abs() < 1e-9;
        if !t.motion_known {
            return seen_now && t.latest.points.iter().any(|p| p.distance(pose.position) <= range_m);
        }
        let radius = t.latest.points.iter().map(|p| p.distance(t.latest.centre)).fold(0.0, f32::max);
        if !t.moving {
            // Once seen moving, an obstacle that now looks still keeps the sensor on while near.
            return t.ever_moving && t.latest.centre.distance(pose.position) < 1.5 * safe_m + radius;
        }
        let centre = t.latest.centre + t.velocity * (t_s - t.latest.t_s) as f32;
        not_yet_passed(pose, velocity, centre, t.velocity, radius, range_m, safe_m)
    })
}

/// What the leader reported: a moving obstacle still a threat, or not yet passed (dead-reckoned
/// since its last report). The leader may see motion the follower's own scans cannot: motion along a smooth
/// visible surface leaves the surface where it was.
fn reports_busy(motion: &ObstacleMotion, pose: &Pose, velocity: glam::Vec2, range_m: f32, safe_m: f32, t_s: f64) -> bool {
    motion.tracks.iter().filter(|m| m.moving).any(|m| {
        m.velocity.is_some_and(|v| {
            let at = m.predicted(t_s);
            threat::threat(pose.position, velocity, at, v, m.radius, safe_m).is_some()
                || not_yet_passed(pose, velocity, at, v, m.radius, range_m, safe_m)
        })
    })
}

/// A follower's components the view is built from (`FollowerQuery`'s read part).
struct FollowerParts<'a> {
    id: AgentId,
    pose: &'a Pose,
    velocity: glam::Vec2,
    link_alive: bool,
    translated: &'a TranslatedDetections,
    motion: &'a ObstacleMotion,
    map: &'a ObstacleMap,
    slot: glam::Vec2,
    ledger: &'a EnergyLedger,
    /// Its radio (read only if the policy asks for the battery or the link's age).
    radio: Entity,
    mode: Mode,
    memory: Memory,
    /// The tick the cross-check last found its translation wrong in.
    mismatch_tick: Option<u32>,
}

/// Its sensor's.
struct SensorParts<'a> {
    on: bool,
    failed: bool,
    range_m: f32,
    tracks: Option<&'a Tracks>,
    watch: Option<&'a WatchTracks>,
}

/// The run's resources the view is built from.
#[derive(bevy_ecs::system::SystemParam)]
pub(crate) struct ViewContext<'w> {
    clock: Res<'w, SimClock>,
    params: Res<'w, ModeParams>,
    swarm: Res<'w, SwarmParams>,
    settings: Res<'w, AvoidSettings>,
    coverage: Res<'w, Coverage>,
    handovers: Res<'w, super::Handovers>,
    power: Res<'w, PowerParams>,
    ranging: Res<'w, RangingParams>,
}

impl ViewContext<'_> {
    /// `f(view, memory, fail-safes)` for one follower: what it knows this tick (the threat
    /// test, the cross-check's verdict, the unseen path ahead) worked out from its components.
    fn with_view<R>(
        &self,
        p: &FollowerParts<'_>,
        sensor: &SensorParts<'_>,
        radios: &RadioQuery,
        f: impl FnOnce(&FollowerView<'_>, Memory, decide::FailSafe) -> R,
    ) -> R {
        let (clock, params, swarm) = (&*self.clock, &*self.params, &*self.swarm);
        let (pose, velocity, range) = (p.pose, p.velocity, sensor.range_m);
        let dynamic = p.memory.dynamic;
        // A follower whose translation the cross-check found wrong (its own localisation, say)
        // cannot trust the leader's coordinates: it senses for itself while that lasts.
        let mismatched = p.mismatch_tick.is_some_and(|k| clock.t_s - clock.time_of(k) < params.release_s + 1e-9);
        // Beyond the paper: a path ahead through space no leader has seen free (hidden behind a
        // nearer obstacle, or never in range) may hold what no translated edge shows.
        let unseen_ahead = params.sense_unseen_path && {
            let course = if velocity.length() > 0.1 { velocity.to_angle() } else { pose.heading };
            !self
                .coverage
                .path_seen(p.id.0, pose.position, course, self.settings.horizon_m, 0.25 * swarm.safe_distance, |q| p.map.covers(q, COVERAGE_CELL_M))
        };
        // Algorithm 6, lines 3–5, on what the leader reported: a moving obstacle whose closest
        // approach is a threat at a distance to impact within the sensor's range.
        let threatened = dynamic
            && p.motion.tracks.iter().filter(|m| m.moving).any(|m| {
                m.velocity
                    .and_then(|v| threat::threat(pose.position, velocity, m.predicted(clock.t_s), v, m.radius, swarm.safe_distance))
                    .is_some_and(|t| t.d_imp_m < range)
            });
        let busy = || {
            sensor.tracks.is_some_and(|t| own_sensor_busy(t, pose, velocity, range, swarm.safe_distance, clock.t_s))
                || sensor.watch.is_some_and(|w| own_sensor_busy(&w.0, pose, velocity, range, swarm.safe_distance, clock.t_s))
                || reports_busy(p.motion, pose, velocity, range, swarm.safe_distance, clock.t_s)
        };
        let battery = || {
            let energy = crate::energy::agent_energy(clock, p.ledger, &self.power, radios.get(p.radio).ok().map(|r| r.1));
            crate::energy::battery_left_pct(&energy, &self.power)
        };
        let heard = || radios.get(p.radio).ok().and_then(|r| r.0.last_heard).map(|k| clock.time_of(k));
        let view = FollowerView {
            agent: p.id.0,
            t_s: clock.t_s,
            mode: p.mode,
            sensor_on: sensor.on,
            position: pose.position,
            heading: pose.heading,
            velocity,
            slot: p.slot,
            map: p.map,
            motion: p.motion,
            translated_count: p.translated.count,
            any_reported_moving: p.translated.any_moving,
            threatened,
            mismatched,
            unseen_ahead,
            // Only a follower in a dynamic environment asks (Algorithm 6, line 12).
            moving_in_range: dynamic && p.motion.tracks.iter().any(|m| m.moving && m.position.distance(pose.position) <= range),
            sensor_range_m: range,
            safe_distance_m: swarm.safe_distance,
            release_s: params.release_s,
            busy: &busy,
            battery: &battery,
            heard: &heard,
        };
        let safe = decide::FailSafe { link_alive: p.link_alive, sensor_failed: sensor.failed, taking_over: self.handovers.is_taking_over(p.id) };
        f(&view, p.memory, safe)
    }
}

/// Radios: what a follower last heard, and its airtime.
type RadioQuery<'w, 's> = Query<'w, 's, (&'static Inbox, &'static RadioLedger)>;

/// The follower components `apply_sensing_policy` and `observe_followers` read.
type FollowerRead = (
    &'static AgentId,
    &'static Pose,
    &'static Velocity,
    &'static LeaderLink,
    &'static Devices,
    &'static TranslatedDetections,
    &'static ObstacleMotion,
    &'static ObstacleMap,
    &'static LeaderEstimate,
    &'static EnergyLedger,
);

#[allow(clippy::type_complexity)]
fn parts<'a>(
    item: (
        &'a AgentId,
        &'a Pose,
        &'a Velocity,
        &'a LeaderLink,
        &'a Devices,
        &'a TranslatedDetections,
        &'a ObstacleMotion,
        &'a ObstacleMap,
        &'a LeaderEstimate,
        &'a EnergyLedger,
    ),
    dynamic: &Dynamic,
    adapt: &AdaptState,
    mode: Mode,
) -> FollowerParts<'a> {
    let (id, pose, velocity, link, devices, translated, motion, map, leader, ledger) = item;
    FollowerParts {
        id: *id,
        pose,
        velocity: velocity.0,
        link_alive: link.alive,
        translated,
        motion,
        map,
        slot: leader.reference,
        ledger,
        radio: devices.radio,
        mode,
        memory: Memory { dynamic: dynamic.on, quiet_since_s: adapt.quiet_since_s },
        mismatch_tick: adapt.mismatch_tick,
    }
}

/// A sensor's parts, its range `range_m` (m) among them.
fn sensor_parts<'a>(item: (&'a SensorState, &'a SensorFault, Option<&'a Tracks>, Option<&'a WatchTracks>), range_m: f32) -> SensorParts<'a> {
    let (state, fault, tracks, watch) = item;
    SensorParts { on: state.on, failed: fault.failed, range_m, tracks, watch }
}

/// Sets each follower's mode and sensor from the run's policy (`SensingRule`):
/// - `always-on`: sensor on, high-conscious, all mission;
/// - `leader-triggered` (paper ref. [17]): sensor on while the leader's latest broadcast
///   carries any detection (an obstacle within range in its ±30° field of view);
/// - `adaptive` (the paper, Algorithms 2, 5, 6): a low-conscious follower whose `Dynamic` flag
///   is set estimates each reported moving obstacle's closest approach; a threat whose
///   distance to impact is within its sensor's range turns the sensor on (high-conscious). A
///   high-conscious follower whose own sensor has seen no moving (or new) obstacle in range for
///   `release_s` clears `Dynamic`, turns the sensor off and follows again. A low-conscious
///   follower clears `Dynamic` when no moving obstacle it follows is in range;
/// - a user's own [`crate::policy::SensingPolicy`].
///
/// Under every policy a dead leader link makes the follower its own leader with its sensor on
/// (Algorithm 5, lines 8–11), and a link that comes back returns it to following (lines 3–6).
/// Leaders keep their sensor on while it works. The decision itself is `decide::decide`; this
/// system is the only writer of `SensorState`: a fault (`SensorFault`, Script) and the election
/// (a successor's `Mode::Leader`) are requests it answers here.
#[allow(clippy::type_complexity)]
pub(crate) fn apply_sensing_policy(
    ctx: ViewContext,
    rule: Res<SensingRule>,
    mut followers: Query<(FollowerRead, &mut Dynamic, &mut AdaptState, &mut Mode)>,
    leaders: Query<(&AgentId, &Mode, &Devices), Without<LeaderLink>>,
    mut sensors: Query<(&mut SensorState, &SensorFault, Option<&Tracks>, Option<&WatchTracks>)>,
    radios: RadioQuery,
    mut mode_changes: MessageWriter<ModeChanged>,
    mut switches: MessageWriter<SensorSwitched>,
) {
    // A leader senses whenever its sensor can (a lost leader's cannot): the root from spawn, an
    // elected successor from the tick it takes over, any leader again once a failure ends.
    for (id, role, devices) in &leaders {
        if *role != Mode::Leader {
            continue;
        }
        if let Ok((mut sensor, fault, ..)) = sensors.get_mut(devices.sensor)
            && sensor.on == fault.failed
        {
            sensor.on = !fault.failed;
            switches.write(SensorSwitched { agent: *id, on: sensor.on });
        }
    }
    let policy: &dyn crate::policy::SensingPolicy = &*rule.0;
    // Each follower writes only its own components; the sensor switches (its sensor is another
    // entity) and the messages are taken afterwards in agent-id order, so the result is the same
    // on any number of threads.
    let mode_reports = crate::parallel::Reports::default();
    let switch_reports = crate::parallel::Reports::default();
    crate::parallel::for_each_chunk!(mut followers, |(reads, dynamics, adapts, modes)| {
        let (ids, poses, velocities, links, carried, translated, motions, maps, leaders, ledgers) = reads;
        let (dynamics, adapts, modes) = (&mut *dynamics, &mut *adapts, &mut *modes);
        for row in 0..ids.len() {
            let devices = carried[row];
            let Ok(sensor) = sensors.get(devices.sensor) else { continue };
            let sensor = sensor_parts(sensor, ctx.ranging.range_m);
            let read = (
                &ids[row],
                &poses[row],
                &velocities[row],
                &links[row],
                &devices,
                &translated[row],
                &motions[row],
                &maps[row],
                &leaders[row],
                &ledgers[row],
            );
            let (dynamic, adapt, mode) = (&mut dynamics[row], &mut adapts[row], &mut modes[row]);
            let follower = parts(read, dynamic, adapt, *mode);
            let decision = ctx.with_view(&follower, &sensor, &radios, |view, memory, safe| decide::decide(policy, view, memory, safe));
            adapt.quiet_since_s = decision.memory.quiet_since_s;
            dynamic.on = decision.memory.dynamic;
            let next = decision.mode;
            if *mode != next {
                mode_reports.push(ModeChanged { agent: follower.id, from: *mode, to: next });
                *mode = next;
            }
            if sensor.on != decision.sensor_on {
                switch_reports.push((SensorSwitched { agent: follower.id, on: decision.sensor_on }, devices.sensor));
            }
        }
    });
    mode_changes.write_batch(mode_reports.sorted_by_key(|m| m.agent));
    for (switch, sensor) in switch_reports.sorted_by_key(|s| s.0.agent) {
        if let Ok((mut state, ..)) = sensors.get_mut(sensor) {
            state.on = switch.on;
        }
        switches.write(switch);
    }
}

/// Every follower's observation before the decisions, in agent-id order, for a policy chosen
/// from outside (runs only where `Observations` exists: a run stepped in halves).
pub(crate) fn observe_followers(
    ctx: ViewContext,
    mut observations: ResMut<Observations>,
    followers: Query<(FollowerRead, &Dynamic, &AdaptState, &Mode)>,
    sensors: Query<(&SensorState, &SensorFault, Option<&Tracks>, Option<&WatchTracks>)>,
    radios: RadioQuery,
) {
    observations.rows.clear();
    for (read, dynamic, adapt, mode) in &followers {
        let devices = *read.4;
        let Ok(sensor) = sensors.get(devices.sensor) else { continue };
        let follower = parts(read, dynamic, adapt, *mode);
        let row = ctx.with_view(&follower, &sensor_parts(sensor, ctx.ranging.range_m), &radios, |view, memory, safe| {
            Observation::of(view, memory, safe.link_alive)
        });
        observations.rows.push(row);
    }
    observations.rows.sort_by_key(|o| o.agent);
}

/// Mode and sensor switching, in the Adapt stage.
pub struct ModePlugin;

impl SimPlugin for ModePlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        bevy_ecs::message::MessageRegistry::register_message::<ModeChanged>(world);
        bevy_ecs::message::MessageRegistry::register_message::<SensorSwitched>(world);
        bevy_ecs::message::MessageRegistry::register_message::<super::DynamicDeclared>(world);
        stages.add_adapt(AdaptSystems::Links, (super::set_dynamic::take_set_dynamic, update_leader_links).chain());
        bevy_ecs::message::MessageRegistry::register_message::<super::Handover>(world);
        world.init_resource::<super::Handovers>();
        stages.add_adapt(AdaptSystems::Election, super::elect::elect_new_leaders);
        stages.add_adapt(AdaptSystems::Handover, super::handover::hand_over_leadership);
        stages.add_adapt(AdaptSystems::Observe, observe_followers.run_if(resource_exists::<Observations>));
        stages.add_adapt(AdaptSystems::Policy, apply_sensing_policy);
    }
}
