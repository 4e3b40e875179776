//! The Translate stage.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use glam::Vec2;

use super::{ObstacleMap, ObstacleMotion, TrackKey};
use crate::agent::{Devices, Pose};
use crate::comms::{Airwaves, Inbox, ScanReport};
use crate::faults::SensorFault;
use crate::formation::{FormationSlot, SiblingRun};
use crate::geometry::Rotation;
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::{Detections, SensorState, Tracks, scanning};
use crate::time::SimClock;

/// The leader as a follower last heard it, and the slot it steers to from that. Written by
/// `translate_detections`.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct LeaderEstimate {
    pub position: Vec2,
    pub heading: f32,
    /// The formation's heading it relayed, rad.
    pub formation_heading: f32,
    /// m/s, world frame.
    pub velocity: Vec2,
    /// The tick it was heard in (`SimClock::stamp`); `None` before the first message.
    pub heard: Option<u32>,
    /// Where the follower steers to (the paper's `ref.coords`): its slot in world frame, m; moved
    /// whenever the leader is heard.
    pub reference: Vec2,
}

/// What a follower translated this tick (the paper's `d_ff`); fresh when `tick` is the
/// clock's tick. The follower-frame coordinates themselves are those of the report heard in
/// the frame the follower believes it has: its reply carries both and works them out
/// ([`crate::cross_check::TranslationReply::items`]). Written by `translate_detections`.
#[derive(Component, Debug, Clone, Default)]
pub struct TranslatedDetections {
    /// The tick they were translated in ([`SimClock::stamp`]).
    pub tick: Option<u32>,
    /// Detections translated.
    pub count: u32,
    /// Whether the leader's broadcast reported any moving obstacle.
    pub any_moving: bool,
    /// When the root leader's scan behind them was taken, s.
    pub origin_s: f64,
    /// The report heard, shared with the broadcast; kept by relays only, which pass it on.
    pub heard: Option<Arc<ScanReport>>,
}

/// Static obstacles farther than this (nearest edge) are mapped at a lower rate, m.
pub const FAR_M: f32 = 60.0;
/// How often a far static obstacle's map entry is merged again, s.
pub const FAR_REFRESH_S: f64 = 1.0;

/// How obstacles are mapped. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct MapMemory {
    /// How long a static mapped obstacle is remembered since last seen, s (see `MapMemory::new`).
    pub memory_s: f64,
    /// How long a moving one is, s.
    pub moving_memory_s: f64,
    /// How long a moving one of the agent's own tracks that, dead-reckoned, is still on course
    /// to come within `closing_margin_m` of it is, s: as long as a static one.
    pub closing_memory_s: f64,
    /// Half the safe distance, m (the margin of a mover's velocity obstacle).
    pub closing_margin_m: f32,
    /// Assumed depth of an obstacle behind its seen edges, m.
    pub shadow_depth_m: f32,
}

impl MapMemory {
    /// The scenario's memory settings, with a static obstacle remembered at least until the
    /// last agent of the deepest formation has passed it: the leader sees it up to the sensor's
    /// range ahead, the last row is the formation's depth behind, and the avoidance horizon
    /// beyond it must stay clear, all flown at cruise speed. `avoidance.memory_s` is the least.
    pub fn new(s: &crate::scenario::Scenario, sensor_range_m: f32) -> Self {
        let depth_m = s
            .swarms()
            .iter()
            .flat_map(|swarm| crate::formation::slot_positions(swarm.formation, swarm.followers()))
            .fold(0.0f32, |deepest, slot| deepest.max(-slot.x));
        Self::for_depth(s, sensor_range_m, depth_m)
    }

    /// As [`new`](Self::new), for formations whose deepest slot is `depth_m` behind their leader
    /// (spawn adds the slots up as it places the followers: 10^6 of them take tens of ms to lay out
    /// again).
    pub fn for_depth(s: &crate::scenario::Scenario, sensor_range_m: f32, depth_m: f32) -> Self {
        let a = &s.avoidance;
        let pass_s = f64::from((sensor_range_m + depth_m + a.horizon_m) / s.swarm.cruise_speed_m_s);
        let (memory_s, moving_memory_s) = (f64::from(a.memory_s).max(pass_s), f64::from(a.moving_memory_s));
        Self {
            memory_s,
            moving_memory_s,
            closing_memory_s: memory_s.max(moving_memory_s),
            closing_margin_m: 0.5 * s.swarm.safe_distance_m,
            shadow_depth_m: a.shadow_depth_m,
        }
    }
}

