//! The Sense stage.

use bevy_ecs::prelude::*;
use glam::Vec2;

use super::{Coverage, Detection, Detections, InView, RangingParams, SensorState, TrackerParams, Tracks, WatchTracks};
use crate::agent::AgentId;
use crate::agent::{MountedOn, Pose};
use crate::geometry::unit;
use crate::mode::Mode;
use crate::obstacles::ObstacleIndex;
use crate::rng::{LazyStream, Purpose};
use crate::schedule::{AdaptSystems, SimPlugin, SimSystems};
use crate::time::SimClock;

/// A sensor holds its memory (`Detections`, `Tracks`, `WatchTracks`) from the first time it is
/// switched on: the low-conscious million never carry it. Spawn gives it to sensors that start
/// on; this gives it, at the end of Adapt, to those switched on since (the next Sense is the
/// first that scans). It is kept when the sensor goes off again (`scan_obstacles` clears it as
/// it always has), so a sensor's track ids run on exactly as if it had always held it.
pub(crate) fn fit_sensor_memory(mut commands: Commands, sensors: Query<(Entity, &SensorState), (Changed<SensorState>, Without<Detections>)>) {
    for (entity, state) in &sensors {
        if state.on {
            commands.entity(entity).insert((Detections::default(), Tracks::default(), WatchTracks::default()));
        }
    }
}

/// Every sensor that is on scans from its agent's pose, clusters the points into detections
/// and tracks them; a sensor that is off keeps an empty, stale `Detections` and forgets its
/// tracks. Reads `Pose` (end of last tick) and the obstacle index.
pub(crate) fn scan_obstacles(
    clock: Res<SimClock>,
    index: Res<ObstacleIndex>,
    tracker: Res<TrackerParams>,
    seed: Res<RunSeed>,
    poses: Query<(&Pose, &AgentId, &Mode, Option<&crate::frames::ObstacleMotion>)>,
    mut coverage: ResMut<Coverage>,
    sensor: Res<RangingParams>,
    mut sensors: Query<(&SensorState, &crate::faults::SensorFault, &MountedOn, &mut Detections, &mut Tracks, &mut WatchTracks)>,
) {
    // Each sensor writes only its own components and draws from its own stream; the leaders'
    // coverage marks are set afterwards (bits set in any order give the same grid), so the
    // result is the same on any number of threads. A batch's scans share one set of buffers.
    let keeps_coverage = coverage.is_kept();
    let marks = crate::parallel::Reports::default();
    let scene = Scene { clock: &clock, index: &index, tracker: &tracker, seed: seed.0, sensor: &sensor, keeps_coverage, marks: &marks };
    crate::parallel::for_each_chunk!(mut sensors, heavy, init = ScanBuffers::default, |buffers: &mut ScanBuffers, chunk| {
        let (states, faults, mounts, detections, tracks, watches) = chunk;
        let (detections, tracks, watches) = (&mut *detections, &mut *tracks, &mut *watches);
        for row in 0..states.len() {
            let memory = (&mut detections[row], &mut tracks[row], &mut watches[row]);
            if !super::scanning(&states[row], &faults[row]) {
                forget(memory);
                continue;
            }
            if let Ok(carrier) = poses.get(mounts[row].0) {
                scene.scan(carrier, memory, buffers);
            }
        }
    });
    for (id, origin, angle, free_m) in marks.sorted_by_key(|m| m.0) {
        coverage.mark_ray(id, origin, angle, free_m);
    }
}

/// A sensor that is off: an empty `Detections`, no tracks.
fn forget((detections, tracks, watch): (&mut Detections, &mut Tracks, &mut WatchTracks)) {
    if !detections.list.is_empty() || !tracks.list.is_empty() || !watch.0.list.is_empty() {
        detections.list.clear();
        *tracks = Tracks::default();
        *watch = WatchTracks::default();
    }
}

/// What `scan_obstacles` hands every scan: the tick's resources, and the leaders' coverage marks
/// (agent id, origin, world bearing rad, free range m) it gathers.
struct Scene<'a> {
    clock: &'a SimClock,
    index: &'a ObstacleIndex,
    tracker: &'a TrackerParams,
    seed: u64,
    sensor: &'a RangingParams,
    keeps_coverage: bool,
    marks: &'a crate::parallel::Reports<(u32, Vec2, f32, f32)>,
}

/// One batch's buffers in `scan_obstacles`, refilled by every scan (nothing in them outlives
/// the scan that filled them): the crop's points, the watch's arcs, a scan's clusters, the
/// clusters' world points for the trackers, and the trackers' room.
#[derive(Default)]
struct ScanBuffers {
    points: Vec<super::ScanPoint>,
    arcs: [Vec<super::ScanPoint>; 2],
    clusters: Vec<super::Cluster>,
    crop_world: ClusterPoints,
    watched: Vec<Detection>,
    watch_world: ClusterPoints,
    told_moving: Vec<(Vec2, f32)>,
    tracking: super::TrackRoom,
    /// The last scan's obstacles in reach (`InView::into_room`).
    reach: Option<crate::obstacles::InReach>,
}

/// Each cluster's points in the world with whether both its edges are whole, as `Tracks::update`
/// takes them: the first `used` lists, whose room is kept from scan to scan.
#[derive(Default)]
struct ClusterPoints {
    lists: Vec<(Vec<Vec2>, bool)>,
    used: usize,
}

impl ClusterPoints {
    fn clear(&mut self) {
        self.used = 0;
    }

