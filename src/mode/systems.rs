//! The Adapt stage.

use bevy_ecs::prelude::*;

use super::{Dynamic, LeaderLink, Mode, ModeChanged, SensorSwitched, decide, threat};
use crate::agent::{AgentId, Devices, Pose, Role, SwarmParams, Velocity};
use crate::avoidance::AvoidSettings;
use crate::comms::Inbox;
use crate::faults::SensorFault;
use crate::frames::{ObstacleMap, ObstacleMotion, TranslatedDetections};
use crate::policy::Policy;
use crate::schedule::{AdaptSystems, SimPlugin};
use crate::sensing::{COVERAGE_CELL_M, Coverage, RangingSensor, SensorState, Tracks, WatchTracks};
use crate::time::SimClock;

/// Policy and fail-safe parameters. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct ModeParams {
    pub policy: Policy,
    /// Algorithm 5's `Timeout`, s.
    pub timeout_s: f64,
    /// Quiet time before a high-conscious follower turns its sensor off, s.
    pub release_s: f64,
    /// Sense while the path ahead crosses space no leader has seen free.
    pub sense_unseen_path: bool,
}

impl ModeParams {
    /// The scenario's `mode` section under `policy`.
    pub fn new(s: &crate::scenario::Scenario, policy: Policy) -> Self {
        ModeParams {
            policy,
            timeout_s: f64::from(s.mode.timeout_s),
            release_s: f64::from(s.mode.release_s),
            sense_unseen_path: s.mode.sense_unseen_path,
        }
    }
}

/// Since when a high-conscious follower's own sensor has seen nothing moving in range
/// (written by `apply_sensing_policy`), and its last cross-check mismatch.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct AdaptState {
    pub quiet_since_s: Option<f64>,
    /// When the cross-check last found this follower's translation wrong, s (written by
    /// `take_set_dynamic`, Adapt).
    pub mismatch_s: Option<f64>,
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
    for (entity, devices, mut link) in &mut links {
        let heard = inboxes.get(devices.radio).ok().and_then(|i| i.last_heard_s).unwrap_or(0.0);
        // An old leader that stood down counts from then (a handover, `handover.rs`).
        let last = handovers.stood_down_s(entity).map_or(heard, |t| heard.max(t));
        let alive = clock.t_s - last <= params.timeout_s + 1e-9;
        if link.alive != alive {
            link.alive = alive;
        }
    }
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

