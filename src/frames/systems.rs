//! The Translate stage.

use bevy_ecs::prelude::*;
use glam::Vec2;

use super::{AgentFrame, ObstacleMap, ObstacleMotion, TrackKey, TranslatedDetection, edge_to_world};
use crate::agent::{Devices, Pose};
use crate::comms::{Airwaves, Inbox};
use crate::formation::FormationSlot;
use crate::geometry::rotate;
use crate::scenario::AvoidanceSpec;
use crate::schedule::{SimPlugin, SimSystems};
use crate::sensing::{Detections, SensorState, Tracks};
use crate::time::SimClock;

/// The leader as a follower last heard it. Written by `translate_detections`.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct LeaderEstimate {
    pub position: Vec2,
    pub heading: f32,
    /// The formation's heading it relayed, rad.
    pub formation_heading: f32,
    /// m/s, world frame.
    pub velocity: Vec2,
    /// When heard, s; `None` before the first message.
    pub heard_s: Option<f64>,
}

/// Where a follower steers to (the paper's `ref.coords`): its slot in world frame, m.
/// Written by `translate_detections` whenever the leader is heard.
#[derive(Component, Debug, Clone, Copy, Default)]
pub struct Reference {
    pub position: Vec2,
}

/// The follower-frame detections of this tick (the paper's `d_ff`); fresh when `tick` is
/// the clock's tick. Written by `translate_detections`.
#[derive(Component, Debug, Clone, Default)]
pub struct TranslatedDetections {
    pub tick: Option<u64>,
    pub list: Vec<TranslatedDetection>,
    /// Whether the leader's broadcast reported any moving obstacle.
    pub any_moving: bool,
    /// When the root leader's scan behind them was taken, s.
    pub origin_s: f64,
}

/// Static obstacles farther than this (nearest edge) are mapped at a lower rate, m.
pub const FAR_M: f32 = 60.0;
/// How often a far static obstacle's map entry is merged again, s.
pub const FAR_REFRESH_S: f64 = 1.0;

/// How obstacles are mapped. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy)]
pub struct MapMemory {
    /// How long a static mapped obstacle is remembered, s.
    pub memory_s: f64,
    /// How long a moving one is, s.
    pub moving_memory_s: f64,
    /// Assumed depth of an obstacle behind its seen edges, m.
    pub shadow_depth_m: f32,
}

impl From<&AvoidanceSpec> for MapMemory {
    fn from(a: &AvoidanceSpec) -> Self {
        Self { memory_s: f64::from(a.memory_s), moving_memory_s: 10.0, shadow_depth_m: a.shadow_depth_m }
    }
}

impl MapMemory {
    /// Maps one detection, given as the world points of its (right, nearest, left) edges as seen
    /// from `viewer`, at time `t_s`: a moving one (with its velocity) replaces its track's entry,
    /// a static one extends the map.
    ///
    /// A static obstacle already mapped and farther than `FAR_M` is refreshed at most once per
    /// `FAR_REFRESH_S`: it cannot be reached before then, and merging its hull is most of the
    /// cost of a low-conscious follower.
    pub fn map_detection(&self, map: &mut ObstacleMap, viewer: Vec2, points: [Vec2; 3], t_s: f64, track: TrackKey, velocity: Option<Vec2>) {
        if velocity.is_none()
            && points[1].distance(viewer) > FAR_M
            && let Some(o) = map.obstacles.iter_mut().find(|o| o.velocity.is_none() && o.track == Some(track))
            && t_s - o.last_seen_s < FAR_REFRESH_S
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

/// Followers that heard their leader translate its detections into their own frame, move
/// their reference to their slot, and follow each reported obstacle's motion. A follower whose
/// sensor is off (low-conscious) maps the translated edges — offline, without sensing.
#[allow(clippy::type_complexity)]
pub fn translate_detections(
    clock: Res<SimClock>,
    memory: Res<MapMemory>,
    air: Res<Airwaves>,
    inboxes: Query<&Inbox>,
    sensors: Query<&SensorState>,
    mut followers: Query<(
        &Pose,
        &crate::faults::Health,
        &FormationSlot,
        &Devices,
        &mut LeaderEstimate,
        &mut Reference,
        &mut TranslatedDetections,
        &mut ObstacleMotion,
        &mut ObstacleMap,
    )>,
) {
    // Each follower writes only its own components: the result is the same on any number of threads.
    followers.par_iter_mut().for_each(|(pose, health, slot, devices, mut leader, mut reference, mut translated, mut motion, mut map)| {
        motion.forget_stale(clock.t_s);
        let Some(b) = inboxes.get(devices.radio).ok().and_then(|i| air.heard(i)) else {
            return;
        };
        *leader = LeaderEstimate {
            position: b.position,
            heading: b.heading,
            formation_heading: b.formation_heading,
            velocity: b.velocity,
            heard_s: Some(clock.t_s),
        };
        reference.position = b.position + rotate(slot.offset, b.formation_heading);
        translated.tick = Some(clock.tick);
        translated.any_moving = b.detections.iter().any(|d| d.moving);
        translated.origin_s = b.origin_s;
        translated.list.clear();
        // Into the frame the follower believes it has (off by its own position error).
        let believed = pose.position + health.position_error;
        let frame = AgentFrame::new(believed, pose.heading);
        translated.list.extend(b.detections.iter().zip(&b.world).map(|(d, w)| frame.translate(d, w)));
        let sensing_itself = sensors.get(devices.sensor).is_ok_and(|s| s.on);
        for (d, &[right, nearest, left]) in b.detections.iter().zip(&b.world) {
            motion.record(d.track, (right + left) * 0.5, right.distance(left) * 0.5, d.moving, clock.t_s);
            if !sensing_itself {
                let velocity = d.moving.then(|| motion.moving_velocity(d.track).unwrap_or(Vec2::ZERO));
                memory.map_detection(&mut map, believed, [right, nearest, left], clock.t_s, TrackKey::Leader(d.track), velocity);
            }
        }
    });
}

/// Agents whose sensor is on map their own fresh detections, with their own tracker's motion.
pub fn map_own_detections(
    clock: Res<SimClock>,
    memory: Res<MapMemory>,
    sensors: Query<(&SensorState, &Detections, &Tracks)>,
    mut agents: Query<(&Pose, &Devices, &mut ObstacleMap)>,
) {
    for (pose, devices, mut map) in &mut agents {
        let Ok((state, detections, tracks)) = sensors.get(devices.sensor) else { continue };
        if !state.on || detections.tick != Some(clock.tick) {
            continue;
        }
        for d in &detections.list {
            let velocity = d.moving.then(|| tracks.list.iter().find(|t| t.id == d.track).map_or(Vec2::ZERO, |t| t.velocity));
            let points = [d.right, d.nearest, d.left].map(|e| edge_to_world(pose.position, pose.heading, e));
            memory.map_detection(&mut map, pose.position, points, clock.t_s, TrackKey::Own(d.track), velocity);
        }
    }
}

/// Forgets static obstacles not observed for `memory_s` and moving ones for `moving_memory_s`.
pub fn forget_stale_obstacles(clock: Res<SimClock>, memory: Res<MapMemory>, mut maps: Query<&mut ObstacleMap>) {
    let (static_cutoff, moving_cutoff) = (clock.t_s - memory.memory_s, clock.t_s - memory.moving_memory_s);
    for mut map in &mut maps {
        if map.obstacles.iter().any(|o| o.last_seen_s < if o.velocity.is_some() { moving_cutoff } else { static_cutoff }) {
            map.forget_before(static_cutoff, moving_cutoff);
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