impl MapMemory {
    /// Maps one detection, given as the world points of its (right, nearest, left) edges as seen
    /// from `viewer` (the sensor that saw them), at time `t_s`: a moving one (with its velocity) replaces its track's entry,
    /// a static one extends the map.
    ///
    /// A static obstacle already mapped and farther than `FAR_M` is refreshed at most once per
    /// `FAR_REFRESH_S`: it cannot be reached before then, and merging its hull is most of the
    /// cost of a low-conscious follower.
    pub fn map_detection(&self, map: &mut ObstacleMap, viewer: Vec2, points: [Vec2; 3], t_s: f64, track: TrackKey, velocity: Option<Vec2>) {
        if velocity.is_none()
            && points[1].distance(viewer) > FAR_M
            && map.obstacles.iter().any(|o| o.velocity.is_none() && o.track == Some(track) && t_s - o.last_seen_s < FAR_REFRESH_S)
        {
            return;
        }
        let points = shadowed_points(viewer, points, self.shadow_depth_m);
        match velocity {
            Some(v) => map.observe_moving(&points, t_s, track, v),
            None => map.observe(&points, t_s, Some(track)),
        }
    }
}

/// The points mapped for one detection seen from `viewer`: its right, nearest and left edges,
/// and the two side edges pushed `shadow_depth_m` further along their rays from the viewer (the
/// obstacle's unseen back).
pub fn shadowed_points(viewer: Vec2, [right, nearest, left]: [Vec2; 3], shadow_depth_m: f32) -> [Vec2; 5] {
    let deeper = |p: Vec2| p + (p - viewer).normalize_or_zero() * shadow_depth_m;
    [right, nearest, left, deeper(right), deeper(left)]
}

/// What a follower believes about obstacles after this tick: a pure function of what it
/// believed, the report it heard, whether it maps it (its own sensor is off) and the
/// time — so followers that believed the same and heard the same reach the same belief, and
/// [`BeliefMemo`] lets them share it.
fn advance_belief(
    memory: &MapMemory,
    belief: (&ObstacleMap, &ObstacleMotion),
    report: &ScanReport,
    mapping: bool,
    t_s: f64,
) -> (ObstacleMap, ObstacleMotion) {
    let (mut map, mut motion) = (belief.0.clone(), belief.1.clone());
    if motion.has_stale(t_s) {
        motion.forget_stale(t_s);
    }
    for (d, &[right, nearest, left]) in report.detections.iter().zip(&report.world) {
        motion.record(d.track, (right + left) * 0.5, right.distance(left) * 0.5, d.moving, t_s);
        if mapping {
            let velocity = d.moving.then(|| motion.moving_velocity(d.track).unwrap_or(Vec2::ZERO));
            memory.map_detection(&mut map, report.seen_from, [right, nearest, left], t_s, TrackKey::Leader(d.track), velocity);
        }
    }
    (map, motion)
}

/// The beliefs worked out lately in one batch of followers, by what they came from: a follower
/// whose belief and input match an entry takes its result (shared, not copied). Siblings sit
/// next to each other in a batch, so a few entries serve a whole tree.
#[derive(Default)]
pub struct BeliefMemo {
    entries: Vec<MemoEntry>,
    next: usize,
}

struct MemoEntry {
    from: (ObstacleMap, ObstacleMotion),
    /// The report's address: reports live in `Airwaves` for the whole system run.
    report: usize,
    mapping: bool,
    to: (ObstacleMap, ObstacleMotion),
}

/// Entries a memo keeps.
const MEMO_ENTRIES: usize = 8;