/// Sets each follower's mode and sensor from the policy:
/// - `always-on`: sensor on, high-conscious, all mission;
/// - `leader-triggered` (paper ref. [17]): sensor on while the leader's latest broadcast
///   carries any detection (an obstacle within range in its ±30° field of view);
/// - `adaptive` (the paper, Algorithms 2, 5, 6): a low-conscious follower whose `Dynamic` flag
///   is set estimates each reported moving obstacle's closest approach; a threat whose
///   distance to impact is within its sensor's range turns the sensor on (high-conscious). A
///   high-conscious follower whose own sensor has seen no moving (or new) obstacle in range for
///   `release_s` clears `Dynamic`, turns the sensor off and follows again. A low-conscious
///   follower clears `Dynamic` when no moving obstacle it follows is in range.
///
/// Under every policy a dead leader link makes the follower its own leader with its sensor on
/// (Algorithm 5, lines 8–11), and a link that comes back returns it to following (lines 3–6).
/// Leaders keep their sensor on while it works. The decision itself is `decide::decide`; this
/// system is the only writer of `SensorState`: a fault (`SensorFault`, Script) and the election
/// (`Role`) are requests it answers here.
#[allow(clippy::type_complexity)]
pub(crate) fn apply_sensing_policy(
    clock: Res<SimClock>,
    params: Res<ModeParams>,
    swarm: Res<SwarmParams>,
    settings: Res<AvoidSettings>,
    coverage: Res<Coverage>,
    handovers: Res<super::Handovers>,
    mut followers: Query<(
        &AgentId,
        &Pose,
        &Velocity,
        &LeaderLink,
        &Devices,
        &TranslatedDetections,
        &ObstacleMotion,
        &ObstacleMap,
        &mut Dynamic,
        &mut AdaptState,
        &mut Mode,
    )>,
    leaders: Query<(&AgentId, &Role, &Devices), Without<LeaderLink>>,
    mut sensors: Query<(&mut SensorState, &SensorFault, &RangingSensor, Option<&Tracks>, Option<&WatchTracks>)>,
    mut mode_changes: MessageWriter<ModeChanged>,
    mut switches: MessageWriter<SensorSwitched>,
) {
    // A leader senses whenever its sensor can (a lost leader's cannot): the root from spawn, an
    // elected successor from the tick it takes over, any leader again once a failure ends.
    for (id, role, devices) in &leaders {
        if *role != Role::Leader {
            continue;
        }
        if let Ok((mut sensor, fault, ..)) = sensors.get_mut(devices.sensor)
            && sensor.on == fault.failed
        {
            sensor.on = !fault.failed;
            switches.write(SensorSwitched { agent: *id, on: sensor.on });
        }
    }
    // Each follower writes only its own components; the sensor switches (its sensor is another
    // entity) and the messages are taken afterwards in agent-id order, so the result is the same
    // on any number of threads.
    let mode_reports = crate::parallel::Reports::default();
    let switch_reports = crate::parallel::Reports::default();
    crate::parallel::for_each!(mut followers, |(id, pose, velocity, link, devices, translated, motion, map, mut dynamic, mut adapt, mut mode)| {
        let Ok((sensor, fault, ranging, tracks, watch)) = sensors.get(devices.sensor) else { return };
        let range = ranging.range_m;
        // A follower whose translation the cross-check found wrong (its own localisation, say)
        // cannot trust the leader's coordinates: it senses for itself while that lasts.
        let mismatched = adapt.mismatch_s.is_some_and(|t| clock.t_s - t < params.release_s + 1e-9);
        // Beyond the paper: a path ahead through space no leader has seen free (hidden behind a
        // nearer obstacle, or never in range) may hold what no translated edge shows.
        let unseen_ahead = params.sense_unseen_path && {
            let course = if velocity.0.length() > 0.1 { velocity.0.to_angle() } else { pose.heading };
            !coverage.path_seen(id.0, pose.position, course, settings.horizon_m, 0.25 * swarm.safe_distance, |p| map.covers(p, COVERAGE_CELL_M))
        };
        // Algorithm 6, lines 3–5, on what the leader reported: a moving obstacle whose closest
        // approach is a threat at a distance to impact within the sensor's range.
        let threatened = dynamic.on
            && motion.tracks.iter().filter(|m| m.moving).any(|m| {
                m.velocity
                    .and_then(|v| threat::threat(pose.position, velocity.0, m.predicted(clock.t_s), v, m.radius, swarm.safe_distance))
                    .is_some_and(|t| t.d_imp_m < range)
            });
        let situation = decide::Situation {
            policy: params.policy,
            mode: *mode,
            sensor_on: sensor.on,
            link_alive: link.alive,
            sensor_failed: fault.failed,
            translated_count: translated.count,
            any_reported_moving: translated.any_moving,
            dynamic: dynamic.on,
            threatened,
            mismatched,
            unseen_ahead,
            taking_over: handovers.is_taking_over(*id),
            // Only a follower in a dynamic environment asks (Algorithm 6, line 12).
            moving_in_range: dynamic.on && motion.tracks.iter().any(|m| m.moving && m.position.distance(pose.position) <= range),
            quiet_since_s: adapt.quiet_since_s,
            t_s: clock.t_s,
            release_s: params.release_s,
        };
        let decision = decide::decide(&situation, || {
            tracks.is_some_and(|t| own_sensor_busy(t, pose, velocity.0, range, swarm.safe_distance, clock.t_s))
                || watch.is_some_and(|w| own_sensor_busy(&w.0, pose, velocity.0, range, swarm.safe_distance, clock.t_s))
                || reports_busy(motion, pose, velocity.0, range, swarm.safe_distance, clock.t_s)
        });
        if adapt.quiet_since_s != decision.quiet_since_s {
            adapt.quiet_since_s = decision.quiet_since_s;
        }
        if dynamic.on != decision.dynamic {
            dynamic.on = decision.dynamic;
        }
        let next = decision.mode;
        if *mode != next {
            mode_reports.push(ModeChanged { agent: *id, from: *mode, to: next });
            *mode = next;
        }
        if sensor.on != decision.sensor_on {
            switch_reports.push((SensorSwitched { agent: *id, on: decision.sensor_on }, devices.sensor));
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
        stages.add_adapt(AdaptSystems::Policy, apply_sensing_policy);
    }
}