    fn push(&mut self, points: impl Iterator<Item = Vec2>, whole: bool) {
        if self.used == self.lists.len() {
            self.lists.push((Vec::new(), whole));
        }
        let (list, is_whole) = &mut self.lists[self.used];
        list.clear();
        list.extend(points);
        *is_whole = whole;
        self.used += 1;
    }

    fn as_slice(&self) -> &[(Vec<Vec2>, bool)] {
        &self.lists[..self.used]
    }
}

impl Scene<'_> {
    /// One scan of a sensor that is on, carried by the agent `(pose, id, role, motion)`.
    fn scan(
        &self,
        (pose, id, role, motion): (&Pose, &AgentId, &Mode, Option<&crate::frames::ObstacleMotion>),
        (detections, tracks, watch): (&mut Detections, &mut Tracks, &mut WatchTracks),
        buffers: &mut ScanBuffers,
    ) {
        let Scene { clock, index, tracker, sensor, .. } = *self;
        let room = buffers.reach.take().unwrap_or(crate::obstacles::InReach::Cones(Vec::new()));
        let view = InView::new_in(index, pose.position, sensor.range_m, room);
        let is_leader = *role == Mode::Leader && self.keeps_coverage;
        // With nothing in range every ray misses: no point to cluster, no noise drawn, and the
        // tracks only age (what the full scan below does then), so the rays are not cast. A
        // leader keeping coverage marks its rays.
        if view.holds_nothing() && !is_leader && sensor.skip_scans_with_nothing_in_reach {
            tracks.age(clock.t_s, tracker);
            watch.0.age(clock.t_s, tracker);
            detections.list.clear();
            detections.tick = Some(clock.stamp());
            buffers.reach = Some(view.into_room());
            return;
        }
        let ScanBuffers { points, arcs, clusters, crop_world, watched, watch_world, told_moving, tracking, reach } = buffers;
        // Where the obstacles the agent was told are moving are now (dead-reckoned from last
        // tick's reports): its own tracks of them are known to move.
        told_moving.clear();
        if let Some(m) = motion {
            told_moving.extend(m.tracks.iter().filter(|t| t.moving).map(|t| (t.predicted(clock.t_s), t.radius)));
        }
        // Made only if some ray hits (only hits draw noise).
        let mut rng = LazyStream::new(self.seed, id.0, Purpose::RangeNoise, clock.tick);
        super::scan_into(&view, pose.heading, sensor, &mut rng, points);
        let mark = |arc: &[super::ScanPoint]| {
            if is_leader {
                for p in arc.iter().step_by(super::coverage::COVERAGE_RAY_STRIDE) {
                    self.marks.push((id.0, pose.position, pose.heading + p.bearing_rad, p.range_m.unwrap_or(sensor.range_m)));
                }
            }
        };
        mark(points);
        super::cluster_points_into(points, sensor.cluster_gap_m, sensor.range_m, clusters);
        crop_world.clear();
        for c in clusters.iter() {
            crop_world.push(world_points(&points[c.rays.clone()], pose), !c.detection.right_clipped && !c.detection.left_clipped);
        }
        let ids = tracks.update_in(crop_world.as_slice(), clock.t_s, tracker, told_moving, tracking);
        // Refilled in place: the list keeps its room from tick to tick.
        detections.list.clear();
        detections.list.extend(clusters.iter().zip(ids).map(|(c, &(track, moving))| Detection { track, moving, ..c.detection }));
        // The motion watch: the rest of the sweep, tracked apart; only what moves is reported.
        let cast = super::watch_scan_into(&view, pose.heading, sensor, &mut rng, arcs);
        watched.clear();
        watch_world.clear();
        for arc in &arcs[..cast] {
            mark(arc);
            super::cluster_points_into(arc, sensor.cluster_gap_m, sensor.range_m, clusters);
            for c in clusters.iter() {
                watched.push(c.detection);
                watch_world.push(world_points(&arc[c.rays.clone()], pose), !c.detection.right_clipped && !c.detection.left_clipped);
            }
        }
        if !watched.is_empty() || !watch.0.list.is_empty() {
            let ids = watch.0.update_in(watch_world.as_slice(), clock.t_s, tracker, told_moving, tracking);
            detections.list.extend(watched.iter().zip(ids).filter(|(_, (_, moving))| *moving).map(|(d, &(track, _))| Detection {
                track,
                moving: true,
                ..*d
            }));
        }
        detections.tick = Some(clock.stamp());
        *reach = Some(view.into_room());
    }
}

/// The hits of a run of scan points, in the world, from the scanning agent's `pose`.
fn world_points<'a>(points: &'a [super::ScanPoint], pose: &'a Pose) -> impl Iterator<Item = Vec2> + 'a {
    points.iter().filter_map(|p| p.range_m.map(|r| pose.position + unit(pose.heading + p.bearing_rad) * r))
}

/// The run's seed. Inserted by `spawn`.
#[derive(Resource, Debug, Clone, Copy, Default)]
pub struct RunSeed(pub u64);

/// The LiDAR and its tracker, in the Sense stage.
pub struct SensingPlugin;

impl SimPlugin for SensingPlugin {
    fn build(&self, world: &mut World, stages: &mut crate::schedule::Stages) {
        world.init_resource::<TrackerParams>();
        world.init_resource::<RunSeed>();
        world.init_resource::<Coverage>();
        stages.add(SimSystems::Sense, scan_obstacles);
        // Last in Adapt, after every system that switches sensors on.
        stages.add_adapt(AdaptSystems::Memory, fit_sensor_memory);
    }
}