impl BeliefMemo {
    /// [`advance_belief`], or the result of a follower that came from the same; `None` when
    /// the result is the belief itself (the same shared copies). A follower then keeps its
    /// handles: swapping a handle for itself costs two atomic updates of a reference count
    /// that every follower holding that belief updates, on whichever core it runs.
    fn advance(
        &mut self,
        memory: &MapMemory,
        belief: (&ObstacleMap, &ObstacleMotion),
        report: &ScanReport,
        mapping: bool,
        t_s: f64,
    ) -> Option<(ObstacleMap, ObstacleMotion)> {
        let address = std::ptr::from_ref(report) as usize;
        let same = |e: &&MemoEntry| e.report == address && e.mapping == mapping && e.from.0.shares(belief.0) && e.from.1.shares(belief.1);
        let unchanged = |to: &(ObstacleMap, ObstacleMotion)| to.0.shares(belief.0) && to.1.shares(belief.1);
        if let Some(e) = self.entries.iter().find(same) {
            return (!unchanged(&e.to)).then(|| e.to.clone());
        }
        let to = advance_belief(memory, belief, report, mapping, t_s);
        // A belief no other handle holds (an agent with its own sensor maps its own) is no
        // other follower's: no entry could be found by it, so none is made. An entry only
        // ever gives what `advance_belief` would, so the bytes are the same either way.
        if !(belief.0.is_shared() && belief.1.is_shared()) {
            return (!unchanged(&to)).then_some(to);
        }
        let entry = MemoEntry { from: (belief.0.clone(), belief.1.clone()), report: address, mapping, to: to.clone() };
        if self.entries.len() < MEMO_ENTRIES {
            self.entries.push(entry);
        } else {
            self.entries[self.next] = entry;
            self.next = (self.next + 1) % MEMO_ENTRIES;
        }
        (!unchanged(&to)).then_some(to)
    }
}

/// Followers that heard their leader translate its detections into their own frame, move
/// their reference to their slot, and follow each reported obstacle's motion. A follower whose
/// sensor is off (low-conscious) maps the translated edges — offline, without sensing.
#[allow(clippy::type_complexity)]
pub(crate) fn translate_detections(
    clock: Res<SimClock>,
    memory: Res<MapMemory>,
    air: Res<Airwaves>,
    inboxes: Query<&Inbox>,
    sensors: Query<(&SensorState, &SensorFault)>,
    mut followers: Query<(
        &FormationSlot,
        &Devices,
        &mut LeaderEstimate,
        &mut TranslatedDetections,
        &mut ObstacleMotion,
        &mut ObstacleMap,
        Has<crate::formation::Broadcaster>,
    )>,
) {
    // Each follower writes only its own components, and a belief is a pure function of what it
    // came from: the result is the same on any number of threads and batches.
    crate::parallel::for_each_chunk!(mut followers, init = || (BeliefMemo::default(), SiblingRun::default()), |(memo, turn), chunk| {
        let (slots, devices, leaders, translations, motions, maps, relays) = chunk;
        let rows = slots.iter().zip(devices).zip(leaders.iter_mut()).zip(translations.iter_mut()).zip(motions.iter_mut()).zip(maps.iter_mut());
        for (((((slot, devices), leader), translated), motion), map) in rows {
            let heard = inboxes.get(devices.radio).ok().and_then(|i| air.heard(i));
            let Some(b) = heard else {
                if motion.has_stale(clock.t_s) {
                    motion.forget_stale(clock.t_s);
                }
                continue;
            };
            // Siblings hear one broadcast: its formation heading is turned into a rotation once.
            let rotation = turn.get(b.formation_heading.to_bits(), || Rotation::new(b.formation_heading));
            *leader = LeaderEstimate {
                position: b.position,
                heading: b.heading,
                formation_heading: b.formation_heading,
                velocity: b.velocity,
                heard: Some(clock.stamp()),
                reference: b.position + rotation.apply(slot.offset),
            };
            let report = &*b.report;
            translated.tick = Some(clock.stamp());
            translated.any_moving = report.any_moving();
            translated.origin_s = report.origin_s;
            // Only a relay passes the report on; the rest need not hold it.
            translated.heard = relays.then(|| b.report.clone());
            translated.count = report.detections.len() as u32;
            let mapping = !sensors.get(devices.sensor).is_ok_and(|(s, f)| scanning(s, f));
            if let Some(advanced) = memo.advance(&memory, (map, motion), report, mapping, clock.t_s) {
                (*map, *motion) = advanced;
            }
        }
    });
}

/// Agents whose sensor is on map their own fresh detections, with their own tracker's motion.
/// The sensor measures range and bearing; an agent puts them on its map from where it believes
/// it is (its position estimate, wrong under GPS drift), so what it senses stays where it is
/// relative to it when it steers by that estimate.
pub(crate) fn map_own_detections(
    clock: Res<SimClock>,
    memory: Res<MapMemory>,
    sensors: Query<(&SensorState, &SensorFault, &Detections, &Tracks, &crate::sensing::WatchTracks)>,
    mut agents: Query<(&Pose, &crate::faults::Health, &Devices, &mut ObstacleMap)>,
) {
    // Each agent writes only its own map: the same on any number of threads. A run's maps are
    // marked changed all at once as the loop takes them (nothing reads their change ticks).
    crate::parallel::for_each_chunk!(mut agents, |(poses, healths, devices, column)| {
        for (row, (pose, health)) in poses.iter().zip(healths).enumerate() {
            let believed = pose.position + health.position_error;
            let Ok((state, fault, detections, tracks, watch)) = sensors.get(devices[row].sensor) else { continue };
            if !scanning(state, fault) || detections.tick != Some(clock.stamp()) {
                continue;
            }
            let map = &mut column[row];
            for d in &detections.list {
                // A detection's track is the crop's or the motion watch's (ids apart: `WATCH_TRACK_IDS`).
                let velocity = d.moving.then(|| tracks.list.iter().chain(&watch.0.list).find(|t| t.id == d.track).map_or(Vec2::ZERO, |t| t.velocity));
                let points = [d.right, d.nearest, d.left].map(|e| e.to_world(believed, pose.heading));
                memory.map_detection(map, believed, points, clock.t_s, TrackKey::Own(d.track), velocity);
            }
        }
    });
}

/// Forgets static obstacles not observed for `memory_s` and moving ones for `moving_memory_s`,
/// except, while the agent's sensor is off, a moving one it tracked itself that, dead-reckoned,
/// is still on course to run into it (up to `closing_memory_s`): a follower whose sensor went off still gives way to it when it arrives.
pub(crate) fn forget_stale_obstacles(
    clock: Res<SimClock>,
    memory: Res<MapMemory>,
    sensors: Query<(&SensorState, &SensorFault)>,
    mut maps: Query<(&Pose, &crate::faults::Health, &Devices, &mut ObstacleMap)>,
) {
    let (static_cutoff, moving_cutoff) = (clock.t_s - memory.memory_s, clock.t_s - memory.moving_memory_s);
    let closing_cutoff = clock.t_s - memory.closing_memory_s;
    // Maps shared before are shared after: the last few results are kept by what they came from.
    // One serial loop, so one memo over all agents: a memo per parallel batch would leave each
    // batch its own copy, and the Translate memo (by shared copies) would then match less.
    let mut done: Vec<(ObstacleMap, ObstacleMap)> = Vec::new();
    for (poses, healths, devices, mut maps) in maps.contiguous_iter_mut().expect("a dense query") {
        // A run's maps are marked changed (all at once) when some map of it forgot something.
        let (column, mut forgot) = (maps.bypass_change_detection(), false);
        for (row, map) in column.iter_mut().enumerate() {
            if !map.has_stale(static_cutoff, moving_cutoff) {
                continue;
            }
            // While its sensor scans, a mover it no longer sees is out of view or gone, and dead
            // reckoning it on would only make a ghost; with the sensor off, it is kept while it is
            // on course to run into the agent, by where this agent believes it is (rare: per agent).
            let blind = sensors.get(devices[row].sensor).is_ok_and(|(state, fault)| !scanning(state, fault));
            let at = poses[row].position + healths[row].position_error;
            let kept: Vec<usize> = if blind {
                map.closing_unseen(at, clock.t_s, (moving_cutoff, closing_cutoff), memory.closing_margin_m).collect()
            } else {
                Vec::new()
            };
            if !kept.is_empty() {
                if map.obstacles.iter().enumerate().any(|(i, o)| o.is_stale(static_cutoff, moving_cutoff) && kept.binary_search(&i).is_err()) {
                    map.forget_before_keeping(static_cutoff, moving_cutoff, &kept);
                    forgot = true;
                }
                continue;
            }
            forgot = true;
            if let Some((_, to)) = done.iter().find(|(from, _)| from.shares(map)) {
                *map = to.clone();
                continue;
            }
            let from = map.clone();
            map.forget_before(static_cutoff, moving_cutoff);
            done.push((from, map.clone()));
            if done.len() > MEMO_ENTRIES {
                done.remove(0);
            }
        }
        if forgot {
            maps.mark_all_as_changed();
        }
    }
}

/// Translation and obstacle maps, in the Translate stage.
pub struct FramesPlugin;

impl SimPlugin for FramesPlugin {
    fn build(&self, _world: &mut World, stages: &mut crate::schedule::Stages) {
        stages.add(SimSystems::Translate, (translate_detections, map_own_detections, forget_stale_obstacles).chain());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A V of nine, 15 m back per rank: its last row is 60 m behind the leader, which sees 100 m
    /// ahead, with 30 m of horizon beyond: (100 + 60 + 30) m at 1.5 m/s is 126.7 s.
    #[test]
    fn static_obstacles_are_remembered_until_the_last_row_has_passed_them() {
        let mut s = crate::scenario::parse_scenario(
            std::path::Path::new("v9.ron"),
            r#"Scenario(name: "v9", duration_s: 10.0, hardware: "paper",
                swarm: (formation: V(back_m: 15.0, lateral_m: 15.0), agents: 9, start: (x: 100.0, y: 100.0),
                    cruise_speed_m_s: 1.5, safe_distance_m: 10.0, body_radius_m: 0.5),
                destination: [(t_s: 0.0, x: 190.0, y: 100.0)])"#,
        )
        .unwrap();
        let memory = MapMemory::new(&s, 100.0);
        assert!((memory.memory_s - 190.0 / 1.5).abs() < 1e-3, "{}", memory.memory_s);
        s.avoidance.memory_s = 300.0;
        assert_eq!(MapMemory::new(&s, 100.0).memory_s, 300.0, "the scenario's memory is the least");
    }

    /// A report with nothing in it leaves a belief as it was: the memo says so (`None`), on a
    /// miss and on a hit, and the follower keeps its shared copies. A report with a detection
    /// gives a new belief, shared by the next follower that came from the same.
    #[test]
    fn an_unchanged_belief_is_not_handed_back() {
        let memory = test_memory();
        let (map, motion) = (ObstacleMap::default(), ObstacleMotion::default());
        // A second follower that believes the same holds the same copies.
        let (map_b, motion_b) = (map.clone(), motion.clone());
        let empty = ScanReport::default();
        let mut memo = BeliefMemo::default();
        assert!(memo.advance(&memory, (&map, &motion), &empty, true, 1.0).is_none(), "miss");
        assert!(memo.advance(&memory, (&map, &motion), &empty, true, 1.0).is_none(), "hit");
        let seen = one_static_detection();
        let first = memo.advance(&memory, (&map, &motion), &seen, true, 1.0).expect("a new belief");
        assert_eq!(first.0.obstacles.len(), 1);
        let second = memo.advance(&memory, (&map_b, &motion_b), &seen, true, 1.0).expect("the same new belief");
        assert!(second.0.shares(&first.0) && second.1.shares(&first.1));
    }

    fn test_memory() -> MapMemory {
        MapMemory { memory_s: 60.0, moving_memory_s: 5.0, closing_memory_s: 60.0, closing_margin_m: 5.0, shadow_depth_m: 2.0 }
    }

    /// A report of one static obstacle about 20 m ahead.
    fn one_static_detection() -> ScanReport {
        let detection = crate::sensing::Detection {
            right: crate::sensing::Edge { range_m: 20.0, bearing_rad: -0.1 },
            nearest: crate::sensing::Edge { range_m: 19.0, bearing_rad: 0.0 },
            left: crate::sensing::Edge { range_m: 20.0, bearing_rad: 0.1 },
            points: 5,
            right_clipped: false,
            left_clipped: false,
            track: 1,
            moving: false,
        };
        let world = [Vec2::new(20.0, -2.0), Vec2::new(19.0, 0.0), Vec2::new(20.0, 2.0)];
        ScanReport { detections: vec![detection], world: vec![world], ..Default::default() }
    }

    /// A belief that no other handle holds (an agent that maps its own sensor's detections)
    /// makes no entry, and advances to the same as a shared one.
    #[test]
    fn a_belief_held_once_is_not_kept() {
        let memory = test_memory();
        let seen = one_static_detection();
        let mut memo = BeliefMemo::default();
        let (own_map, own_motion) = (ObstacleMap::default(), ObstacleMotion::default());
        let alone = memo.advance(&memory, (&own_map, &own_motion), &seen, true, 1.0).expect("a new belief");
        assert!(memo.entries.is_empty(), "no entry for a belief held once");
        let (map, motion) = (ObstacleMap::default(), ObstacleMotion::default());
        let (_map_b, _motion_b) = (map.clone(), motion.clone());
        let shared = memo.advance(&memory, (&map, &motion), &seen, true, 1.0).expect("a new belief");
        assert_eq!(memo.entries.len(), 1, "an entry for a shared belief");
        assert_eq!((&*alone.0, &*alone.1), (&*shared.0, &*shared.1));
    }
}
